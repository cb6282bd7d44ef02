"""The ground truth a run is scored against, behind one interface, and what a truth kind
registers (docs/design.md "Registries", "Ground truth and scores").

A truth kind is one module ``truth_<kind>.py`` of this package: its settings (an
``AnalyticTruth``, the ``[truth]`` table), its ``Truth`` and a ``SPEC = TruthSpec(...)``
registered in ``testbed.groundtruth.truths``; the builder gets the settings and the
``TruthContext`` of the run.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from testbed.flows.base import Box, Flow
from testbed.registry import Spec

__all__ = ["AnalyticTruth", "TracedTruth", "Truth", "TruthContext", "TruthRecord", "TruthSpec"]


@dataclass(frozen=True)
class AnalyticTruth:
    """``kind = "analytic"``: the flow's own curve (gamma = 0, or the saddle's line).
    ``manifold = "unstable"`` runs the team on the time-reversed flow, whose stable manifold is
    the original's unstable one (paper Sec. II)."""

    kind: str = "analytic"
    manifold: Literal["stable", "unstable"] = "stable"


@dataclass(frozen=True, kw_only=True)
class TracedTruth(AnalyticTruth):
    """What the truths traced from the flow share: the structure inside ``region`` D
    [xmin, xmax, ymin, ymax], traced from a segment of half-width ``half_width`` across it,
    recomputed every ``every`` time units over ``horizon`` (escape times, or the FTLE's)."""

    region: tuple[float, float, float, float]
    half_width: float = field(metadata={"gt": 0})
    every: float = field(metadata={"gt": 0})
    horizon: float = field(metadata={"gt": 0})


@dataclass(frozen=True)
class TruthContext:
    """What a truth is built for, besides its settings: the ``flow`` the robots live in (already
    time-reversed for an unstable manifold), its registered name ``flow_name``, the ``start``
    point a traced truth starts from, the run's ``duration``, the team's ``d_min`` and
    ``inputs``: what identifies the flow (its settings and
    data files), so that a shared truth is shared only by runs of the same flow."""

    flow: Flow
    flow_name: str
    start: tuple[float, float]
    duration: float
    d_min: float
    inputs: str


@dataclass(frozen=True)
class TruthSpec(Spec):
    """A truth kind: ``build(settings, context)`` makes its ``Truth``; ``shared``: built once per
    process for the same inputs and shared, read only, by every run that needs it (a traced
    truth, seconds of work; ``testbed.groundtruth.truths.build_truth``)."""

    build: Callable[[AnalyticTruth, TruthContext], Truth]
    shared: bool = False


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


