"""Tracker "hybrid": drift where the repulsion is weak, restore where it is strong
(docs/trackers.md).

Principle. The two trackers fail in opposite regimes (docs/paper-readings.md
"What local samples can and cannot tell"):

- the "drifter" (C a particle that cancels its measured kicks) is exact at
  the start and degrades as e^(lam t) from what it cannot measure;
- the gradient-normal zero ("normal") is bounded but biased by the
  boundary's shear, by about u_t sigma / lam^2 = d_min (sigma d_min / u_t) / Pi^2.

Both are governed by one dimensionless number, the flow's turn at the
straddlers per unit of its speed, Pi = lam d_min / |u_C| (lam the normal
strain, ``RepulsionRate``): the drifter's error grows by e^(Pi |u_C| t / d_min),
the estimate's bias shrinks as 1 / Pi^2. C drifts while Pi < ``restore_above``
and is pulled to the gradient-normal zero once Pi exceeds it (back to drifting
below 3/4 of it, so that noise on Pi does not make it chatter). lam is a long
mean (``RepulsionRate``), |u_C| this period's: the bias scales with the local
speed, so C also restores where the flow slows, such as the tips of the sharp
star. Pi is large where the repulsion is strong and near stagnation points
(|u_C| -> 0), where the drifter would stall while the noise accumulates and
where the gradient-normal estimate is exact (a saddle). When C returns to
drifting its dead reckoning starts again from where it is. The default
threshold 0.3 lies in the gap between the Pi measured along the shipped
boundaries (median, 10th-90th percentile): 0.11 (0.07-0.21) on the weakly
repelling sine, star and sharp star, 0.63 (0.50-0.86) on the strongly
repelling ones.

Assumptions. Those of both; one threshold separates their regimes.

Where it should fail. Where Pi stays small and the run is long against
1 / lam, under measurement noise: the drifter's error then grows from a
noise floor it cannot measure away (the sharp star with noise); and on
strongly repelling, sheared boundaries (the sine at a = 0.1) its error is
the estimate's bias, a sizeable fraction of d_min. Without noise on
strongly repelling boundaries it is worse than the drifter over short runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from robots.team.settings import TeamSettings
from robots.team.tracker import Tracker, TrackerCommand, TrackerSpec, TripleView
from robots.trackers.drifter import DrifterSettings, DrifterTracker
from robots.trackers.normal import NormalTracker
from robots.trackers.restoring import MODEL_TEAM, RestoringSettings

__all__ = ["HybridSettings", "HybridTracker", "LEAVE_FRACTION", "SPEC"]

LEAVE_FRACTION = 0.75
"""C goes back to drifting when Pi falls below this fraction of restore_above."""


@dataclass(frozen=True)
class HybridSettings(DrifterSettings, RestoringSettings):
    """The drifter's settings (``DrifterSettings``), the pull of "normal"
    (``RestoringSettings``) and the switch: ``restore_above``, the Pi = lam d_min / |u_C|
    above which C is pulled to the gradient-normal zero; > 0."""

    restore_above: float = field(default=0.3, metadata={"gt": 0})


class HybridTracker(Tracker):
    """A drifter and a gradient-normal tracker, switched on Pi = lam d_min / |u_C|."""

    def __init__(self, settings: HybridSettings, team: TeamSettings) -> None:
        self.settings, self.team = settings, team
        self._drifter = DrifterTracker(settings, team)
        self._normal = NormalTracker(settings, team)
        self.restoring = False
        """True while C is pulled to the gradient-normal zero."""
        self.turn = 0.0
        """Pi of the last period."""

    def command(self, view: TripleView) -> TrackerCommand:
        drifting = self._drifter.command(view)
        speed = math.hypot(*view.flow[1])
        lam_d = self._drifter.rate * self.team.d_min
        self.turn = pi = math.inf if speed == 0.0 else lam_d / speed
        threshold = self.settings.restore_above
        if self.restoring and pi < LEAVE_FRACTION * threshold:
            self.restoring = False
            self._drifter.offset = 0.0
        elif not self.restoring and pi > threshold:
            self.restoring = True
        return self._normal.command(view) if self.restoring else drifting


SPEC = TrackerSpec(HybridSettings, HybridTracker,
                   "drifter where the repulsion is weak, gradient-normal pull where it is strong "
                   "(robots/trackers/hybrid.py)", MODEL_TEAM)
