"""Robots that die mid-run (``start.disable``): from its time a disabled robot's motors and radio
are dead, so it drifts with the current, and its team is told it is lost and re-forms its chain
without it (``robots.team.engine.StraddleChain.lose``; docs/trackers.md "A chain that loses a
robot"). The world's side of a fault: the robot's own software is unchanged.

From a loss on, a run scores the chain the team re-forms into, not the triples it started with
(``scored_triples``): the testbed works it out itself from the losses and
``robots.team.formation.reformed``, the rule the team follows."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from robots.team.contract import Mode, TeamCommand, TeamObservation, TeamStrategy
from robots.team.formation import Formation, chain_over, reformed
from robots.team.settings import TeamSettings

__all__ = ["Disabled", "scored_triples"]


class Disabled(TeamStrategy):
    """``team`` whose robots ``at`` (team index -> time) are disabled from that time on: from
    then on the team's step is told each one is lost, and its command is zero through-water
    speed (it drifts), in mode hold."""

    def __init__(self, team: TeamStrategy, at: Mapping[int, float]) -> None:
        self.team, self.at = team, dict(at)
        self._dead: set[int] = set()

    @property
    def settings(self) -> TeamSettings:
        return self.team.settings

    @property
    def tracker_settings(self) -> Any:
        return self.team.tracker_settings

    @property
    def formation(self) -> Formation:
        return self.team.formation

    @property
    def estimate(self) -> np.ndarray:
        return self.team.estimate

    def losses(self) -> list[tuple[int, float]]:
        """(robot, time) of each disabling, in the order the team is told of them."""
        return sorted(self.at.items(), key=lambda item: item[1])

    def chains(self) -> list[tuple[float, Formation]]:
        """(from time, chain) of the chain the team is in: its formation from the start, then
        the one it re-forms into at each loss that changes it (``reformed``, as
        ``StraddleChain.lose``)."""
        f = self.formation
        members, flipped = tuple(range(f.size)), False
        found = [(-np.inf, f)]
        for robot, t in self.losses():
            step = reformed(members, flipped, robot)
            if step is not None:
                members, flipped, _ = step
                found.append((t, chain_over(members, f.size, flipped)))
        return found

    def step(self, obs: TeamObservation) -> TeamCommand:
        for robot, t in self.losses():
            if robot not in self._dead and obs.t >= t:
                self._dead.add(robot)
                self.team.lose(robot)
        cmd = self.team.step(obs)
        dead = sorted(self._dead)
        cmd.speed[dead] = 0.0
        cmd.mode[dead] = Mode.HOLD
        cmd.saturated[dead] = False
        return cmd


def scored_triples(teams: Sequence[TeamStrategy], rows: Sequence[slice],
                   t: np.ndarray) -> np.ndarray:
    """(T, K, 3) the triples (left, tracker, right) scored at each time ``t``, as rows of the
    world's robots (team ``k`` in ``rows[k]``), in K slots, the triples the teams start with:
    a ``Disabled`` team's re-formed chain from each loss on (``Disabled.chains``; a loss takes
    effect at the first period at or after its time, as in ``Disabled.step``), its triples in
    chain order and the slots it no longer fills -1 (``testbed.scoring.metrics``)."""
    t = np.asarray(t, dtype=float)
    parts = []
    for team, part in zip(teams, rows, strict=True):
        chains = team.chains() if isinstance(team, Disabled) else [(-np.inf, team.formation)]
        slots = np.full((len(t), len(team.triples), 3), -1, dtype=int)
        for start, f in chains:
            slots[t >= start, :len(f.triples)] = np.array(f.triples) + part.start
            slots[t >= start, len(f.triples):] = -1
        parts.append(slots)
    return np.concatenate(parts, axis=1)
