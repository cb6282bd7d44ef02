"""The ground truth a run is scored against, behind one interface.

``CurveTruth``: an analytic curve (gamma = 0 of a boundary flow, a line of
the saddle), static. ``ManifoldTruth``: the stable manifold of a possibly
time-dependent flow from the PIM-triple procedure, recomputed every
``every`` time units inside a region D (for the double gyre).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from testbed.errors import UsageError
from testbed.flows.base import Box, Flow, FlowError
from testbed.flows.curves import AnalyticCurve
from testbed.groundtruth.curves import project, side_of_polyline
from testbed.groundtruth.pim import manifold_point
from testbed.settings.scenario import Scenario

__all__ = ["Truth", "CurveTruth", "ManifoldTruth", "TruthRecord", "build_truth"]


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
        closed = np.allclose(self.line[0], self.line[-1])
        self.period = float(np.sum(np.linalg.norm(np.diff(self.line, axis=0), axis=1))) \
            if closed else None

    def distance(self, t, xy):
        return project(self.line, xy).distance

    def side(self, t, xy):
        return np.sign(self.curve.gamma(xy))

    def arc_position(self, t, xy):
        return project(self.line, xy).arclength

    def polylines(self, t):
        return [self.line]

    def record(self):
        return TruthRecord(self.window, np.zeros(1), self.line[None])

    def anchor(self, point):
        c = project(self.line, point).point
        for _ in range(3):  # Newton steps onto gamma = 0 from the polyline's chord
            g, grad = self.curve.gamma(c), self.curve.grad(c)
            c = c - g * grad / (grad @ grad)
        grad = self.curve.grad(c)
        return c, grad / np.linalg.norm(grad)


class ManifoldTruth(Truth):
    """The PIM-triple stable manifold of a time-dependent flow, as a graph x(y).

    At times 0, every, 2 every, ... the manifold point is refined on horizontal
    segments of half-width ``half_width`` at ``levels`` heights spanning the
    region D, each centred where the manifold crossed that height one step
    before (it moves: docs/design.md "Ground truth and scores"); escape times are capped at
    ``horizon``. Between those times x(y) is interpolated linearly in time.
    Valid for a manifold that crosses each height once inside D, like the
    double gyre's separatrix; a height where the refinement finds no PIM
    triple (the manifold bends out of D there) is left out of the line.
    """

    def __init__(self, flow: Flow, region: Box, start_x: float, half_width: float,
                 every: float, duration: float, horizon: float, levels: int, window: Box):
        self.window, self.every = window, every
        self.times = every * np.arange(int(np.ceil(duration / every)) + 1)
        # close to the walls: the separatrix meets the bottom one at the saddle point,
        # where the team ends up, and points beyond the last level are scored to its end
        margin = 0.001 * region.height
        self.heights = np.linspace(region.ymin + margin, region.ymax - margin, levels)
        self.x = np.empty((len(self.times), levels))
        centre = np.full(levels, float(start_x))
        for j, t in enumerate(self.times):
            for k, y in enumerate(self.heights):
                segment = np.array([[centre[k] - half_width, y], [centre[k] + half_width, y]])
                try:
                    self.x[j, k] = manifold_point(flow, segment, float(t), region,
                                                  t_max=horizon, tol=1e-6 * region.width)[0]
                    centre[k] = self.x[j, k]
                except FlowError:
                    self.x[j, k] = np.nan
        if np.isfinite(self.x).sum(axis=1).min() < 2:
            raise FlowError(f"the PIM truth found fewer than 2 manifold points inside {region} "
                            "at some time; widen the region or half_width")

    def line(self, t: float) -> np.ndarray:
        """(levels, 2) the manifold at time t, interpolated between computed times."""
        s = np.clip(t / self.every, 0, len(self.times) - 1)
        j = min(int(s), len(self.times) - 2) if len(self.times) > 1 else 0
        w = s - j
        x = self.x[j] if len(self.times) == 1 else (1 - w) * self.x[j] + w * self.x[j + 1]
        found = np.isfinite(x)
        return np.column_stack([x[found], self.heights[found]])

    def _each_time(self, t, xy, fn):
        out = np.empty(xy.shape[:-1])
        for k, tk in enumerate(np.asarray(t, dtype=float)):
            out[k] = fn(xy[k], self.line(tk))
        return out

    def distance(self, t, xy):
        return self._each_time(t, xy, lambda p, line: project(line, p).distance)

    def side(self, t, xy):
        # negative on the side ``anchor``'s normal points away from, as for a curve's gamma
        return self._each_time(t, xy, lambda p, line: -side_of_polyline(line, p))

    def arc_position(self, t, xy):
        return self._each_time(t, xy, lambda p, line: project(line, p).arclength)

    def polylines(self, t):
        return [self.line(t)]

    def record(self):
        heights = np.broadcast_to(self.heights, self.x.shape)
        return TruthRecord(self.window, self.times, np.stack([self.x, heights], axis=-1))

    def anchor(self, point):
        line = self.line(0.0)
        hit = project(line, point)
        k = int(hit.segment)
        tangent = line[k + 1] - line[k]
        return hit.point, np.array([tangent[1], -tangent[0]]) / np.linalg.norm(tangent)


class TruthRecord:
    """The truth's boundary at the times it was computed, written with a run (``truth.npz``)
    so that figures and videos drawn later need not compute it again.

    ``times`` (K,); ``points`` (K, M, 2), NaN where the boundary was not found at that time;
    between two times the boundary is interpolated linearly, as ``ManifoldTruth`` does.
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
        return [line[np.isfinite(line).all(axis=1)]]

    def save(self, path) -> None:
        w = self.window
        np.savez_compressed(path, window=np.array([w.xmin, w.xmax, w.ymin, w.ymax]),
                            times=self.times, points=self.points)

    @classmethod
    def load(cls, path) -> TruthRecord:
        with np.load(path) as data:
            return cls(Box(*data["window"]), data["times"], data["points"])


def build_truth(scn: Scenario, flow: Flow) -> Truth:
    """The truth a scenario names, for the flow the robots live in (already
    time-reversed for an unstable manifold, whose stable manifold it then is)."""
    if scn.truth.kind == "analytic":
        curve = flow.analytic_boundary(stable=True)
        if curve is None:
            raise UsageError(f"{scn.source}: key 'truth.kind': flow {scn.flow.slug!r} has no "
                             "analytic boundary; use kind = \"pim\"")
        return CurveTruth(curve, flow.domain)
    spec = scn.truth
    start = scn.start.points[0] if scn.start.kind == "assumption1" else scn.start.positions[1]
    try:
        return ManifoldTruth(flow, Box(*spec.region), start[0], spec.half_width, spec.every,
                             scn.duration, spec.horizon, spec.levels, flow.domain)
    except FlowError as err:
        raise UsageError(f"{scn.source}: [truth] {err}") from None
