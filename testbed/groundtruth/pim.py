"""The PIM-triple procedure of Nusse and Yorke (1989) as the paper's Sec. III-A uses it.

Escape time T_E from a closed box D (``integrate.escape_times``); refinement
of a saddle-straddle segment J to a proper interior maximum (PIM) triple:
discretize J into M + 1 points q_0 .. q_M, take k = argmax T_E(q_i) and shrink
J to [q_{k-1}, q_{k+1}] until it is shorter than ``tol``. A segment straddles
when its two ends leave D through different walls ("escape different ways"),
and every triple keeps its ends leaving the same two ways as J's ends: when
the argmax triple would not (lopsided escape times across the manifold), the
bracket where the exit way changes is taken instead (``_next_triple``); when
points near the manifold reach a third wall before they separate (near the
edges of D) or saturate the time cap, the refinement stops and says so.
``backward=True`` runs everything in reversed time, which finds the unstable
manifold B_U (paper Sec. II).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from testbed.flows.base import Box, Flow, FlowError
from testbed.groundtruth.integrate import advect, escape_times, flow_rate

__all__ = [
    "WALLS", "PimError", "PimTriple", "TriplePath", "as_segment", "default_t_max",
    "manifold_point", "progress", "propagate_triple", "refine_triple",
]

WALLS = ("xmin", "xmax", "ymin", "ymax", "no-go (NaN) cell")
"""Names of the walls of D, indexed by the wall codes of ``escape_times`` (the last: ``NO_GO``)."""

_CAP_DOUBLINGS = 6
"""How often the escape-time cap may double (64 x the first cap) before giving up."""


class PimError(FlowError):
    """The PIM procedure cannot start or finish: no straddle, no escape, no refinement."""


@dataclass(frozen=True)
class PimTriple:
    """A PIM triple {x_L, x_C, x_R} (``points`` (3, 2)) with escape times ``escape`` (3,).

    ``converged`` is True when |x_R - x_L| <= the tolerance; otherwise ``reason``
    says why the refinement stopped. x_C is within ``width`` of the manifold.
    """

    points: np.ndarray
    escape: np.ndarray
    t: float
    converged: bool
    reason: str
    iterations: int
    t_max: float

    @property
    def centre(self) -> np.ndarray:
        return self.points[1]

    @property
    def width(self) -> float:
        return float(np.linalg.norm(self.points[2] - self.points[0]))


def as_segment(segment) -> np.ndarray:
    """``segment`` as a (2, 2) float array of two distinct finite points, or PimError."""
    seg = np.asarray(segment, dtype=float)
    if seg.shape != (2, 2) or not np.all(np.isfinite(seg)):
        raise PimError(f"a segment must be two finite points, shape (2, 2), got shape {seg.shape}")
    if np.all(seg[0] == seg[1]):
        raise PimError(f"the segment has zero length: both ends at {tuple(seg[0])}")
    return seg


def default_t_max(flow: Flow, t: float, region: Box) -> float:
    """First escape-time cap: 10 e-folding times of the flow's largest sampled rate.

    Points within tol of the manifold need about log(|D| / tol) / lambda; when
    more than one point of a round hits the cap it doubles (up to 64 x). The rate is
    sampled over [t, t + 1], or the part of it (or of [t - 1, t]) the flow's data covers.
    """
    lo, hi = flow.time_span
    rate = flow_rate(flow, t, min(1.0, hi - t) if hi > t else -min(1.0, t - lo), region)
    return 10.0 / rate if rate > 0 else 1e3


class _Escape:
    """Escape times of one (flow, t, D, direction) with a cap that doubles on demand."""

    def __init__(self, flow, t, region, t_max, backward, tol, engine):
        self.flow, self.t, self.region, self.backward = flow, t, region, backward
        self.tol, self.engine = tol, engine
        self.t_max = default_t_max(flow, t, region) if t_max is None else float(t_max)
        # never past the end of the flow's data (a gridded flow's time span)
        lo, hi = flow.time_span
        left = t - lo if backward else hi - t
        if not left > 0:
            raise PimError(f"t = {t:g} leaves no time to escape in: the flow's data spans "
                           f"[{lo:g}, {hi:g}]")
        self.t_max = min(self.t_max, left)
        self.limit = min(self.t_max * 2**_CAP_DOUBLINGS, left)

    def __call__(self, q: np.ndarray, need: int) -> tuple[np.ndarray, np.ndarray]:
        """(T_E, wall) of points q, doubling the cap (up to ``limit``) while fewer than
        ``need`` escape."""
        while True:
            times, walls = escape_times(self.flow, q, self.t, self.region, self.t_max,
                                        backward=self.backward, tol=self.tol, engine=self.engine)
            if np.sum(walls < 0) <= len(q) - need or self.t_max >= self.limit:
                return times, walls
            self.t_max = min(2 * self.t_max, self.limit)


def refine_triple(
    flow: Flow,
    segment,
    t: float = 0.0,
    region: Box | None = None,
    *,
    tol: float | None = None,
    m: int = 10,
    t_max: float | None = None,
    backward: bool = False,
    max_iter: int = 200,
    integration_tol: float = 1e-4,
    engine: str = "auto",
) -> PimTriple:
    """Refine the saddle-straddle ``segment`` (2, 2) at time ``t`` to a PIM triple.

    ``region`` is D (default: the flow's domain); ``tol`` the final width
    (default 1e-6 of D's diagonal); ``m`` the number of sub-intervals per round
    (the paper's eps = |J| / m). Raises PimError when the segment does not
    straddle: an end that does not leave D even at 64 x the cap, or both ends
    leaving through the same wall.
    """
    seg = as_segment(segment)
    region = flow.domain if region is None else region
    if tol is None:
        tol = 1e-6 * math.hypot(region.width, region.height)
    if isinstance(m, bool) or not isinstance(m, int) or m < 2:
        raise PimError(f"m (sub-intervals per round) must be an integer >= 2, got {m!r}")
    if not tol > 0:
        raise PimError(f"tol must be > 0, got {tol!r}")
    escape = _Escape(flow, t, region, t_max, backward, integration_tol, engine)
    ends_t, ends_w = escape(seg, need=2)
    for end, wall in zip(seg, ends_w, strict=True):
        if wall < 0:
            raise PimError(f"the segment end {tuple(np.round(end, 6))} does not leave D = "
                           f"{region.as_tuple()} within t_max = {escape.t_max:g}: D may hold an "
                           f"attractor or invariant walls; pass a smaller region")
    if ends_w[0] == ends_w[1]:
        raise PimError(f"the segment does not straddle a stable set in D: both ends leave D "
                       f"through its {WALLS[ends_w[0]]} wall")
    a, b = seg
    points, times = np.stack([a, 0.5 * (a + b), b]), np.array([ends_t[0], np.nan, ends_t[1]])
    s = np.linspace(0.0, 1.0, m + 1)[:, None]
    for it in range(max_iter):
        if np.linalg.norm(b - a) <= tol:
            return PimTriple(points, times, t, True, "converged", it, escape.t_max)
        q = a + s * (b - a)
        T_e, walls = escape(q, need=m)
        step = _next_triple(q, T_e, walls, ends_w)
        if step is None:
            return PimTriple(points, times, t, False, _stuck(walls, ends_w, it, escape.t_max,
                                                             float(np.linalg.norm(b - a))),
                             it, escape.t_max)
        points, times = step
        a, b = points[0], points[2]
    return PimTriple(points, times, t, False, f"no convergence in {max_iter} rounds",
                     max_iter, escape.t_max)


def _next_triple(q, T_e, walls, ends):
    """The next triple (points (3, 2), escape times (3,)) on q_0 .. q_M, or None.

    The paper's rule first: the PIM triple q_{k-1}, q_k, q_{k+1} around the
    largest escape time, kept when its ends still leave D the two ways of J's
    ends (so it still straddles). When the escape time is lopsided across the
    manifold its maximum can sit off the crossing; then the triple is the
    bracket from the last q_i of the leading run leaving like J's first end to
    the next q_j leaving like its last end, which straddles by construction
    (also where round-off, amplified by e^(lambda T_E), makes the exit ways of
    neighbouring points interleave).
    """
    m = len(q) - 1
    k = int(np.argmax(T_e))
    if 0 < k < m and walls[k - 1] == ends[0] and walls[k + 1] == ends[1]:
        return q[k - 1:k + 2].copy(), T_e[k - 1:k + 2].copy()
    first = walls == ends[0]
    lo = int(np.argmin(first)) - 1 if not first.all() else m
    later = np.flatnonzero(walls[lo + 1:] == ends[1]) if lo >= 0 else np.array([], dtype=int)
    if later.size == 0:
        return None
    hi = lo + 1 + int(later[0])
    if hi - lo == m:
        return None
    if hi - lo == 1:
        centre, t_c = 0.5 * (q[lo] + q[hi]), np.nan
    else:
        c = lo + 1 + int(np.argmax(T_e[lo + 1:hi]))
        centre, t_c = q[c], T_e[c]
    return np.stack([q[lo], centre, q[hi]]), np.array([T_e[lo], t_c, T_e[hi]])


def _stuck(walls, ends, it, t_max, width) -> str:
    """Why no sub-interval of J can be chosen."""
    inner = walls[1:-1]
    others = sorted({int(w) for w in inner if w >= 0 and w not in ends})
    if others:
        names = ", ".join(WALLS[w] for w in others)
        return (f"lost the straddle after {it} rounds at width {width:.3g}: points near the "
                f"manifold leave D through its {names} wall before they separate (this piece "
                f"of the manifold is too near D's edge for the tolerance)")
    if np.any(inner < 0):
        return (f"escape times saturate at t_max = {t_max:g} across a piece of width "
                f"{width:.3g} after {it} rounds")
    return f"the escape time has no interior maximum after {it} rounds at width {width:.3g}"


def manifold_point(flow: Flow, segment, t: float = 0.0, region: Box | None = None,
                   **options) -> np.ndarray:
    """The point (2,) where the straddling ``segment`` crosses the stable manifold at time t.

    ``options`` go to ``refine_triple`` (``backward=True`` for B_U). Raises
    PimError with the reason when the refinement does not converge.
    """
    triple = refine_triple(flow, segment, t, region, **options)
    for bar in _BARS:
        bar.update()
    if not triple.converged:
        raise PimError(f"PIM refinement did not converge: {triple.reason}")
    return triple.centre.copy()


_BARS: list = []
"""The progress bars open in this process (``progress``); each refinement ticks them."""
PROGRESS_DELAY = 3.0
"""Seconds of PIM work before its progress bar shows: short work stays silent."""


@contextmanager
def progress(desc: str, enabled: bool = True) -> Iterator[None]:
    """Count the refinements (``manifold_point``) done inside the block on a tqdm bar on
    stderr, shown once the work has taken ``PROGRESS_DELAY`` seconds, and only to a terminal
    (a person watching)."""
    with tqdm(desc=desc, unit="triple", disable=None if enabled else True,
              delay=PROGRESS_DELAY, leave=False) as bar:
        _BARS.append(bar)
        try:
            yield
        finally:
            _BARS.remove(bar)


@dataclass(frozen=True)
class TriplePath:
    """Centres x_C (k, 2) of a propagated PIM triple at ``times`` (k,), and why it stopped."""

    times: np.ndarray
    centres: np.ndarray
    stopped: str


def propagate_triple(
    flow: Flow,
    triple: PimTriple,
    dt: float,
    steps: int,
    region: Box | None = None,
    **options,
) -> TriplePath:
    """The paper's "propagating the triple forward in time" (Sec. III-A).

    Each round advects x_L, x_C, x_R by ``dt`` (backward in time with
    ``backward=True`` among ``options``), takes the segment J through the new
    x_L, x_R, which still straddles, and refines it again at the new time.
    The centres trace the stable set B_S (B_U backward). Stops early when x_C
    leaves D or a refinement fails, and says so.
    """
    region = flow.domain if region is None else region
    backward = bool(options.get("backward", False))
    if not (dt > 0 and math.isfinite(dt)):
        raise PimError(f"dt must be a finite number > 0, got {dt!r}")
    sign = -1.0 if backward else 1.0
    t = triple.t
    times, centres = [t], [triple.centre.copy()]
    points, stopped = triple.points, f"done {steps} steps"
    for _ in range(steps):
        moved = advect(flow, points, t, sign * dt, tol=options.get("integration_tol", 1e-4),
                       boundary="extend", engine=options.get("engine", "auto"))
        t = t + sign * dt
        if not region.contains(moved[1]):
            stopped = f"x_C left D at t = {t:g}"
            break
        if np.linalg.norm(moved[2] - moved[0]) == 0:
            points = moved
        else:
            try:
                new = refine_triple(flow, moved[[0, 2]], t, region, **options)
            except PimError as err:
                stopped = f"refinement failed at t = {t:g}: {err}"
                break
            if not new.converged:
                stopped = f"refinement stopped at t = {t:g}: {new.reason}"
                break
            points = new.points
        times.append(t)
        centres.append(points[1].copy())
    return TriplePath(np.array(times), np.array(centres), stopped)
