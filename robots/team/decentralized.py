"""Every robot runs its own copy of the team strategy on what it has heard over the radio
(docs/design.md "Data flow of one control period").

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
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np

from robots.team.contract import Mode, TeamCommand, TeamObservation, TeamStrategy
from robots.team.goto import saturate
from robots.team.settings import TeamSettings

__all__ = ["Coping", "COPINGS", "StaleHandling", "DecentralizedTeam"]

Coping = Literal["as_sent", "extrapolate"]
"""How a robot's copy uses a teammate's last sample: as sent, or dead-reckoned to now."""
COPINGS = get_args(Coping)
"""The ``Coping`` values, for the radio's settings."""


@dataclass(frozen=True)
class StaleHandling:
    """What the copies do with stale teammates (module docstring).

    coping: "as_sent" or "extrapolate".
    hold_after: the age of a teammate's newest sample beyond which a robot holds station, in
        the scenario's time unit; > 0, inf = never.
    """

    coping: Coping = "as_sent"
    hold_after: float = field(default=math.inf, metadata={"gt": 0, "inf": True})


class DecentralizedTeam(TeamStrategy):
    """One copy of the strategy made by ``build`` per robot, robot i obeying copy i.

    The team is what its copies are (settings, size, roles, ...). ``estimate`` is the
    estimate of the copy run by the team's ``estimator``; until that copy has run (it waits
    to hear from every teammate) it is that robot's own position, where the copy's low-pass
    filter starts (P7). The hold command is capped at the team's top speed.
    """

    def __init__(self, build: Callable[[], TeamStrategy],
                 handling: StaleHandling | None = None) -> None:
        first = build()
        robots = first.size
        self.copies = [first] + [build() for _ in range(robots - 1)]
        self.handling = handling if handling is not None else StaleHandling()
        # per [receiver, sender]: the newest and the previous distinct sample heard
        self._last_xy = np.full((robots, robots, 2), np.nan)
        self._last_stamp = np.full((robots, robots), -np.inf)
        self._prev_xy = np.full((robots, robots, 2), np.nan)
        self._prev_stamp = np.full((robots, robots), -np.inf)
        self._others = ~np.eye(robots, dtype=bool)
        self._started = np.zeros(robots, dtype=bool)
        self._own_xy = np.full(2, np.nan)

    @property
    def settings(self) -> TeamSettings:
        return self.copies[0].settings

    @property
    def tracker_settings(self) -> Any:
        return self.copies[0].tracker_settings

    @property
    def estimate(self) -> np.ndarray:
        if self._started[self.estimator]:
            return self.copies[self.estimator].estimate
        return self._own_xy.copy()

    def step(self, obs: TeamObservation) -> TeamCommand:
        """Every robot hears everything at once (a perfect radio)."""
        n = self.size
        return self.step_views(obs.t, np.broadcast_to(obs.position, (n, n, 2)),
                               np.broadcast_to(obs.flow, (n, n, 2)),
                               np.broadcast_to(obs.stamp, (n, n)))

    def step_views(self, t: float, position: np.ndarray, flow: np.ndarray,
                   stamp: np.ndarray) -> TeamCommand:
        """Commands from every robot's own view: position, flow (N, N, 2) and stamp (N, N)
        indexed [receiver, sender], as the testbed's radio channel gives them."""
        n = self.size
        e = self.estimator
        self._own_xy = np.array(position[e, e], dtype=float)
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
                s, h, sat = saturate(-flow[i, i], self.settings.top_speed)
                speed[i], heading[i], saturated[i], mode[i] = s, h, sat, Mode.HOLD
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
