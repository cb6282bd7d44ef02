"""Tracker "local-pim": C is pulled to the split point of a local PIM (docs/trackers.md).

Principle. The paper locates B_S with PIM triples: points of a segment across
it escape to opposite sides (Sec. III-A). Onboard, the triple's local affine
model of the flow (``TripleView.model``: a ridge-regularized fit to the buffered
samples of its robots) carries virtual particles seeded along the straddle segment
left-right through it for ``horizon`` d_min / |u_C|, and bisects for the point
whose neighbours part toward left and toward right (``split_point``). C drifts and
is pulled to that point (``RestoringTracker``).

Assumptions. The flow is nearly affine over the samples' extent (a few
d_min) and steady over the buffer's time span; the repulsion dominates the
along-track drift over the horizon.

Where it should fail. The affine model reads a curved boundary as a
straight one (bias about kappa / mu^2, docs/paper-readings.md "What local samples can and
cannot tell") and the along-track drift over the horizon adds the boundary's curvature to the
split; the samples lie mostly along the straddle segment, so the model is ill-posed across it
without the ridge. Expected to hold only on the saddle and the weakly curved parts of strongly
repelling boundaries.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robots.estimators.split_point import split_point
from robots.team.tracker import TrackerSpec, TripleView
from robots.trackers.restoring import (
    MODEL_TEAM,
    LocalModelSettings,
    RestoringSettings,
    RestoringTracker,
)

__all__ = ["LocalPimSettings", "LocalPimTracker", "SPEC"]

_TOLERANCE = 1e-3
"""Bisection tolerance of the split point, in d_min."""


@dataclass(frozen=True)
class LocalPimSettings(RestoringSettings, LocalModelSettings):
    """The pull ``restore``, the model's ``ridge`` and ``horizon``: the integration time of
    the virtual particles in units of the time C takes to drift one d_min (d_min / |u_C|);
    > 0."""

    horizon: float = field(default=1.0, metadata={"gt": 0})


class LocalPimTracker(RestoringTracker):
    """Pulled toward the local PIM's split point on the straddle segment."""

    def boundary_point(self, view: TripleView) -> np.ndarray | None:
        d_min = self.team.d_min
        speed = float(np.hypot(*view.flow[1]))
        model = view.model(self.settings.ridge)
        if speed == 0.0 or model is None:
            return None
        found = split_point(model.flow_map, view.position[0], view.position[2],
                            self.settings.horizon * d_min / speed, _TOLERANCE * d_min)
        return None if found is None else found[1]


SPEC = TrackerSpec(LocalPimSettings, LocalPimTracker,
                   "C drifts, pulled to a local PIM split in an affine fit "
                   "(robots/trackers/local_pim.py)", MODEL_TEAM)
