"""Every robot runs its own copy of the team strategy on what it has heard over the radio.

The paper's tracker C computes the team's targets from the samples its
straddlers send it (Sec. III-B); with a real radio those samples arrive late
or not at all, and each straddler must steer by what it knows. So each robot
i keeps a copy of the team strategy, feeds it its own sample (always fresh)
and its teammates' samples as they arrived, and obeys row i of that copy's
command. Under a perfect radio every copy sees the same observation and the
team behaves exactly as one centralized strategy.

What a copy does with stale teammates (``StaleHandling``):

- ``coping = "as_sent"`` (the paper strategy as it is): a teammate's sample
  is used with the position and flow it was sent with. The sample buffer
  (``robots.estimators.history``) takes a sample only when its stamp is newer, so a
  missing message leaves the last one in place and a robot whose last
  message is old is steered from where it was when it sent it.
- ``coping = "extrapolate"``: a teammate's position is dead-reckoned to the
  present with the ground velocity of its last two messages, x + v (t - s),
  and handed to the copy stamped t; its flow is used as sent.
- ``hold_after``: a robot that has not heard from some teammate for longer
  than this (or never yet) holds station, v = -u (it cancels the measured
  current, mode ``HOLD``), until the teammate is heard again. Its copy keeps
  taking in samples meanwhile, so it resumes from the newest it knows.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from robots.goto import saturate
from robots.team import TeamCommand, TeamObservation, TeamStrategy

__all__ = ["HOLD", "COPINGS", "StaleHandling", "DecentralizedTeam"]

HOLD = 3
"""Mode code of a robot holding station for want of news from a teammate."""

COPINGS = ("as_sent", "extrapolate")
"""How a robot's copy uses a teammate's last sample: as sent, or dead-reckoned to now."""


@dataclass(frozen=True)
class StaleHandling:
    """coping: one of ``COPINGS``; hold_after: > 0, the age of a teammate's newest
    sample beyond which a robot holds station (inf: never)."""

    coping: str = "as_sent"
    hold_after: float = math.inf

    def __post_init__(self) -> None:
        if self.coping not in COPINGS:
            raise ValueError(f"StaleHandling.coping must be one of "
                             f"{', '.join(map(repr, COPINGS))} (got {self.coping!r})")
        if not self.hold_after > 0:
            raise ValueError(f"StaleHandling.hold_after must be > 0 (got {self.hold_after!r})")


class DecentralizedTeam(TeamStrategy):
    """``robots`` copies of the strategy made by ``build``, robot i obeying copy i.

    ``estimate`` is the estimate of the copy run by the strategy's
    ``estimator_robot`` if it names one, else robot 1 (the tracker C of a
    triple); until that copy has run (it waits to hear from every teammate)
    it is that robot's own position, where the copy's low-pass filter starts
    (P7). The hold command is capped at the strategy's ``params.top_speed``.
    """

    def __init__(self, build: Callable[[], TeamStrategy], robots: int,
                 handling: StaleHandling | None = None) -> None:
        self.copies = [build() for _ in range(robots)]
        self.handling = handling if handling is not None else StaleHandling()
        self.robots = robots
        self._estimator = getattr(self.copies[0], "estimator_robot", 1)
        self._top_speed = self.copies[0].params.top_speed
        # per [receiver, sender]: the newest and the previous distinct sample heard
        self._last_xy = np.full((robots, robots, 2), np.nan)
        self._last_stamp = np.full((robots, robots), -np.inf)
        self._prev_xy = np.full((robots, robots, 2), np.nan)
        self._prev_stamp = np.full((robots, robots), -np.inf)
        self._others = ~np.eye(robots, dtype=bool)
        self._started = np.zeros(robots, dtype=bool)
        self._own_xy = np.full(2, np.nan)

    @property
    def params(self):
        return self.copies[0].params

    @property
    def estimate(self) -> np.ndarray:
        if self._started[self._estimator]:
            return self.copies[self._estimator].estimate
        return self._own_xy.copy()

    def step(self, obs: TeamObservation) -> TeamCommand:
        """Every robot hears everything at once (a perfect radio)."""
        n = self.robots
        return self.step_views(obs.t, np.broadcast_to(obs.position, (n, n, 2)),
                               np.broadcast_to(obs.flow, (n, n, 2)),
                               np.broadcast_to(obs.stamp, (n, n)))

    def step_views(self, t: float, position: np.ndarray, flow: np.ndarray,
                   stamp: np.ndarray) -> TeamCommand:
        """Commands from every robot's own view: position, flow (N, N, 2) and stamp (N, N)
        indexed [receiver, sender], as ``testbed.sensors.radio.RadioChannel`` gives them."""
        n = self.robots
        self._own_xy = np.array(position[self._estimator, self._estimator], dtype=float)
        newer = stamp > self._last_stamp
        self._prev_xy[newer], self._prev_stamp[newer] = self._last_xy[newer], \
            self._last_stamp[newer]
        self._last_xy[newer], self._last_stamp[newer] = position[newer], stamp[newer]
        age = np.where(self._others, t - stamp, 0.0)
        hold = ~(age <= self.handling.hold_after).all(axis=1)
        if self.handling.coping == "extrapolate":
            position, stamp = self._extrapolated(t, position, stamp)
        speed, heading = np.zeros(n), np.zeros(n)
        mode, saturated = np.zeros(n, dtype=np.int8), np.zeros(n, dtype=bool)
        for i, copy in enumerate(self.copies):
            heard = np.isfinite(stamp[i]).all()
            if heard:
                cmd = copy.step(TeamObservation(t, position[i], flow[i], stamp[i]))
                self._started[i] = True
            if heard and not hold[i]:
                speed[i], heading[i] = cmd.speed[i], cmd.heading[i]
                mode[i], saturated[i] = cmd.mode[i], cmd.saturated[i]
            else:
                s, h, sat = saturate(-flow[i, i], self._top_speed)
                speed[i], heading[i], saturated[i], mode[i] = s, h, sat, HOLD
        return TeamCommand(speed=speed, heading=heading, mode=mode, saturated=saturated)

    def _extrapolated(self, t, position, stamp):
        """Teammates dead-reckoned to ``t`` with their last two messages' ground velocity."""
        known = self._others & np.isfinite(self._last_stamp)
        moving = known & np.isfinite(self._prev_stamp)
        span = self._last_stamp[moving] - self._prev_stamp[moving]
        velocity = np.zeros_like(self._last_xy)
        velocity[moving] = (self._last_xy[moving] - self._prev_xy[moving]) / span[:, None]
        position, stamp = np.array(position), np.array(stamp)
        ahead = (t - self._last_stamp[known])[:, None]
        position[known] = self._last_xy[known] + velocity[known] * ahead
        stamp[known] = t
        return position, stamp
