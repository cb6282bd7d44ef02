"""The ground truth a run is scored against, behind one interface.

``CurveTruth``: an analytic curve (gamma = 0 of a boundary flow, a line of
the saddle), static. ``ManifoldTruth``: the stable manifold of a possibly
time-dependent flow from the PIM-triple procedure, recomputed every
``every`` time units inside a region D (for the double gyre).
``PolylineTruth``: a curve given as a polyline, closed or open, static or
moving (``kind = "curve"``, a file). ``LevelSetTruth``: the zero level of a
gridded scalar field (``kind = "levelset"``, a file). ``RidgeTruth``: the
flow's own FTLE ridge near the team (``kind = "ftle-ridge"``). The kinds are
described in docs/design.md "Ground truth and scores".
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import OrderedDict

import numpy as np

from testbed.errors import UsageError
from testbed.flows.base import AnalyticCurve, Box, Flow, FlowError
from testbed.groundtruth.crest import crest
from testbed.groundtruth.curves import (
    Projection,
    Segments,
    hausdorff,
    inside_closed,
    project,
    project_each,
    resample,
    side_each,
    side_of_polyline,
)
from testbed.groundtruth.ftle import Grid, ftle_series
from testbed.groundtruth.levelset import LevelSet
from testbed.groundtruth.manifold import manifold
from testbed.groundtruth.pim import PimError
from testbed.settings.scenario import Scenario, TracedTruth

__all__ = ["Truth", "CurveTruth", "ManifoldTruth", "PolylineTruth", "RidgeTruth",
           "LevelSetTruth", "TruthRecord", "build_truth", "read_curve", "read_levelset"]


class Truth(ABC):
    """Distances and sides relative to the true boundary at time t.

    ``t`` has shape (T,); points ``xy`` have shape (T, M, 2); results (T, M).
    """

    window: Box
    period: float | None = None
    """Arc length of a closed boundary (to unwrap arc positions), else None."""

    @abstractmethod
    def distance(self, t: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Euclidean distance to the boundary."""

    @abstractmethod
    def side(self, t: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """-1, 0 or +1: which side of the boundary each point is on."""

    @abstractmethod
    def arc_position(self, t: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Arc length along the boundary of each point's closest point."""

    @abstractmethod
    def polylines(self, t: float) -> list[np.ndarray]:
        """The boundary at time t as (n, 2) polylines, for figures."""

    @abstractmethod
    def anchor(self, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The boundary point nearest ``point`` at t = 0 and the unit normal there."""

    @abstractmethod
    def record(self) -> TruthRecord:
        """The boundary as drawn over the run, for figures made after it (``TruthRecord``)."""


class CurveTruth(Truth):
    """A static analytic curve, sampled finely for distances (error ~ kappa h^2 / 8)."""

    def __init__(self, curve: AnalyticCurve, window: Box, samples: int = 20001):
        self.curve, self.window = curve, window
        self.line = curve.polyline(samples)
        self.segments = Segments(self.line)
        closed = np.allclose(self.line[0], self.line[-1])
        self.period = float(np.sum(np.linalg.norm(np.diff(self.line, axis=0), axis=1))) \
            if closed else None

    def distance(self, t, xy):
        return self.segments.project(xy, method="tree").distance

    def side(self, t, xy):
        return np.sign(self.curve.gamma(xy))

    def arc_position(self, t, xy):
        return self.segments.project(xy, method="tree").arclength

    def polylines(self, t):
        return [self.line]

    def record(self):
        return TruthRecord(self.window, np.zeros(1), self.line[None])

    def anchor(self, point):
        c = self.segments.project(point, method="tree").point
        for _ in range(3):  # Newton steps onto gamma = 0 from the polyline's chord
            g, grad = self.curve.gamma(c), self.curve.grad(c)
            c = c - g * grad / (grad @ grad)
        grad = self.curve.grad(c)
        return c, grad / np.linalg.norm(grad)


def _common_vertices(lines: list[np.ndarray], floor: float) -> tuple[np.ndarray, bool]:
    """Polylines traced at several times on one vertex count, (K, n, 2), and whether all are
    closed (their repeated last vertex dropped). The vertices are equally spaced in arc length,
    at most the shortest chord of any (but at least ``floor``) apart: they lie on each polyline
    and follow it as closely as its own vertices do."""
    closed = all(np.array_equal(line[0], line[-1]) for line in lines)
    lengths = [np.linalg.norm(np.diff(line, axis=0), axis=1) for line in lines]
    shortest = max(min(float(d.min()) for d in lengths), floor)
    count = int(np.ceil(max(float(d.sum()) for d in lengths) / shortest)) + 1
    return np.stack([resample(line, count + 1)[:-1] if closed else resample(line, count)
                     for line in lines]), closed


def _right_normal(line: np.ndarray, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The point of ``line`` nearest ``point`` and the unit normal to the right of it there."""
    hit = project(line, point)
    k = int(hit.segment)
    tangent = line[k + 1] - line[k]
    return hit.point, np.array([tangent[1], -tangent[0]]) / np.linalg.norm(tangent)


class PolylineTruth(Truth):
    """A boundary given as a polyline: ``points`` (K, n, 2) at ``times`` (K,), interpolated
    linearly in time vertex by vertex (K = 1: static); NaN vertices are left out.

    Signed side: of a ``closed`` curve, -1 inside (nonzero winding number) and +1 outside, as
    gamma of the star; of an open one, +1 right of its direction and -1 left where a normal
    projection onto it exists, and beyond its ends 0, where the truth says nothing, or with
    ``extend`` the side of its end segments' lines extended. A closed curve is turned
    counter-clockwise, so that its right is its outside.
    """

    def __init__(self, window: Box, times: np.ndarray, points: np.ndarray, closed: bool,
                 extend: bool = False):
        self.window, self.closed, self.extend = window, bool(closed), extend
        self.times = np.asarray(times, dtype=float).reshape(-1)
        self.points = np.asarray(points, dtype=float).reshape(len(self.times), -1, 2).copy()
        if self.closed:
            first = self.line(float(self.times[0]))
            x, y = first[:, 0], first[:, 1]
            if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0:
                self.points = self.points[:, ::-1].copy()
        lengths = np.linalg.norm(np.diff(self.line(float(self.times[0])), axis=0), axis=1)
        self.period = float(lengths.sum()) if self.closed else None
        self._finite = bool(np.isfinite(self.points).all())

    def line(self, t: float) -> np.ndarray:
        """(n, 2) the polyline at time ``t``, closed ones with their first vertex last too."""
        k = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 1))
        line = self.points[k]
        if k + 1 < len(self.times):
            w = min(max((t - self.times[k]) / (self.times[k + 1] - self.times[k]), 0.0), 1.0)
            line = (1 - w) * line + w * self.points[k + 1]
        line = line[np.isfinite(line).all(axis=1)]
        if self.closed and len(line) and not np.array_equal(line[0], line[-1]):
            line = np.vstack([line, line[:1]])
        return line

    def _projection(self, t, xy) -> tuple[np.ndarray, np.ndarray, Projection] | None:
        """The polyline at each time of ``t`` (T, n, 2), the points ``xy`` (T, ..., 2) as
        (T, M, 2) and their projection onto it, all times at once (``project_each``, bit for bit
        ``project`` time by time); None where that does not apply (a static or closed curve, NaN
        vertices, a vertex repeated), and the caller goes time by time."""
        t, xy = np.asarray(t, dtype=float), np.asarray(xy, dtype=float)
        if len(self.times) == 1 or self.closed or not len(t) or not self._finite:
            return None
        k = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 1)
        lines = self.points[k]  # each time's as ``line``: interpolated up to the last time
        inner = np.flatnonzero(k + 1 < len(self.times))
        if len(inner):
            ki = k[inner]
            w = np.clip((t[inner] - self.times[ki]) / (self.times[ki + 1] - self.times[ki]),
                        0.0, 1.0)[:, None, None]
            lines[inner] = (1 - w) * self.points[ki] + w * self.points[ki + 1]
        if (np.diff(lines, axis=1) == 0).all(axis=-1).any():
            return None
        flat = xy.reshape(len(t), -1, 2)
        return lines, flat, project_each(lines, flat)

    def _each_time(self, t, xy, fn):
        t = np.asarray(t, dtype=float)
        if len(self.times) == 1:
            return fn(xy, self.line(float(self.times[0])))
        out = np.empty(xy.shape[:-1])
        for k, tk in enumerate(t):
            out[k] = fn(xy[k], self.line(float(tk)))
        return out

    def _side(self, p, line):
        if self.closed:
            return np.where(inside_closed(line, p), -1, 1) * (project(line, p).distance > 0)
        return -side_of_polyline(line, p, extend=self.extend)

    def distance(self, t, xy):
        if (at_once := self._projection(t, xy)) is not None:
            return at_once[2].distance.reshape(np.shape(xy)[:-1])
        return self._each_time(t, xy, lambda p, line: project(line, p).distance)

    def side(self, t, xy):
        if (at_once := self._projection(t, xy)) is not None:
            side = -side_each(*at_once, extend=self.extend).astype(float)
            return side.reshape(np.shape(xy)[:-1])
        return self._each_time(t, xy, self._side)

    def arc_position(self, t, xy):
        if (at_once := self._projection(t, xy)) is not None:
            return at_once[2].arclength.reshape(np.shape(xy)[:-1])
        return self._each_time(t, xy, lambda p, line: project(line, p).arclength)

    def polylines(self, t):
        return [self.line(t)]

    def record(self):
        points = np.concatenate([self.points, self.points[:, :1]], axis=1) if self.closed \
            else self.points
        return TruthRecord(self.window, self.times, points)

    def anchor(self, point):
        return _right_normal(self.line(float(self.times[0])), np.asarray(point, dtype=float))


