"""Strategy "local-pim": the tracker is pulled to the split point of a local PIM (issue 6).

Principle. The paper locates B_S with PIM triples: points of a segment across
it escape to opposite sides (Sec. III-A). Onboard, the team's local affine
model of the flow (``StraddleTeam``: a ridge-regularized fit to the buffered
samples of all robots) carries virtual particles seeded along the straddle segment
L-R through it for ``horizon`` d_min / |u_C|, and bisects for the point
whose neighbours part toward L and toward R (``split_point``). C drifts and
is pulled to that point (``RestoringTracker``).

Assumptions. The flow is nearly affine over the samples' extent (a few
d_min) and steady over the buffer's time span; the repulsion dominates the
along-track drift over the horizon.

Where it should fail. The affine model reads a curved boundary as a
straight one (bias about kappa / mu^2, PAPER-NOTES) and the along-track drift
over the horizon adds the boundary's curvature to the split; the samples
lie mostly along the straddle segment, so the model is ill-posed across it
without the ridge. Expected to hold only on the saddle and the weakly curved
parts of strongly repelling boundaries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.estimators.split_point import split_point
from robots.restoring import RestoringParams, RestoringTracker
from robots.straddle_team import C, L, R, StraddleTeam, TeamView

__all__ = ["LocalPimParams", "LocalPimTracker", "build_local_pim"]

_TOLERANCE = 1e-3
"""Bisection tolerance of the split point, in d_min."""


@dataclass(frozen=True)
class LocalPimParams(RestoringParams):
    """``RestoringParams`` plus ``horizon``, the integration time of the virtual
    particles in units of the time C takes to drift one d_min (d_min / |u_C|); > 0."""

    horizon: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self._number("horizon", 0, strict=True)


class LocalPimTracker(RestoringTracker):
    """Pulled toward the local PIM's split point on the straddle segment."""

    def boundary_point(self, view: TeamView) -> np.ndarray | None:
        p = self.params
        speed = float(np.hypot(*view.flow[C]))
        if speed == 0.0 or view.model is None:
            return None
        found = split_point(view.model.flow_map, view.position[L], view.position[R],
                            p.horizon * p.d_min / speed, _TOLERANCE * p.d_min)
        return None if found is None else found[1]


def build_local_pim(params: LocalPimParams) -> StraddleTeam:
    """The "local-pim" team."""
    return StraddleTeam(params, LocalPimTracker(params))
