"""Localizers: the poses the robots are told, with noise, latency and dropouts.

``TruthLocalizer`` takes the true pose and adds Gaussian position and heading
noise; camera models (rendered or analytic) live behind the same interface.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass, field

import numpy as np

__all__ = ["LocalizerReading", "Localizer", "TruthLocalizer"]


@dataclass(frozen=True)
class LocalizerReading:
    """pose (N, 3) the poses handed to the robots; stamp (N,) the time each was
    taken; fresh (N,) False where the pose was dropped and the last one held;
    lost (N,) True once a robot has gone unseen for longer than ``lost_after``."""

    pose: np.ndarray
    stamp: np.ndarray
    fresh: np.ndarray
    lost: np.ndarray


class Localizer(ABC):
    @abstractmethod
    def observe(self, t: float, true_poses: np.ndarray) -> LocalizerReading:
        """The reading available at time ``t`` given the true poses (N, 3) now."""


@dataclass
class TruthLocalizer(Localizer):
    """The true pose plus noise, delivered ``latency`` seconds late.

    With probability ``dropout`` a robot's pose is not delivered at a call and
    its last one is held (flagged not fresh); a robot whose held pose is older
    than ``lost_after`` is flagged lost. Until ``latency`` has elapsed the
    first pose is delivered.
    """

    position_sigma: float
    heading_sigma: float
    latency: float
    dropout: float
    lost_after: float
    rng: np.random.Generator
    _pending: deque = field(init=False, default_factory=deque, repr=False)
    _held: LocalizerReading | None = field(init=False, default=None, repr=False)

    def observe(self, t: float, true_poses: np.ndarray) -> LocalizerReading:
        n = len(true_poses)
        noisy = np.array(true_poses, dtype=float)
        # random numbers are drawn only for the effects that are on: the control loop
        # calls this every period, and a noise-free localizer costs nothing then
        if self.position_sigma > 0:
            noisy[:, :2] += self.position_sigma * self.rng.standard_normal((n, 2))
        if self.heading_sigma > 0:
            noisy[:, 2] += self.heading_sigma * self.rng.standard_normal(n)
        self._pending.append((t, noisy))
        while len(self._pending) > 1 and self._pending[1][0] <= t - self.latency + 1e-12:
            self._pending.popleft()
        stamp_t, delivered = self._pending[0]
        if self._held is None or self.dropout == 0:
            dropped = np.zeros(n, dtype=bool)
            pose, stamp = delivered, np.full(n, stamp_t)
        else:
            dropped = self.rng.random(n) < self.dropout
            pose = np.where(dropped[:, None], self._held.pose, delivered)
            stamp = np.where(dropped, self._held.stamp, stamp_t)
        self._held = LocalizerReading(pose, stamp, ~dropped, t - stamp > self.lost_after)
        return self._held
