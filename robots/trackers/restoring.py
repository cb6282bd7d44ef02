"""A drifting tracker pulled toward an onboard estimate of the boundary (issue 6).

The common form of the estimate-based trackers ("normal", "affine",
"local-pim"): C drifts with the current (through-water velocity 0, as the
"drifter"; the straddlers aim at ``drift_centre``) and is pulled along the
team's J_hat normal n toward the point its estimator places on the boundary:
v = k rho ((q - x_C) . n) n, rho = ``restore``. The pull also averages the
estimate's measurement noise over about 1 / (k rho). Where the estimator has
no answer for a period, C only drifts.

With a biased estimate (every local one, PAPER-NOTES "What local samples can
and cannot tell") C settles at the bias: q is only as good as its prior.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass

import numpy as np

from robots.straddle_team import C, TeamParams, TeamView, Tracker, TrackerCommand, drift_centre

__all__ = ["RestoringParams", "RestoringTracker"]


@dataclass(frozen=True)
class RestoringParams(TeamParams):
    """``TeamParams`` plus ``restore`` rho, the pull toward the estimate as a fraction
    of ``gain``; > 0."""

    restore: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self._number("restore", 0, strict=True)


class RestoringTracker(Tracker):
    """C drifts, pulled along the J_hat normal toward ``boundary_point``."""

    def __init__(self, params: RestoringParams) -> None:
        self.params = params

    @abstractmethod
    def boundary_point(self, view: TeamView) -> np.ndarray | None:
        """(2,) the estimator's point on the boundary this period, or None."""

    def command(self, view: TeamView) -> TrackerCommand:
        x, n = view.position[C], view.normal
        point = self.boundary_point(view)
        velocity = np.zeros(2)
        if point is not None:
            velocity = self.params.gain * self.params.restore * float((point - x) @ n) * n
        return TrackerCommand(velocity, drift_centre(view, self.params.gain))
