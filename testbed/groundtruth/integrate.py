"""Particle integration for the ground truth: flow maps and escape times.

Fixed steps chosen per flow from an error model (``SCHEMES``): classical RK4
(``rk4_steps``) for escape times and PIM, and for the flow maps of gridded
flows, whose interpolated velocity gains nothing from a higher order; the
eighth-order DOP853 step (``dop853_steps``) for the FTLE flow maps of analytic
flows (``scheme_for``). A fixed step lets every particle of a grid advance in
lock-step, which is what makes the compiled loops fast. The evidence, on the
double-gyre benchmark (``benchmarks/ftle_double_gyre.py``, interior max FTLE
error against a full-field DOP853 at rtol = 1e-12): RK4 falls as h^4 (3.6e-4 at
187 steps over T = 16, 3.8e-5 at 331), DOP853 as h^8 (1.4e-4 at 24 steps,
1.6e-5 at 32, 7e-7 at 48), so DOP853 reaches the same error with 3x fewer
velocity evaluations. The steps are those of ``testbed.flows.steppers``; flows with a
compiled kernel run in numba loops (``_kernels``), the others in vectorized numpy.

Leaving the domain (``BOUNDARIES``): ``"stop"`` holds a particle where it
crosses the domain's edge: gridded data ends there. ``"extend"`` integrates
the flow's formula beyond the domain, out to the domain grown by ``reach``
times its width and height on every side, and holds particles there: the
boundary flows' velocity grows without bound away from their curve, and a
fixed step that suits the arena cannot follow them (their FTLE turns to
noise). The step is chosen from the rates sampled over that whole box.
A particle whose velocity has no value (a gridded flow's NaN cells: land,
masked PIV vectors) leaves the domain there, under every policy: it is held
at the start of that step, and its escape wall is ``NO_GO`` (4).
``"auto"`` stops gridded flows and extends analytic ones, the double gyres
included: their walls are invariant (mu = 0) or inflowing (mu > 0), so only
integration error crosses them, and stopping there froze wall-hugging
particles and made the benchmark's FTLE error 14x larger (1.8e-4 instead of
1.3e-5 at tol = 1e-4); extended, such a particle just follows the mirrored
gyre for the O(h^5) it strayed.
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from testbed.flows import GriddedFlow, KernelFlow
from testbed.flows.base import Box, Flow, FlowError
from testbed.flows.steppers import (
    DOP853_A,
    DOP853_B,
    DOP853_STAGES,
    dop853_step_numpy,
    rk4_step_numpy,
)
from testbed.groundtruth import _kernels
from testbed.groundtruth._kernels import NO_GO
from testbed.os_signals import held

__all__ = [
    "BOUNDARIES", "ENGINES", "SCHEMES", "advect", "dop853_steps", "escape_times", "flow_rate",
    "integration_box", "rk4_steps", "scheme_for", "wall_policy",
]

BOUNDARIES = ("auto", "extend", "stop")
ENGINES = ("auto", "numba", "numpy")
SCHEMES = ("auto", "dop853", "rk4")

_PARALLEL_MIN = 256
"""Fewest particles for which the escape-time loop runs on several threads."""
_WALL_MARGIN = 1e-9
"""Relative to the domain size: particles riding an edge may round off across it."""
_BATCH_STEPS = 1_000_000
"""Particle-steps per call of a compiled loop (about 0.1 s): each call holds SIGINT and SIGTERM
back (``testbed.os_signals.held``: numba calls back into Python, where an interrupt crashed the
process), so they wait at most one batch."""


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise FlowError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")
    return value


def _gridded(flow: Flow) -> bool:
    """Whether ``flow`` is (a transform of) a ``GriddedFlow``."""
    while hasattr(flow, "flow"):
        flow = flow.flow
    return isinstance(flow, GriddedFlow)


def wall_policy(flow: Flow, boundary: str = "auto") -> str:
    """``"extend"`` or ``"stop"``: ``boundary`` resolved for ``flow`` (module docstring)."""
    if _choice("boundary", boundary, BOUNDARIES) != "auto":
        return boundary
    return "stop" if _gridded(flow) else "extend"


def scheme_for(flow: Flow, scheme: str = "auto") -> str:
    """``"rk4"`` or ``"dop853"``: ``scheme`` resolved for ``flow``; ``"auto"`` is RK4 for
    gridded flows and DOP853 for analytic ones (module docstring)."""
    if _choice("scheme", scheme, SCHEMES) != "auto":
        return scheme
    return "rk4" if _gridded(flow) else "dop853"


def integration_box(flow: Flow, boundary: str = "auto", reach: float = 1.0) -> Box:
    """Where particles are integrated: the domain (``"stop"``) or the domain grown by
    ``reach`` times its size on every side (``"extend"``)."""
    box = flow.domain
    if wall_policy(flow, boundary) == "stop":
        return box
    if not (isinstance(reach, int | float) and 0 <= reach < math.inf):
        raise FlowError(f"reach must be a finite number >= 0, got {reach!r}")
    dx, dy = reach * box.width, reach * box.height
    return Box(box.xmin - dx, box.xmax + dx, box.ymin - dy, box.ymax + dy)


def flow_rate(flow: Flow, t0: float, T: float, box: Box | None = None) -> float:
    """Largest spectral norm of the Jacobian (and relative time rate of the velocity)
    sampled at the cell centres of a 10 x 10 grid of ``box`` (default the domain; NaN
    samples, a gridded flow's no-go cells, left out)
    at five times of [t0, t0 + T]; cell centres keep off the singular centre of
    the star flow. The time rate is a difference that never leaves [t0, t0 + T]
    (one-sided at its ends), so a gridded flow is not asked for a time outside
    its span when the integration lies inside it. Memoized per (flow object, t0,
    T, box): the PIM refinement asks for the same rate hundreds of times."""
    return _flow_rate(flow, float(t0), float(T), flow.domain if box is None else box)


@functools.lru_cache(maxsize=256)
def _flow_rate(flow: Flow, t0: float, T: float, box: Box) -> float:
    centres = (np.arange(10) + 0.5) / 10
    gx, gy = np.meshgrid(box.xmin + box.width * centres, box.ymin + box.height * centres)
    xy = np.stack([gx, gy], axis=-1).reshape(-1, 2)
    times = [t0] if flow.steady else list(t0 + T * np.linspace(0.0, 1.0, 5))
    rate = 0.0
    for t in times:
        jac = flow.jacobian(t, xy)
        jac = jac[np.isfinite(jac).all(axis=(-2, -1))]
        rate = max(rate, float(np.max(np.linalg.norm(jac, ord=2, axis=(-2, -1)), initial=0.0)))
    if not flow.steady:
        dt = min(1e-6 * max(abs(T), 1.0), abs(T) / 8)
        lo, hi = min(t0, t0 + T), max(t0, t0 + T)
        speed = max(_largest(np.linalg.norm(flow.velocity(t, xy), axis=-1)) for t in times)
        change = max(
            _largest(np.linalg.norm(flow.velocity(min(t + dt, hi), xy)
                                - flow.velocity(max(t - dt, lo), xy), axis=-1))
            / (min(t + dt, hi) - max(t - dt, lo))
            for t in times
        )
        if speed > 0:
            rate = max(rate, change / speed)
    if not math.isfinite(rate):
        raise FlowError(f"{flow.slug}: the velocity gradient is not finite in {box.as_tuple()}")
    return rate


def _largest(values: np.ndarray) -> float:
    """The largest value that is not NaN (a sample in a no-go cell), 0 if there is none."""
    return float(np.max(values[~np.isnan(values)], initial=0.0))


def _checked_rate(flow: Flow, t0: float, T: float, tol: float, box: Box | None) -> float | None:
    """The largest rate sampled in ``box`` over [t0, t0 + T] (``flow_rate``) that a step rule
    sizes its step by, after checking ``tol`` and ``T``; None where one step covers the span
    (T = 0 or a flow at rest)."""
    if not (isinstance(tol, int | float) and tol > 0):
        raise FlowError(f"tol must be a number > 0, got {tol!r}")
    if not math.isfinite(T):
        raise FlowError(f"integration time T must be finite, got {T!r}")
    if T == 0:
        return None
    rate = flow_rate(flow, t0, T, box)
    return rate if rate != 0 else None


def rk4_steps(flow: Flow, t0: float, T: float, tol: float = 1e-4,
              box: Box | None = None) -> tuple[int, float]:
    """(n, h): n RK4 steps of signed length h = T / n covering [t0, t0 + T].

    RK4 on a linear saddle of rate r makes a relative stretching error of
    (r h)^5 / 120 per step, an FTLE error of r (r h)^4 / 120; h is chosen so
    that this is ``tol`` at the largest rate sampled in ``box`` (``flow_rate``).
    """
    rate = _checked_rate(flow, t0, T, tol, box)
    if rate is None:
        return 1, float(T)
    h = (120.0 * tol / rate) ** 0.25 / rate
    n = max(1, math.ceil(abs(T) / h))
    return n, T / n


def _dop853_error(z: float) -> float:
    """|log R(z) - z| / z: the relative FTLE error of fixed DOP853 steps of a linear saddle
    with rate r at z = r h, from the step's stability function R(z) = 1 + z b^T (I - z A)^-1 1."""
    stages = np.linalg.solve(np.eye(DOP853_STAGES) - z * DOP853_A, np.ones(DOP853_STAGES))
    return abs(math.log1p(z * float(DOP853_B @ stages)) - z) / z


_DOP853_Z_MAX = 3.0
"""The largest r h taken: the model error there is 1.4e-4 r, well inside the step's stability."""


@functools.lru_cache(maxsize=64)
def _dop853_z(tol_over_rate: float) -> float:
    """The largest z = r h <= ``_DOP853_Z_MAX`` whose model error is at most ``tol / r``."""
    if _dop853_error(_DOP853_Z_MAX) <= tol_over_rate:
        return _DOP853_Z_MAX
    lo, hi = 0.0, _DOP853_Z_MAX
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _dop853_error(mid) <= tol_over_rate else (lo, mid)
    return lo


def dop853_steps(flow: Flow, t0: float, T: float, tol: float = 1e-5,
                 box: Box | None = None) -> tuple[int, float]:
    """(n, h): n fixed DOP853 steps of signed length h = T / n covering [t0, t0 + T].

    As ``rk4_steps``, from the linear saddle: h is the longest step whose FTLE error
    r |log R(r h) - r h| / (r h) (``_dop853_error``, about 4e-8 r (r h)^8) is ``tol`` at
    the largest rate r sampled in ``box``. On the double-gyre benchmark the field's
    interior max error is about 5x this model (the most sensitive trajectory).
    """
    rate = _checked_rate(flow, t0, T, tol, box)
    if rate is None:
        return 1, float(T)
    n = max(1, math.ceil(abs(T) * rate / _dop853_z(tol / rate)))
    return n, T / n


STEPS = {"rk4": rk4_steps, "dop853": dop853_steps}
"""The step count of each scheme."""
DEFAULT_TOL = {"rk4": 1e-4, "dop853": 1e-5}
"""Each scheme's default ``tol``: DOP853's meets the double-gyre benchmark's goal (an interior
max FTLE error of 5e-5, below numbacs' 2e-4) in 27 steps."""


def _points(xy) -> np.ndarray:
    xy = np.asarray(xy, dtype=float)
    if xy.ndim == 0 or xy.shape[-1] != 2:
        raise FlowError(f"points must have shape (..., 2), got shape {xy.shape}")
    return xy


def _batches(size: int, n: int) -> list[slice]:
    """Slices of ``size`` particles with about ``_BATCH_STEPS`` particle-steps each (``n`` steps
    per particle). Every particle is integrated on its own, so a batched result is bit for bit
    the one-shot result."""
    batch = max(1, _BATCH_STEPS // max(n, 1))
    return [slice(lo, min(lo + batch, size)) for lo in range(0, size, batch)]


def _compiled(flow: Flow, engine: str, inline: bool = False):
    """The flow's kernel for ``engine`` (None: numpy); ``inline`` asks a ``KernelFlow`` for
    its lock-step kernel (``KernelFlow.compiled``)."""
    if _choice("engine", engine, ENGINES) == "numpy":
        compiled = None
    elif inline and isinstance(flow, KernelFlow):
        compiled = flow.compiled(inline=True)
    else:
        compiled = flow.compiled()
    if engine == "numba" and compiled is None:
        raise FlowError(f"{flow.slug} has no compiled kernel; use engine 'auto' or 'numpy'")
    return compiled


_STEP_NUMPY = {"rk4": rk4_step_numpy, "dop853": dop853_step_numpy}


def _exit_wall_numpy(old: np.ndarray, new: np.ndarray, box: Box, margin: float) -> np.ndarray:
    """Vectorized ``_kernels.exit_wall`` for steps old -> new (N, 2): wall or -1 per step."""
    bounds = np.array([box.xmin - margin, box.xmax + margin, box.ymin - margin, box.ymax + margin])
    axis = np.array([0, 0, 1, 1])
    start, end = old[:, axis], new[:, axis]
    outside = np.where([True, False, True, False], end < bounds, end > bounds)
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(outside, (bounds - start) / (end - start), np.inf)
    wall = np.argmin(frac, axis=1)
    return np.where(np.isfinite(frac[np.arange(len(frac)), wall]), wall, -1)


def _wall_step_numpy(velocity, t: float, old: np.ndarray, h: float, walls: np.ndarray,
                     box: Box, step=rk4_step_numpy) -> tuple[np.ndarray, np.ndarray]:
    """Vectorized ``_kernels.wall_step`` for points ``old`` (N, 2) leaving by ``walls`` (N,),
    ``step`` one of ``_STEP_NUMPY``."""
    bound = np.array(box.as_tuple())[walls]
    axis = walls // 2
    rows = np.arange(len(old))
    g_lo = old[rows, axis] - bound
    end = step(velocity, t, old, h)
    g_hi = end[rows, axis] - bound
    lo, hi = np.zeros(len(old)), np.ones(len(old))
    f, point = np.ones(len(old)), end
    side = np.zeros(len(old), dtype=int)
    active = (g_lo != 0) & (g_lo * g_hi < 0)
    scale = np.abs(bound) + np.abs(g_hi - g_lo)
    for _ in range(30):
        if not active.any():
            break
        f = np.where(active, hi - g_hi * (hi - lo) / np.where(active, g_hi - g_lo, 1.0), f)
        point = np.where(active[:, None], step(velocity, t, old, f * h), point)
        g = point[rows, axis] - bound
        active &= np.abs(g) > 1e-14 * scale
        low = active & (g * g_lo > 0)
        high = active & ~low
        g_hi = np.where(low & (side == -1), 0.5 * g_hi, g_hi)
        g_lo = np.where(high & (side == 1), 0.5 * g_lo, g_lo)
        lo, g_lo = np.where(low, f, lo), np.where(low, g, g_lo)
        hi, g_hi = np.where(high, f, hi), np.where(high, g, g_hi)
        side = np.where(low, -1, np.where(high, 1, side))
    start = (g_lo == 0) | (g_lo * g_hi > 0)
    f = np.where(start, 0.0, f)
    point = np.where(start[:, None], old, point)
    point[rows, axis] = np.where(start, point[rows, axis], bound)
    return f, point


def advect(
    flow: Flow,
    xy,
    t0: float,
    T: float,
    *,
    tol: float | None = None,
    boundary: str = "auto",
    reach: float = 1.0,
    engine: str = "auto",
    scheme: str = "rk4",
) -> np.ndarray:
    """The flow map Phi_{t0}^{t0+T}(xy) of points (..., 2); T < 0 integrates backward.

    Fixed steps of ``scheme`` (``SCHEMES``, resolved by ``scheme_for``) chosen by its
    ``STEPS`` model at ``tol`` (default ``DEFAULT_TOL`` of the scheme); particles are held
    where they leave ``integration_box(flow, boundary, reach)`` (and never move if they
    start outside it) or reach a NaN velocity.
    """
    xy = _points(xy)
    scheme = scheme_for(flow, scheme)
    box = integration_box(flow, boundary, reach)
    n, h = STEPS[scheme](flow, t0, T, DEFAULT_TOL[scheme] if tol is None else tol, box)
    margin = _WALL_MARGIN * max(box.width, box.height)
    flat = xy.reshape(-1, 2)
    compiled = _compiled(flow, engine, inline=scheme == "dop853")
    if compiled is not None:
        out = np.empty_like(flat)
        bounds, threads = np.array(box.as_tuple()), 4 * numba.get_num_threads()
        cost = 3 * n if scheme == "dop853" else n  # 12 stages against RK4's 4
        for rows in _batches(len(flat), cost):
            x, y = flat[rows, 0].copy(), flat[rows, 1].copy()
            with held():
                if scheme == "dop853":
                    out[rows, 0], out[rows, 1] = _kernels.lockstep_flow_map(compiled.kernel)(
                        compiled.params, x, y, float(t0), float(h), int(n), bounds, margin)
                else:
                    out[rows, 0], out[rows, 1] = _kernels.flow_map(compiled.kernel)(
                        compiled.params, x, y, float(t0), float(h), int(n), bounds, margin,
                        threads)
        return out.reshape(xy.shape)
    step = _STEP_NUMPY[scheme]
    out = flat.copy()
    alive = box.contains(out)
    for k in range(n):
        idx = np.flatnonzero(alive)
        old = out[idx]
        new = step(flow.velocity, t0 + k * h, old, h)
        wall = _exit_wall_numpy(old, new, box, margin)
        left = wall >= 0
        if left.any():
            _, new[left] = _wall_step_numpy(flow.velocity, t0 + k * h, old[left], h, wall[left],
                                            box, step)
            alive[idx[left]] = False
        no_go = ~np.isfinite(new).all(axis=1)
        new[no_go] = old[no_go]
        alive[idx[no_go]] = False
        out[idx] = new
    return out.reshape(xy.shape)


def escape_times(
    flow: Flow,
    xy,
    t0: float,
    region: Box,
    t_max: float,
    *,
    backward: bool = False,
    tol: float = 1e-4,
    engine: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """(T_E, wall) for points (..., 2): the escape time from the closed ``region`` D
    (paper Sec. III-A), capped at ``t_max``, and the wall crossed (0 xmin, 1 xmax,
    2 ymin, 3 ymax; -1 still inside at the cap; ``NO_GO`` reached a NaN cell).
    ``backward`` integrates toward t0 - t_max, i.e. escape under the time-reversed flow.
    """
    xy = _points(xy)
    if not (t_max > 0 and math.isfinite(t_max)):
        raise FlowError(f"t_max must be a finite number > 0, got {t_max!r}")
    sign = -1.0 if backward else 1.0
    n, h = rk4_steps(flow, t0, sign * t_max, tol, region)
    flat = xy.reshape(-1, 2)
    compiled = _compiled(flow, engine)
    if compiled is not None:
        times, walls = np.empty(len(flat)), np.empty(len(flat), dtype=np.int64)
        bounds = np.array(region.as_tuple())
        loop = _kernels.escape(compiled.kernel, parallel=len(flat) >= _PARALLEL_MIN)
        for rows in _batches(len(flat), n):
            with held():
                times[rows], walls[rows] = loop(
                    compiled.params, flat[rows, 0].copy(),
                    flat[rows, 1].copy(), float(t0), float(h), int(n), bounds,
                )
        return times.reshape(xy.shape[:-1]), walls.reshape(xy.shape[:-1])
    centre = np.array([[(region.xmin + region.xmax) / 2, (region.ymin + region.ymax) / 2]])
    walls = _exit_wall_numpy(np.repeat(centre, len(flat), axis=0), flat, region, 0.0)
    times = np.where(walls >= 0, 0.0, float(n * abs(h)))
    pos = flat.copy()
    for k in range(n):
        idx = np.flatnonzero(walls < 0)
        if idx.size == 0:
            break
        new = rk4_step_numpy(flow.velocity, t0 + k * h, pos[idx], h)
        wall = _exit_wall_numpy(pos[idx], new, region, 0.0)
        no_go = ~np.isfinite(new).all(axis=1)
        times[idx[no_go]] = k * abs(h)
        walls[idx[no_go]] = NO_GO
        idx, new, wall = idx[~no_go], new[~no_go], wall[~no_go]
        left = wall >= 0
        if left.any():
            frac, _ = _wall_step_numpy(flow.velocity, t0 + k * h, pos[idx[left]], h, wall[left],
                                       region)
            times[idx[left]] = (k + frac) * abs(h)
            walls[idx[left]] = wall[left]
        pos[idx] = new
    return times.reshape(xy.shape[:-1]), walls.reshape(xy.shape[:-1])
