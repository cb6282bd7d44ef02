"""Robots that die mid-run (``start.disable``): from its time a disabled robot's motors and radio
are dead, so it drifts with the current, and its team is told it is lost and re-forms its chain
without it (``robots.team.engine.StraddleChain.lose``; docs/trackers.md "A chain that loses a
robot"). The world's side of a fault: the robot's own software is unchanged."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from robots.team.contract import Mode, TeamCommand, TeamObservation, TeamStrategy
from robots.team.formation import Formation
from robots.team.settings import TeamSettings

__all__ = ["Disabled"]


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

    def step(self, obs: TeamObservation) -> TeamCommand:
        for robot, t in sorted(self.at.items(), key=lambda item: item[1]):
            if robot not in self._dead and obs.t >= t:
                self._dead.add(robot)
                self.team.lose(robot)
        cmd = self.team.step(obs)
        dead = sorted(self._dead)
        cmd.speed[dead] = 0.0
        cmd.mode[dead] = Mode.HOLD
        cmd.saturated[dead] = False
        return cmd
