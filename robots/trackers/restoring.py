"""The shared base of the model trackers (docs/trackers.md "The straddle team the new trackers
share"): C drifts with the current, the straddlers aim around where it drifts to along the
blended J_hat normal, and the estimate-based trackers pull C toward a point of the boundary.

- ``drift_centre``: p_C = x_C + u_C / k, where a drifting C will be one time constant later.
- ``MODEL_TEAM``: the team settings these trackers change: guarded straddlers and an 8-sample
  buffer for the local model.
- ``LocalModelSettings``: the ridge of the team's local affine model (``TripleView.model``).
- ``RestoringTracker`` ("normal", "affine", "local-pim"): C drifts (through-water velocity 0)
  and is pulled along the J_hat normal n toward the point its estimator places on the
  boundary: v = k rho ((q - x_C) . n) n, rho = ``restore``. The pull also averages the
  estimate's measurement noise over about 1 / (k rho). Where the estimator has no answer for a
  period, C only drifts. With a biased estimate (every local one, docs/paper-readings.md
  "What local samples can and cannot tell") C settles at the bias.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from robots.team.settings import TeamSettings
from robots.team.tracker import Tracker, TrackerCommand, TripleView

__all__ = ["MODEL_TEAM", "LocalModelSettings", "RestoringSettings", "RestoringTracker",
           "drift_centre"]

MODEL_TEAM = MappingProxyType({"return_margin": 0.8, "history": 8})
"""The ``TeamSettings`` defaults of every model tracker: a passive straddler returns before
the current outruns it, and the buffer keeps 8 samples per robot for the local model."""


@dataclass(frozen=True)
class LocalModelSettings:
    """ridge: the dimensionless ridge of the local affine model fitted to the triple's buffered
    samples (``robots.estimators.flow_fit.fit_affine``); >= 0."""

    ridge: float = field(default=0.01, metadata={"ge": 0})


@dataclass(frozen=True)
class RestoringSettings:
    """restore: rho, the pull toward the estimate as a fraction of the team's gain; > 0."""

    restore: float = field(default=1.0, metadata={"gt": 0})


def drift_centre(view: TripleView, gain: float) -> np.ndarray:
    """(2,) p_C for a tracker that drifts with the current: x_C + u_C / k, where C will
    be one time constant 1 / k later (P4's q_B + b u_B / |u_B| for C moving at k b).

    Unlike a fixed look-ahead b it shrinks with the flow, so near a stagnation
    point (the gyre's bottom saddle on its wall) it stays where C is going.
    """
    return view.position[1] + view.flow[1] / gain


class RestoringTracker(Tracker):
    """C drifts, pulled along the blended J_hat normal toward ``boundary_point``."""

    def __init__(self, settings: Any, team: TeamSettings) -> None:
        self.settings, self.team = settings, team

    @abstractmethod
    def boundary_point(self, view: TripleView) -> np.ndarray | None:
        """(2,) the estimator's point on the boundary this period, or None."""

    def command(self, view: TripleView) -> TrackerCommand:
        x, n = view.position[1], view.blended_normal
        point = self.boundary_point(view)
        velocity = np.zeros(2)
        if point is not None:
            velocity = self.team.gain * self.settings.restore * float((point - x) @ n) * n
        return TrackerCommand(velocity, drift_centre(view, self.team.gain), n)
