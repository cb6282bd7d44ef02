"""Strategy "normal": the tracker is pulled to the gradient-normal zero (issue 6).

Principle. The boundary is where the flow's normal component changes sign;
with no shear the normal is the direction of the straddlers' velocity
difference (``normal_flow_zero``, the gradient-normal rule of the issue). C
drifts and is pulled toward that zero (``RestoringTracker``).

Assumptions. An unsheared boundary, or a repulsion rate lam large enough
that the shear's bias u_t sigma / lam^2 is small against d_min.

Where it should fail. Everywhere the bias is not small: weak repulsion (the
bias is metres, PAPER-NOTES), sheared boundaries (the sine, the sharp star)
and the time-dependent gyre; it is exact on the linear saddle.
"""

from __future__ import annotations

import numpy as np

from robots.estimators.normal_flow import normal_flow_zero
from robots.restoring import RestoringParams, RestoringTracker
from robots.straddle_team import C, StraddleTeam, TeamView

__all__ = ["NormalTracker", "build_normal"]


class NormalTracker(RestoringTracker):
    """Pulled toward the gradient-normal zero of the team's newest samples."""

    def boundary_point(self, view: TeamView) -> np.ndarray | None:
        estimate = normal_flow_zero(view.position, view.flow, view.position[C])
        return None if estimate is None else estimate.point


def build_normal(params: RestoringParams) -> StraddleTeam:
    """The "normal" team."""
    return StraddleTeam(params, NormalTracker(params))