class ManifoldTruth(PolylineTruth):
    """The PIM-triple stable manifold of a possibly time-dependent flow inside a region D.

    At times 0, every, 2 every, ... the manifold at that time is traced by PIM continuation
    (``testbed.groundtruth.manifold``, escape times capped at ``horizon``) from a segment of
    half-width ``half_width`` across it: at t = 0 the horizontal one centred on ``start``, later
    the one along the normal of the previous time's manifold at its point nearest ``start``
    (the manifold moves: docs/design.md "Ground truth and scores"). Ordered along the curve,
    it may be a closed loop or fold back across a height. Between those times the manifold is
    interpolated linearly, each time's polyline resampled to a common number of vertices by arc
    length. Beyond its ends, where D's edge cuts it, the side is that of the end segments'
    lines extended (the manifold goes on outside D).

    Resolution, the check: points are at most D's height / (``levels`` - 1) apart, closer where
    the manifold bends, so that each chord stays within a tolerance of its arc
    (``manifold``'s ``chord``). Starting from ``accuracy`` d_min, the tolerance is halved until
    two successive tracings at t = 0 lie within ``accuracy`` d_min of each other (Hausdorff
    distance over the part both cover, ``curves.hausdorff``); the finer of the two is kept and
    its tolerance used at every time. The chord error falls as h^2, so the kept polyline is
    within about ``accuracy`` / 3 d_min of the converged one. ``chord`` and ``converged_by``
    (that last Hausdorff distance) say what the check found.
    """

    HALVINGS = 6
    """The most halvings of the chord tolerance before the resolution check gives up."""

    def __init__(self, flow: Flow, region: Box, start, half_width: float, every: float,
                 duration: float, horizon: float, levels: int, window: Box, d_min: float,
                 accuracy: float = 0.01):
        self.every = every
        start = np.asarray(start, dtype=float)
        options = {"t_max": horizon, "tol": 1e-6 * region.width,
                   "spacing": region.height / (levels - 1)}
        self.chord, self.converged_by, first = self._resolve(flow, region, start, half_width,
                                                             accuracy * d_min, options)
        options["chord"] = self.chord
        times = every * np.arange(int(np.ceil(duration / every)) + 1)
        lines = [first]
        for t in times[1:]:
            point, normal = _right_normal(lines[-1], start)
            seg = np.stack([point - half_width * normal, point + half_width * normal])
            lines.append(self._trace(flow, seg, region, float(t), options))
        points, closed = _common_vertices(lines, options["spacing"] / 16)
        super().__init__(window, times, points, closed, extend=True)

    @staticmethod
    def _trace(flow, segment, region, t, options) -> np.ndarray:
        """(n, 2) the manifold at ``t`` through ``segment``, its second end on its right."""
        try:
            lines = manifold(flow, segment, region, t, **options)
        except PimError as err:
            raise FlowError(f"the PIM truth found no manifold across the segment "
                            f"{np.round(segment, 6).tolist()} at t = {t:g}: {err}") from None
        line = lines[0]
        if len(line) < 2:
            raise FlowError(f"the PIM truth found fewer than 2 manifold points inside {region} "
                            f"at t = {t:g}; widen the region or half_width")
        return line[::-1].copy() if side_of_polyline(line, segment[1]) > 0 else line

    @classmethod
    def _resolve(cls, flow, region, start, half_width, tolerance, options):
        """The chord tolerance that passes the resolution check (class docstring), the
        Hausdorff distance of its tracing to the coarser one, and that tracing (at t = 0)."""
        segment = np.stack([start - [half_width, 0.0], start + [half_width, 0.0]])
        chord = tolerance
        coarse = cls._trace(flow, segment, region, 0.0, {**options, "chord": chord})
        for _ in range(cls.HALVINGS):
            fine = cls._trace(flow, segment, region, 0.0, {**options, "chord": chord / 2})
            gap = hausdorff(coarse, fine, common=True)
            if gap < tolerance:
                return chord / 2, gap, fine
            coarse, chord = fine, chord / 2
        raise FlowError(f"the PIM truth did not converge to {tolerance:g} (accuracy x d_min) "
                        f"in {cls.HALVINGS} halvings of its chord tolerance: successive "
                        f"tracings at {chord:g} are {gap:g} apart; raise truth.levels")


