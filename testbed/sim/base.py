"""The simulator contract shared by the kinematic and PyBullet backends.

One call of ``step`` advances the world by one control period with the
robots' through-water commands held (paper eq. kinematics; docs/design.md
"Data flow of one control period"). The backend decides how a command becomes
motion: the kinematic model adds the true current to V (cos theta, sin theta);
the arena turns it into wheel speeds with the onboard drive code.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Fault", "Simulator"]


@dataclass(frozen=True)
class Fault:
    """Something that went wrong during a run, recorded instead of raised.

    kind: a short slug such as ``left_domain``, ``wall_contact``,
    ``robot_contact``, ``tipped``, ``stuck``, ``lost``.
    """

    t: float
    robot: int
    kind: str
    detail: str = ""

    def as_dict(self) -> dict:
        return {"t": self.t, "robot": self.robot, "kind": self.kind, "detail": self.detail}


@dataclass
class Simulator(ABC):
    """A world holding N robots; poses are (N, 3) arrays of (x, y, theta)."""

    faults: list[Fault] = field(default_factory=list, init=False)

    @abstractmethod
    def reset(self, poses: np.ndarray, t0: float) -> None:
        """Place the robots at ``poses`` (N, 3) at time ``t0``."""

    @abstractmethod
    def step(self, speed: np.ndarray, heading: np.ndarray, localized: np.ndarray) -> None:
        """Advance one control period holding the commands (V_i, theta_i).

        ``localized`` (N, 3) are the poses the robots believe they have; a
        backend whose robots emulate the current uses them (the current is
        taken at the localized position, as on the paper's hardware).
        """

    @property
    @abstractmethod
    def t(self) -> float:
        """The simulated time now."""

    @abstractmethod
    def poses(self) -> np.ndarray:
        """(N, 3) the true poses, for sensors and scoring only."""

    def series(self) -> dict[str, np.ndarray]:
        """Backend-specific per-step readings to record, e.g. ``wheel_speed`` (N, 2)."""
        return {}

    def close(self) -> None:  # noqa: B027 - most backends hold nothing to release
        """Release what the backend holds (a physics client, for instance)."""
