"""Finding a boundary without knowing where it is: the paper's open problem of an initial
formation (docs/trackers.md "A search start").

A team of three starts anywhere, away from any boundary, and knows only what it measures. Across
a repelling boundary the flow's normal component changes sign, pushing away on either side
(docs/trackers.md "normal"); so a boundary lies where the normal flow goes against the way it
pushes. The team keeps a line L-C-R along the straddlers' velocity difference n (L at -d_min n,
R at +d_min n), which turns it to the flow's stretching direction, across such a boundary, and:

- sweeps: the line moves at ``SWEEP`` times the top speed against its mean normal flow
  (-sign(u . n) n), the way the flow comes from; on the far side of a boundary the flow pushes
  the other way, so the sweep stops on it;
- centres: once the normal flow changes sign from L to R in the repelling sense (u_L . n < 0 <
  u_R . n) on a line that has settled along n (``ALIGNED``), C goes to the gradient-normal
  zero on the line (``normal_flow_zero``) and L, R stay at d_min on either side of it, until C
  is within ``SETTLE`` d_min of the zero;
- hands over: from then on the team is a fresh chain around the tracker (``StraddleChain``),
  started on the straddle it formed, as Assumption 1 asks.

If the sweep has not found a straddle after ``give_up`` time units the team stops and holds
(``found_at`` stays None): no structure was reachable from where it started. ``found_at`` is the
time of the hand-over, which the run records (``testbed.run.search_outcome``).

Assumptions. A repelling boundary reachable against the normal flow at the sweep speed, with
the flow's strain, not its rotation, setting the velocity difference across the line.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from robots.estimators.normal_flow import normal_flow_zero
from robots.team.contract import Mode, TeamCommand, TeamObservation, TeamStrategy
from robots.team.goto import goto_velocity, saturate
from robots.team.settings import TeamSettings

__all__ = ["SearchingTeam", "SWEEP", "ALIGNED", "SETTLE"]

SWEEP = 0.5
"""The sweep's speed through the water, as a fraction of the top speed."""

ALIGNED = 0.95
"""The cosine between the line L-R and the velocity difference above which a sign change of the
normal flow counts: where the flow's rotation dominates its strain (a cell's centre) the
difference stays across the line, and the line never settles along it."""

SETTLE = 0.05
"""How close to the zero (in d_min) C must be before the team hands over."""


class SearchingTeam(TeamStrategy):
    """Search, centre, then the chain that ``make_chain()`` builds (module docstring)."""

    def __init__(self, make_chain: Callable[[], TeamStrategy], give_up: float) -> None:
        self._chain = make_chain()
        if self._chain.size != 3:
            raise ValueError(f"a search start needs a team of 3 (got {self._chain.size})")
        self._give_up = give_up
        self._normal: np.ndarray | None = None
        self._start: float | None = None
        self._estimate = np.zeros(2)
        self.found_at: float | None = None
        """The time the team handed over to the tracker, None while searching."""
        self.gave_up = False
        """True once the search stopped without a straddle."""

    @property
    def settings(self) -> TeamSettings:
        return self._chain.settings

    @property
    def tracker_settings(self) -> Any:
        return self._chain.tracker_settings

    @property
    def estimate(self) -> np.ndarray:
        return self._chain.estimate if self.found_at is not None else self._estimate

    def _line_normal(self, obs: TeamObservation) -> np.ndarray:
        """The direction of the straddlers' velocity difference u_R - u_L, turned to point from
        L to R: each period the line turns to J (x_R - x_L), so it settles along the flow's
        stretching direction, across the boundaries that repel (the line as it stands where the
        difference vanishes)."""
        across = obs.position[2] - obs.position[0]
        difference = obs.flow[2] - obs.flow[0]
        size = math.hypot(*difference)
        if size > 0.0:
            n = difference / size
        elif self._normal is not None:
            n = self._normal
        else:
            n = across / max(math.hypot(*across), 1e-12)
        return -n if n @ across < 0.0 else n

    def step(self, obs: TeamObservation) -> TeamCommand:
        if self.found_at is not None:
            return self._chain.step(obs)
        if self._start is None:
            self._start = obs.t
        s = self.settings
        n = self._normal = self._line_normal(obs)
        x = obs.position
        self._estimate = x[1].copy()
        if self.gave_up or obs.t - self._start > self._give_up:
            self.gave_up = True
            return self._command(-obs.flow, Mode.HOLD)
        pushing = obs.flow @ n
        line = x[2] - x[0]
        aligned = abs(float(line @ n)) >= ALIGNED * math.hypot(*line)
        if aligned and pushing[0] < 0.0 < pushing[2]:
            zero = normal_flow_zero(x, obs.flow, x[1])
            if zero is not None and zero.inside:
                if abs(zero.offset) < SETTLE * s.d_min:
                    self.found_at = obs.t
                    return self._chain.step(obs)
                centre = zero.point
                targets = np.array([centre - s.d_min * n, centre, centre + s.d_min * n])
                return self._command(goto_velocity(targets, x, obs.flow, s.gain), Mode.ACTIVE)
        way = -1.0 if pushing.mean() > 0.0 else 1.0
        sweep = way * SWEEP * s.top_speed * n
        centre = x[1] + sweep / s.gain
        targets = np.array([centre - s.d_min * n, centre, centre + s.d_min * n])
        return self._command(goto_velocity(targets, x, obs.flow, s.gain), Mode.ACTIVE)

    def _command(self, velocity: np.ndarray, mode: Mode) -> TeamCommand:
        speed, heading, saturated = saturate(velocity, self.settings.top_speed)
        return TeamCommand(speed, heading, np.full(3, mode, dtype=np.int8), saturated)
