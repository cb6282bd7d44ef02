"""The team-strategy interface: observations in, (V, theta) commands out.

Robots of a team of three are ordered (L, C, R): straddler L, tracker C,
straddler R (paper Sec. III-B). A strategy sees only what the robots measured
and what arrived over the radio; it never sees ground truth.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

__all__ = ["PASSIVE", "ACTIVE", "TRACKER", "TeamObservation", "TeamCommand", "TeamStrategy"]

PASSIVE, ACTIVE, TRACKER = 0, 1, 2
"""Mode codes: straddler in U_P, straddler in U_A, the tracker."""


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

    speed: (N,) V_i >= 0; heading: (N,) theta_i in radians;
    mode: (N,) PASSIVE, ACTIVE or TRACKER; saturated: (N,) True where the
    command was cut to the top speed.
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
    """A pluggable team controller; it keeps its own state between steps."""

    @abstractmethod
    def step(self, obs: TeamObservation) -> TeamCommand:
        """Commands for the next control period from the latest observations."""

    @property
    @abstractmethod
    def estimate(self) -> np.ndarray:
        """(2,) the team's current estimate of a point on the boundary."""
