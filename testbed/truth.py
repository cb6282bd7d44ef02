"""The ground truth a run is scored against, behind one interface.

``CurveTruth``: an analytic curve (gamma = 0 of a boundary flow, a line of
the saddle), static. ``ManifoldTruth``: the stable manifold of a possibly
time-dependent flow from the PIM-triple procedure, recomputed every
``every`` time units inside a region (for the double gyre).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from testbed.errors import UsageError
from testbed.flows.base import Box, Flow
from testbed.flows.curves import AnalyticCurve
from testbed.groundtruth import closest_on_polyline, manifold_polyline, side_of_polyline
from testbed.scenario import Scenario

__all__ = ["Truth", "CurveTruth", "ManifoldTruth", "build_truth"]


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


class CurveTruth(Truth):
    """A static analytic curve, sampled finely for distances (error ~ kappa h^2 / 8)."""

    def __init__(self, curve: AnalyticCurve, window: Box, samples: int = 20001):
        self.curve, self.window = curve, window
        self.line = curve.polyline(samples)
        closed = np.allclose(self.line[0], self.line[-1])
        self.period = float(np.sum(np.linalg.norm(np.diff(self.line, axis=0), axis=1))) \
            if closed else None

    def distance(self, t, xy):
        return closest_on_polyline(xy, self.line).distance

    def side(self, t, xy):
        return np.sign(self.curve.gamma(xy))

    def arc_position(self, t, xy):
        return closest_on_polyline(xy, self.line).arc_length

    def polylines(self, t):
        return [self.line]

    def anchor(self, point):
        c = closest_on_polyline(point[None], self.line).point[0]
        for _ in range(3):  # Newton steps onto gamma = 0 from the polyline's chord
            g, grad = self.curve.gamma(c), self.curve.grad(c)
            c = c - g * grad / (grad @ grad)
        grad = self.curve.grad(c)
        return c, grad / np.linalg.norm(grad)


class ManifoldTruth(Truth):
    """The PIM-triple stable manifold at times 0, every, 2 every, ... (nearest is used)."""

    def __init__(self, flow: Flow, region: Box, half_width: float, every: float,
                 duration: float, horizon: float, window: Box):
        self.window, self.every = window, every
        self.times = every * np.arange(int(np.ceil(duration / every)) + 1)
        reference = None
        self.lines = []
        for t in self.times:
            line = manifold_polyline(flow, float(t), region, half_width, horizon)
            if reference is None:
                reference = line[-1] - line[0]
            elif (line[-1] - line[0]) @ reference < 0:
                line = line[::-1]
            self.lines.append(line)

    def _each_time(self, t, xy, fn):
        index = np.clip(np.rint(np.asarray(t) / self.every).astype(int), 0, len(self.times) - 1)
        out = np.empty(xy.shape[:-1])
        for j in np.unique(index):
            rows = index == j
            out[rows] = fn(xy[rows], self.lines[j])
        return out

    def distance(self, t, xy):
        return self._each_time(t, xy, lambda p, line: closest_on_polyline(p, line).distance)

    def side(self, t, xy):
        return self._each_time(t, xy, side_of_polyline)

    def arc_position(self, t, xy):
        return self._each_time(t, xy, lambda p, line: closest_on_polyline(p, line).arc_length)

    def polylines(self, t):
        return [self.lines[int(np.clip(round(t / self.every), 0, len(self.lines) - 1))]]

    def anchor(self, point):
        hit = closest_on_polyline(point[None], self.lines[0])
        line, k = self.lines[0], int(hit.segment[0])
        tangent = line[k + 1] - line[k]
        normal = np.array([tangent[1], -tangent[0]]) / np.linalg.norm(tangent)
        return hit.point[0], normal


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
    return ManifoldTruth(flow, Box(*spec.region), spec.half_width, spec.every, scn.duration,
                         spec.horizon, flow.domain)