class RidgeTruth(PolylineTruth):
    """The flow's own FTLE ridge near the team (``kind = "ftle-ridge"``), for data with no other
    truth: at times 0, every, 2 every, ... the forward FTLE field over ``horizon`` (the stable
    manifold's analogue, the unstable one's on the time-reversed flow; ``groundtruth.ftle.
    ftle_series``, which computes a steady flow's field once) on a grid of ``nodes`` along the
    longer side of ``region``, and its crest
    line (``groundtruth.crest``) through a segment of half-width ``half_width`` across it: at
    t = 0 the horizontal one centred on ``start``, later the one along the normal of the
    previous time's ridge at its point nearest ``start``. Interpolated in time as
    ``ManifoldTruth``; no side past the ridge's ends. An FTLE ridge is as sharp as its grid: it
    lies within about one grid spacing of the manifold (tests/testbed/test_truth_kinds.py).
    """

    def __init__(self, flow: Flow, region: Box, start, half_width: float, every: float,
                 duration: float, horizon: float, nodes: int, window: Box):
        self.every, self.grid = every, Grid.covering(region, nodes)
        start = np.asarray(start, dtype=float)
        times = every * np.arange(int(np.ceil(duration / every)) + 1)
        lines, normal, point = [], np.array([1.0, 0.0]), start
        x, y = self.grid.x, self.grid.y
        for t, field in zip(times, ftle_series(flow, self.grid, times, horizon), strict=True):
            seg = np.stack([point - half_width * normal, point + half_width * normal])
            try:
                line = crest(field, x, y, seg)
            except FlowError as err:
                raise FlowError(f"the FTLE-ridge truth at t = {t:g}: {err}") from None
            if len(line) < 2:
                raise FlowError(f"the FTLE-ridge truth at t = {t:g}: the ridge through "
                                f"{np.round(seg, 6).tolist()} is a single point")
            lines.append(line)
            point, normal = _right_normal(line, start)
        points, closed = _common_vertices(lines, 0.25 * float(x[1] - x[0]))
        super().__init__(window, times, points, closed)


