"""Tracker "affine": C is pulled to the invariant line of a local affine model
(docs/trackers.md).

Principle. The triple's local affine model of the flow (``TripleView.model``: a weighted,
ridge-regularized least-squares fit to the buffered samples of its robots) has, where its
Jacobian is a saddle, a stable invariant line in closed form (``AffineFlow.saddle``): the
model's own B_S. C drifts and is pulled to where that line crosses the J_hat line through it
(``RestoringTracker``).

Assumptions. The flow is affine over the samples' extent (a few d_min) and
steady over the buffer's time span, with a saddle-type Jacobian there.

Where it should fail. The model reads a curved boundary as a straight one:
its line is off by about kappa / mu^2, mu = lam / u_t (docs/paper-readings.md "What local
samples can and cannot tell"), metres at weak repulsion; where the boundary's rotation
dominates its strain the Jacobian has complex eigenvalues and there is no line at all; and the
samples lie mostly along the straddle segment, so the fit leans on its ridge across it
(measured: it loses the straddle within seconds). Exact on the linear saddle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.team.tracker import TrackerSpec, TripleView
from robots.trackers.restoring import (
    MODEL_TEAM,
    LocalModelSettings,
    RestoringSettings,
    RestoringTracker,
)

__all__ = ["AffineSettings", "AffineTracker", "SPEC"]


@dataclass(frozen=True)
class AffineSettings(RestoringSettings, LocalModelSettings):
    """The pull ``restore`` (``RestoringSettings``) and the model's ``ridge``
    (``LocalModelSettings``)."""


class AffineTracker(RestoringTracker):
    """Pulled toward the local affine model's stable invariant line."""

    def boundary_point(self, view: TripleView) -> np.ndarray | None:
        model = view.model(self.settings.ridge)
        saddle = None if model is None else model.saddle()
        if saddle is None:
            return None
        x, n = view.position[1], view.blended_normal
        # x + s n on the line: its offset along the unstable direction is linear in s
        start = saddle.offset(x)
        slope = saddle.offset(x + n) - start
        if slope == 0.0:
            return None
        return x - (start / slope) * n


SPEC = TrackerSpec(AffineSettings, AffineTracker,
                   "C drifts, pulled to a local affine fit's invariant line "
                   "(robots/trackers/affine.py)", MODEL_TEAM)
