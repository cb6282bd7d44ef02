"""Strategy "affine": the tracker is pulled to the invariant line of a local affine model
(issue 6).

Principle. The team's local affine model of the flow (``StraddleTeam``: a
weighted, ridge-regularized least-squares fit to the buffered samples of all
robots) has, where its Jacobian is a saddle, a stable invariant line in
closed form (``AffineFlow.saddle``): the model's own B_S. C drifts and is
pulled to where that line crosses the J_hat line through it
(``RestoringTracker``).

Assumptions. The flow is affine over the samples' extent (a few d_min) and
steady over the buffer's time span, with a saddle-type Jacobian there.

Where it should fail. The model reads a curved boundary as a straight one:
its line is off by about kappa / mu^2, mu = lam / u_t (PAPER-NOTES), metres
at weak repulsion; where the boundary's rotation dominates its strain the
Jacobian has complex eigenvalues and there is no line at all; and the
samples lie mostly along the straddle segment, so the fit leans on its
ridge across it (the issue measured it losing the straddle within seconds).
Exact on the linear saddle.
"""

from __future__ import annotations

import numpy as np

from robots.restoring import RestoringParams, RestoringTracker
from robots.straddle_team import C, StraddleTeam, TeamView

__all__ = ["AffineTracker", "build_affine"]


class AffineTracker(RestoringTracker):
    """Pulled toward the local affine model's stable invariant line."""

    def boundary_point(self, view: TeamView) -> np.ndarray | None:
        saddle = None if view.model is None else view.model.saddle()
        if saddle is None:
            return None
        x, n = view.position[C], view.normal
        # x + s n on the line: its offset along the unstable direction is linear in s
        start = saddle.offset(x)
        slope = saddle.offset(x + n) - start
        if slope == 0.0:
            return None
        return x - (start / slope) * n


def build_affine(params: RestoringParams) -> StraddleTeam:
    """The "affine" team."""
    return StraddleTeam(params, AffineTracker(params))