class LevelSetTruth(Truth):
    """The zero level of a gridded field (``testbed.groundtruth.levelset.LevelSet``), static:
    the side is the sign of the interpolated field (0 outside its grid), the distance is to the
    nearest of its zero contours, the arc position along that contour (the contours one after
    another)."""

    def __init__(self, levelset: LevelSet, window: Box):
        self.levelset, self.window = levelset, window
        lines = levelset.lines
        self.segments = [Segments(line) for line in lines]
        self.offsets = np.concatenate([[0.0], np.cumsum(
            [np.linalg.norm(np.diff(line, axis=0), axis=1).sum() for line in lines])])
        closed = len(lines) == 1 and np.array_equal(lines[0][0], lines[0][-1])
        self.period = float(self.offsets[-1]) if closed else None

    def _nearest(self, xy):
        hits = [segments.project(xy, method="tree") for segments in self.segments]
        distance = np.stack([h.distance for h in hits])
        best = np.argmin(distance, axis=0)
        arc = np.stack([h.arclength for h in hits]) + self.offsets[:-1].reshape(
            (-1,) + (1,) * best.ndim)
        return np.take_along_axis(distance, best[None], 0)[0], \
            np.take_along_axis(arc, best[None], 0)[0]

    def distance(self, t, xy):
        return self._nearest(xy)[0]

    def side(self, t, xy):
        return np.nan_to_num(np.sign(self.levelset.value(xy)), nan=0.0)

    def arc_position(self, t, xy):
        return self._nearest(xy)[1]

    def polylines(self, t):
        return list(self.levelset.lines)

    def record(self):
        lines = self.levelset.lines
        width = max(len(line) for line in lines)
        points = np.full((1, sum(width + 1 for _ in lines), 2), np.nan)
        for k, line in enumerate(lines):  # one NaN row between contours
            points[0, k * (width + 1):k * (width + 1) + len(line)] = line
        return TruthRecord(self.window, np.zeros(1), points)

    def anchor(self, point):
        point = np.asarray(point, dtype=float)
        line = min(self.levelset.lines, key=lambda ln: float(project(ln, point).distance))
        c = project(line, point).point
        grad = self.levelset.gradient(c)
        return c, grad / np.linalg.norm(grad)


