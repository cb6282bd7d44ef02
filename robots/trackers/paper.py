"""The paper's saddle-straddle team strategy (Sec. III-B, eqs. 3-4), read per PAPER-NOTES P1-P7.

Team order (L, C, R) = robot indices (0, 1, 2). Each control period:

1. the newest samples enter the buffer (keyed on their stamps, P5);
2. the tracker C discretizes J_t from x_L to x_R into M points (through x_C or
   straight, ``segment_path``), interpolates
   the team's samples on them by IDW (P5) and picks (q_B, u_B) with its
   tracker rule (P6);
3. C's target is p_C = q_B + b u_B/||u_B|| (P3), the midpoint of J_hat, whose
   normal n is C's measured flow turned by 90 degrees and oriented from L to
   R (P4); the straddlers' targets are p_L, p_R = p_C -/+ d_min n;
4. the straddlers switch between U_P and U_A (P2); every moving robot gets
   the go-to command v = k (p - x) - u, scaled down to the top speed (P1);
5. C's position feeds the low-pass boundary estimate (P7).

All positions and flows are used as sampled, with their stamps: a robot
whose last message is old is steered from where it was when it sent it.
"""

from __future__ import annotations

import math

import numpy as np

from robots.estimators.history import SampleHistory
from robots.estimators.idw import idw_interpolate
from robots.estimators.lowpass import LowPass
from robots.goto import goto_velocity, saturate
from robots.paper_params import SaddleStraddleParams
from robots.segment import (
    discretize,
    discretize_through,
    lookahead_target,
    projected_normal,
    segment_fractions,
    through_fractions,
)
from robots.straddler import SWITCHING
from robots.team import ACTIVE, PASSIVE, TRACKER, TeamCommand, TeamObservation, TeamStrategy
from robots.tracker import TRACKER_RULES, TrackerRule

__all__ = ["L", "C", "R", "SaddleStraddleStrategy"]

L, C, R = 0, 1, 2
"""Robot indices of straddler L, tracker C and straddler R."""

_TEAM = 3
_MODE = {False: PASSIVE, True: ACTIVE}


class SaddleStraddleStrategy(TeamStrategy):
    """Straddlers L, R and tracker C of the paper; ``rule`` overrides ``params.qb_rule``."""

    def __init__(
        self, params: SaddleStraddleParams | None = None, rule: TrackerRule | None = None
    ) -> None:
        self.params = params if params is not None else SaddleStraddleParams()
        p = self.params
        self.rule = rule if rule is not None else TRACKER_RULES[p.qb_rule]()
        self._switch = SWITCHING[p.switching]
        self._fractions = segment_fractions(p.segment_points)
        self._through = through_fractions(p.segment_points)
        self._offsets = np.array([[-p.d_min], [0.0], [p.d_min]])
        self._samples = SampleHistory(_TEAM, p.history, p.history_period)
        self._filter = LowPass(p.filter_tau)
        self._band = (p.d_min, p.d_max, p.arrive_tol)
        self._active = [False, False]
        self._targets = np.full((_TEAM, 2), np.nan)
        self._q_b = np.full(2, np.nan)

    @property
    def samples(self) -> SampleHistory:
        """The team's sample buffer (read only)."""
        return self._samples

    @property
    def targets(self) -> np.ndarray:
        """(3, 2) the last period's targets p_L, p_C, p_R (the ends and midpoint of J_hat)."""
        return self._targets.copy()

    @property
    def q_b(self) -> np.ndarray:
        """(2,) the last period's q_B on J_t."""
        return self._q_b.copy()

    @property
    def estimate(self) -> np.ndarray:
        """(2,) the low-pass filtered position of the tracker (P7)."""
        return self._filter.value

    def step(self, obs: TeamObservation) -> TeamCommand:
        """Commands for the next control period (eqs. 3-4 per P1-P6)."""
        p = self.params
        shapes = (obs.position.shape, obs.flow.shape, obs.stamp.shape)
        if shapes != ((_TEAM, 2), (_TEAM, 2), (_TEAM,)):
            raise ValueError(
                f"the paper strategy needs position, flow and stamp of shapes "
                f"(3, 2), (3, 2), (3,) (got {shapes})"
            )
        samples = self._samples
        samples.receive(obs.position, obs.flow, obs.stamp)
        x = samples.position[0]
        u = samples.flow[0]

        if p.segment_path == "through_tracker":
            segment = discretize_through(x[L], x[C], x[R], self._through)
        else:
            segment = discretize(x[L], x[R], self._fractions)
        segment_flow = idw_interpolate(segment, samples.sample_position, samples.sample_flow)
        q_b, u_b = self.rule.select(segment, segment_flow, samples, C)
        p_c = lookahead_target(q_b, u_b, p.lookahead)
        targets = p_c + self._offsets * projected_normal(u[C], x[L], x[R])

        velocity = goto_velocity(targets, x, u, p.gain)
        here, there = x.tolist(), targets.tolist()
        xc, yc = here[C]
        active = self._active
        for side, i in enumerate((L, R)):
            (xi, yi), (pi, qi) = here[i], there[i]
            to_tracker, to_target = math.hypot(xi - xc, yi - yc), math.hypot(pi - xi, qi - yi)
            active[side] = self._switch(active[side], to_tracker, to_target, *self._band)
            if not active[side]:
                velocity[i] = 0.0
        speed, heading, saturated = saturate(velocity, p.top_speed)

        self._filter.update(samples.stamp[0, C], x[C])
        self._targets = targets
        self._q_b = q_b
        mode = np.array([_MODE[active[0]], TRACKER, _MODE[active[1]]])
        return TeamCommand(speed=speed, heading=heading, mode=mode, saturated=saturated)
