"""One robot's onboard software as its own node: its own copy of the team strategy, fed what the
robot knows each period, told which teammates are lost (docs/hardware.md "One node per robot").

With a perfect radio every robot knows the same samples, so every copy computes the same team
commands as the one central strategy of an in-process run, bit for bit, and the robot obeys its
own row. Behind an imperfect radio the copy is the robot's ``DecentralizedTeam`` stepped on what
this robot heard (its ``step`` gives every row the robot's own view), whose row of the robot is
the row the in-process copy of that robot computes. A teammate lost (its node died, or it was
disabled) is told to the copy once, in the order the losses happened, before the copy's step
(``StraddleChain.lose``; docs/trackers.md "A chain that loses a robot").
"""

from __future__ import annotations

from collections.abc import Sequence

from robots.team.contract import TeamCommand, TeamObservation, TeamStrategy

__all__ = ["OnboardRobot"]


class OnboardRobot:
    """Robot ``row`` of ``team`` (the team's own index), running its copy ``team``."""

    def __init__(self, team: TeamStrategy, row: int) -> None:
        if not 0 <= row < team.size:
            raise ValueError(f"robot {row} is not one of the team's {team.size} robots")
        self.team, self.row = team, row
        self.lost: list[int] = []
        """The teammates the copy has been told are lost, in that order."""

    def step(self, obs: TeamObservation, lost: Sequence[int] = ()) -> TeamCommand:
        """The copy's commands for the whole team (the robot obeys row ``row``), after telling
        it of the teammates in ``lost`` it has not been told of yet."""
        for robot in lost:
            if robot not in self.lost:
                self.lost.append(robot)
                self.team.lose(robot)
        return self.team.step(obs)
