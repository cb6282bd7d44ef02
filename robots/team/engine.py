"""A straddle chain: N = 2k + 1 robots map k points of the boundary at once.

The paper's strategy is for "a team of N >= 3 robots" but describes three;
its future work asks how it scales. Here the robots are ordered
S_0, C_1, S_2, C_3, ..., S_{N-1} along the boundary: the k trackers C (odd
indices) sit on it, the k + 1 straddlers S (even indices) alternate sides,
and every straddler between two trackers is shared by both. Each tracker
with its two neighbours is a paper triple (Sec. III-B, PAPER-NOTES P1-P7):
it lays J_t from its left neighbour through itself to its right one,
interpolates the triple's samples on it by IDW (P5), picks q_B by its
tracker rule (P6) and steers to p_C = q_B + b u_B/||u_B|| (P3); its J_hat
gives its straddlers the targets p_C -/+ d_min n (P4). A shared straddler
goes to the mean of the two targets its trackers give it and measures its
switching band (P2) from the midpoint of those trackers; an end straddler
has one tracker, exactly as in the paper. With N = 3 the chain is the
paper's strategy, command for command.

The trackers' spacing along the boundary is set by the start formation
(``spacing``) and is not regulated: each tracker follows its own rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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
from robots.tracker import TRACKER_RULES

__all__ = ["ChainParams", "StraddleChainStrategy", "straddler_side"]


def straddler_side(index: int) -> int:
    """-1 or +1: the side of the boundary straddler ``index`` (even) keeps, S_0 on -1."""
    return -1 if index % 4 == 0 else 1


@dataclass(frozen=True)
class ChainParams(SaddleStraddleParams):
    """The paper's team settings (``SaddleStraddleParams``) and the chain's shape.

    robots: N, an odd integer >= 3 (k = (N - 1) / 2 trackers).
    spacing: the arc length between neighbouring trackers in the start
        formation (the world lays it out; the strategy does not hold it); > 0.
    """

    robots: int = 5
    spacing: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self._integer("robots", 3)
        if self.robots % 2 == 0:
            self._fail("robots", "an odd integer >= 3 (straddler, tracker, ..., straddler)")
        self._number("spacing", 0, strict=True)


class StraddleChainStrategy(TeamStrategy):
    """k trackers and k + 1 straddlers in one chain; robots ordered S_0, C_1, ..., S_{N-1}."""

    def __init__(self, params: ChainParams | None = None) -> None:
        self.params = p = params if params is not None else ChainParams()
        n = p.robots
        self.trackers = tuple(range(1, n, 2))
        self.straddlers = tuple(range(0, n, 2))
        self._triples = []
        for j in self.trackers:
            a, b = j - 1, j + 1
            self._triples.append((a, j, b) if straddler_side(a) < 0 else (b, j, a))
        # each straddler's trackers, in chain order
        self._served = {s: [j for j in self.trackers if abs(j - s) == 1] for s in self.straddlers}
        self.rule = TRACKER_RULES[p.qb_rule]()
        self._switch = SWITCHING[p.switching]
        self._fractions = segment_fractions(p.segment_points)
        self._through = through_fractions(p.segment_points)
        self._samples = SampleHistory(n, p.history, p.history_period)
        self._filter = LowPass(p.filter_tau)
        self._band = (p.d_min, p.d_max, p.arrive_tol)
        self._active = {s: False for s in self.straddlers}
        self._targets = np.full((n, 2), np.nan)

    @property
    def team_size(self) -> int:
        """N, the robots of one chain."""
        return self.params.robots

    @property
    def estimator_robot(self) -> int:
        """The middle tracker, whose low-pass filtered position is the team's estimate (P7)."""
        return self.trackers[(len(self.trackers) - 1) // 2]

    @property
    def estimate(self) -> np.ndarray:
        return self._filter.value

    @property
    def targets(self) -> np.ndarray:
        """(N, 2) the last period's targets of every robot."""
        return self._targets.copy()

    def step(self, obs: TeamObservation) -> TeamCommand:
        """Commands for the next control period (eqs. 3-4 per P1-P6, triple by triple)."""
        p, n = self.params, self.params.robots
        shapes = (obs.position.shape, obs.flow.shape, obs.stamp.shape)
        if shapes != ((n, 2), (n, 2), (n,)):
            raise ValueError(f"a chain of {n} needs position, flow and stamp of shapes "
                             f"({n}, 2), ({n}, 2), ({n},) (got {shapes})")
        samples = self._samples
        samples.receive(obs.position, obs.flow, obs.stamp)
        x, u = samples.position[0], samples.flow[0]

        targets = np.empty((n, 2))
        given = {s: [] for s in self.straddlers}
        for left, c, right in self._triples:
            if p.segment_path == "through_tracker":
                segment = discretize_through(x[left], x[c], x[right], self._through)
            else:
                segment = discretize(x[left], x[right], self._fractions)
            triple = [left, c, right] if left < right else [right, c, left]
            segment_flow = idw_interpolate(segment, samples.position[:, triple].reshape(-1, 2),
                                           samples.flow[:, triple].reshape(-1, 2))
            q_b, u_b = self.rule.select(segment, segment_flow, samples, c)
            p_c = lookahead_target(q_b, u_b, p.lookahead)
            normal = projected_normal(u[c], x[left], x[right])
            targets[c] = p_c
            given[left].append(p_c - p.d_min * normal)
            given[right].append(p_c + p.d_min * normal)

        for s in self.straddlers:
            targets[s] = given[s][0] if len(given[s]) == 1 else 0.5 * (given[s][0] + given[s][1])
        velocity = goto_velocity(targets, x, u, p.gain)
        mode = np.full(n, TRACKER, dtype=np.int8)
        for s in self.straddlers:
            served = self._served[s]
            xc, yc = (x[served[0]] if len(served) == 1 else
                      0.5 * (x[served[0]] + x[served[1]])).tolist()
            (xi, yi), (pi, qi) = x[s].tolist(), targets[s].tolist()
            to_tracker, to_target = math.hypot(xi - xc, yi - yc), math.hypot(pi - xi, qi - yi)
            self._active[s] = self._switch(self._active[s], to_tracker, to_target, *self._band)
            if not self._active[s]:
                velocity[s] = 0.0
            mode[s] = ACTIVE if self._active[s] else PASSIVE
        speed, heading, saturated = saturate(velocity, p.top_speed)

        c = self.estimator_robot
        self._filter.update(samples.stamp[0, c], x[c])
        self._targets = targets
        return TeamCommand(speed=speed, heading=heading, mode=mode, saturated=saturated)
