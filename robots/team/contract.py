"""The team's contract with the world: observations in, (V, theta) commands out, and what the
team is (docs/design.md "The team says what it is").

A strategy sees only what the robots measured and what arrived over the radio; it never sees
ground truth. It says its settings, its size, the role of each robot, which robots are trackers
and straddlers, its PIM triples and whose estimate is the team's, so that nothing outside it
guesses them from names or indices.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np

from robots.team.batching import in_groups
from robots.team.formation import Formation, chain
from robots.team.settings import TeamSettings

__all__ = ["Mode", "TeamObservation", "TeamCommand", "TeamStrategy", "step_teams"]


class Mode(IntEnum):
    """What a robot does this period; the values are those ``run.npz`` records."""

    PASSIVE = 0
    """A straddler in U_P: it drifts with the current (P2)."""
    ACTIVE = 1
    """A straddler in U_A: it goes to its target p_i (P1, P2)."""
    TRACKER = 2
    """A tracker C."""
    HOLD = 3
    """A robot holding station for want of news from a teammate (``robots.team.decentralized``)."""


@dataclass(frozen=True)
class TeamObservation:
    """What the team knows at time ``t``.

    position: (N, 2) each robot's measured (localized) position.
    flow: (N, 2) each robot's measured flow velocity at that position.
    stamp: (N,) the time each sample was taken (older than ``t`` when a
        message was delayed or lost).
    """

    t: float
    position: np.ndarray
    flow: np.ndarray
    stamp: np.ndarray


@dataclass(frozen=True)
class TeamCommand:
    """Through-water commands of eq. (kinematics), one per robot.

    speed: (N,) V_i >= 0; heading: (N,) theta_i in radians; mode: (N,) ``Mode`` values (int8);
    saturated: (N,) True where the command was cut to the top speed.
    """

    speed: np.ndarray
    heading: np.ndarray
    mode: np.ndarray
    saturated: np.ndarray

    @property
    def velocity(self) -> np.ndarray:
        """(N, 2) the commanded through-water velocity V (cos theta, sin theta)."""
        return self.speed[:, None] * np.stack([np.cos(self.heading), np.sin(self.heading)], -1)


class TeamStrategy(ABC):
    """One team's onboard software: it keeps its own state between steps and says what it is.

    The team is a chain (``robots.team.formation``) of ``settings.robots`` robots; its shape
    (``size``, ``roles``, ``trackers``, ``straddlers``, ``triples``, ``estimator``) follows from
    that. Robot indices are the team's own, 0 ... size - 1, in the order of the observations.
    """

    @property
    @abstractmethod
    def settings(self) -> TeamSettings:
        """The team's settings."""

    @property
    @abstractmethod
    def tracker_settings(self) -> Any:
        """The settings of the team's tracker (a dataclass of ``robots.trackers``)."""

    @property
    def formation(self) -> Formation:
        """The chain this team is."""
        return chain(self.settings.robots)

    @property
    def size(self) -> int:
        """N, the team's robots."""
        return self.formation.size

    @property
    def roles(self) -> tuple[str, ...]:
        """Per robot: "C" (a tracker), "L" or "R" (a straddler on the negative or positive side)."""
        return self.formation.roles

    @property
    def trackers(self) -> tuple[int, ...]:
        """The trackers' indices."""
        return self.formation.trackers

    @property
    def straddlers(self) -> tuple[int, ...]:
        """The straddlers' indices."""
        return self.formation.straddlers

    @property
    def triples(self) -> tuple[tuple[int, int, int], ...]:
        """(left, tracker, right) per tracker, left on the negative side."""
        return self.formation.triples

    @property
    def estimator(self) -> int:
        """The robot whose filtered position is the team's estimate: the middle tracker."""
        return self.formation.estimator

    @property
    @abstractmethod
    def estimate(self) -> np.ndarray:
        """(2,) the team's current estimate of a point on the boundary (P7)."""

    @abstractmethod
    def step(self, obs: TeamObservation) -> TeamCommand:
        """Commands for the next control period from the latest observations."""

    @classmethod
    def step_all(cls, teams: Sequence[TeamStrategy], observations: Sequence[TeamObservation]
                 ) -> list[TeamCommand]:
        """``step`` of many teams of this class at once, each command bit for bit that team's own
        ``step`` (docs/trackers.md "Batches"); by default one after another."""
        return [team.step(obs) for team, obs in zip(teams, observations, strict=True)]


def step_teams(teams: Sequence[TeamStrategy], observations: Sequence[TeamObservation]
               ) -> list[TeamCommand]:
    """Each team's ``step`` on its observation, in order, the teams of one class together
    (``TeamStrategy.step_all``)."""
    if len(teams) == 1:  # a run's one team, every period
        return [teams[0].step(observations[0])]
    return in_groups(list(zip(teams, observations, strict=True)), lambda pair: type(pair[0]),
                     lambda pairs: type(pairs[0][0]).step_all(*zip(*pairs, strict=True)))