class TruthRecord:
    """The truth's boundary at the times it was computed, written with a run (``truth.npz``)
    so that figures and videos drawn later need not compute it again.

    ``times`` (K,); ``points`` (K, M, 2), NaN where the boundary was not found at that time
    (a row of NaN between two pieces of the boundary ends one and starts the other); between
    two times the boundary is interpolated linearly, as ``ManifoldTruth`` does.
    """

    def __init__(self, window: Box, times: np.ndarray, points: np.ndarray) -> None:
        self.window, self.times, self.points = window, np.asarray(times), np.asarray(points)

    def polylines(self, t: float) -> list[np.ndarray]:
        """The boundary at time ``t`` as (n, 2) polylines."""
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        k = min(max(k, 0), len(self.times) - 1)
        line = self.points[k]
        if k + 1 < len(self.times):
            w = (t - self.times[k]) / (self.times[k + 1] - self.times[k])
            line = (1 - w) * line + w * self.points[k + 1]
        finite = np.isfinite(line).all(axis=1)
        pieces = np.split(np.arange(len(line)), np.flatnonzero(~finite))
        return [line[i[finite[i]]] for i in pieces if finite[i].sum() >= 2]

    def save(self, path) -> None:
        w = self.window
        np.savez_compressed(path, window=np.array([w.xmin, w.xmax, w.ymin, w.ymax]),
                            times=self.times, points=self.points)

    @classmethod
    def load(cls, path) -> TruthRecord:
        with np.load(path) as data:
            return cls(Box(*data["window"]), data["times"], data["points"])


def _array(data, name: str, path: str, what: str) -> np.ndarray:
    if name not in data.files:
        raise UsageError(f"[truth] {path}: no array '{name}' ({what}); the file holds "
                         f"{', '.join(data.files) or 'nothing'}")
    value = np.asarray(data[name])
    if value.dtype.kind not in "fiub":
        raise UsageError(f"[truth] {path}: array '{name}' must be numeric, got {value.dtype}")
    return value.astype(float) if value.dtype.kind != "b" else value


def _load(path: str):
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError) as err:
        raise UsageError(f"[truth] {path}: not an .npz archive of named arrays ({err})") from None


def read_curve(path: str, window: Box) -> PolylineTruth:
    """A ``kind = "curve"`` file: ``points`` (n, 2), the format ``testbed pim`` writes, or
    (nt, n, 2) with ``t`` (nt) increasing for a moving curve; ``closed`` (a boolean scalar,
    default: whether the first vertex equals the last)."""
    with _load(path) as data:
        points = _array(data, "points", path, "(n, 2) vertices, or (nt, n, 2) with t (nt)")
        if points.ndim == 2:
            points, times = points[None], np.zeros(1)
        elif points.ndim == 3:
            times = _array(data, "t", path, "(nt) times of a moving curve's points (nt, n, 2)")
            if times.shape != (len(points),) or not np.all(np.diff(times) > 0) \
                    or not np.all(np.isfinite(times)):
                raise UsageError(f"[truth] {path}: 't' must be {len(points)} increasing finite "
                                 f"times, one per row of 'points', got shape {times.shape}")
        else:
            points, times = np.zeros((1, 0, 2)), np.zeros(1)
        if points.shape[-1] != 2 or points.shape[1] < 2:
            raise UsageError(f"[truth] {path}: 'points' must be (n, 2) or (nt, n, 2) with n >= 2,"
                             f" got shape {_array(data, 'points', path, '').shape}")
        if np.isfinite(points).all(axis=-1).sum(axis=1).min() < 2:
            raise UsageError(f"[truth] {path}: 'points' has fewer than 2 finite vertices at some "
                             "time")
        first, last = points[0, 0], points[0, -1]
        closed = bool(_array(data, "closed", path, "")) if "closed" in data.files \
            else bool(np.array_equal(first, last))
    if closed and np.array_equal(first, last):
        points = points[:, :-1]
    return PolylineTruth(window, times, points, closed)


