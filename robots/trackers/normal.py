"""Tracker "normal": C is pulled to the gradient-normal zero (docs/trackers.md).

Principle. The boundary is where the flow's normal component changes sign;
with no shear the normal is the direction of the straddlers' velocity
difference (``normal_flow_zero``, the gradient-normal rule). C drifts and is
pulled toward that zero (``RestoringTracker``).

Assumptions. An unsheared boundary, or a repulsion rate lam large enough
that the shear's bias u_t sigma / lam^2 is small against d_min.

Where it should fail. Everywhere the bias is not small: weak repulsion (the
bias is metres, docs/paper-readings.md "What local samples can and cannot tell"), sheared
boundaries (the sine, the sharp star) and the time-dependent gyre; it is exact on the linear
saddle.
"""

from __future__ import annotations

import numpy as np

from robots.estimators.normal_flow import normal_flow_zero
from robots.team.tracker import TrackerSpec, TripleView
from robots.trackers.restoring import MODEL_TEAM, RestoringSettings, RestoringTracker

__all__ = ["NormalTracker", "SPEC"]


class NormalTracker(RestoringTracker):
    """Pulled toward the gradient-normal zero of the triple's newest samples."""

    def boundary_point(self, view: TripleView) -> np.ndarray | None:
        estimate = normal_flow_zero(view.position, view.flow, view.position[1])
        return None if estimate is None else estimate.point


SPEC = TrackerSpec(RestoringSettings, NormalTracker,
                   "C drifts, pulled to the gradient-normal zero (robots/trackers/normal.py)",
                   MODEL_TEAM)