def read_levelset(path: str, window: Box) -> LevelSetTruth:
    """A ``kind = "levelset"`` file: ``x`` (nx), ``y`` (ny) and ``field`` (ny, nx)."""
    with _load(path) as data:
        x, y = _array(data, "x", path, "(nx) node x"), _array(data, "y", path, "(ny) node y")
        field = _array(data, "field", path, "(ny, nx) the scalar field whose zero is the truth")
    try:
        levelset = LevelSet(x, y, field)
    except FlowError as err:
        raise UsageError(f"[truth] {path}: {err}") from None
    box = levelset.box
    inner = Box(max(window.xmin, box.xmin), min(window.xmax, box.xmax),
                max(window.ymin, box.ymin), min(window.ymax, box.ymax))
    return LevelSetTruth(levelset, inner)


SHARED_TRUTHS = 8
"""How many traced truths a process keeps to share (``build_truth``)."""

_shared: OrderedDict[str, Truth] = OrderedDict()


def build_truth(scn: Scenario, flow: Flow) -> Truth:
    """The truth a scenario names, for the flow the robots live in (already
    time-reversed for an unstable manifold, whose stable manifold it then is).

    A traced truth (``pim``, ``ftle-ridge``: seconds of work) is built once per process for the
    same inputs and shared, read only, by every run that needs it: the seeds, trackers and sweep
    points of one case (docs/design.md "Performance"). Its inputs are the flow's settings and
    data files, the truth's settings, the start point, the duration and d_min; the last
    ``SHARED_TRUTHS`` are kept."""
    if not isinstance(scn.truth, TracedTruth):
        return _build_truth(scn, flow)
    key = repr((scn.flow, scn.truth, _start_point(scn), scn.duration, scn.strategy.team.d_min,
                sorted((k, f.sha256) for k, f in scn.data_files.items())))
    if key in _shared:
        _shared.move_to_end(key)
        return _shared[key]
    truth = _shared[key] = _build_truth(scn, flow)
    for array in (truth.times, truth.points):  # shared: no run may change it for the others
        array.flags.writeable = False
    while len(_shared) > SHARED_TRUTHS:
        _shared.popitem(last=False)
    return truth


def _start_point(scn: Scenario):
    """Where a traced truth starts: the first team's point, or the middle of the first three
    explicit positions."""
    return scn.start.points[0] if scn.start.kind == "assumption1" else scn.start.positions[1]


def _build_truth(scn: Scenario, flow: Flow) -> Truth:
    if scn.truth.kind == "curve":
        return read_curve(scn.truth.path, flow.domain)
    if scn.truth.kind == "levelset":
        return read_levelset(scn.truth.path, flow.domain)
    spec = scn.truth
    start = _start_point(scn)
    if spec.kind == "ftle-ridge":
        try:
            return RidgeTruth(flow, Box(*spec.region), start, spec.half_width, spec.every,
                              scn.duration, spec.horizon, spec.nodes, flow.domain)
        except FlowError as err:
            raise UsageError(f"{scn.source}: [truth] {err}") from None
    if scn.truth.kind == "analytic":
        curve = flow.analytic_boundary(stable=True)
        if curve is None:
            raise UsageError(f"{scn.source}: key 'truth.kind': flow {scn.flow.slug!r} has no "
                             "analytic boundary; use kind = \"pim\"")
        return CurveTruth(curve, flow.domain)
    try:
        return ManifoldTruth(flow, Box(*spec.region), start, spec.half_width, spec.every,
                             scn.duration, spec.horizon, spec.levels, flow.domain,
                             scn.strategy.team.d_min, spec.accuracy)
    except FlowError as err:
        raise UsageError(f"{scn.source}: [truth] {err}") from None
