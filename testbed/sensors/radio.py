"""The radio between the robots of a team: latency, message rate, loss, range, bursts.

The paper's straddlers "communicate these measurements and their relative
positions to robot C" (Sec. III-B); its future work asks how communication
delays and missed transmissions change the tracking. Here each robot
broadcasts its own latest sample (position, flow, stamp) every
``message_period``; each copy of a message to each teammate is lost

- when the teammate is farther than ``range`` (true positions, at sending);
- with probability ``drop`` in the good state of a Gilbert-Elliott channel
  per link, ``burst_drop`` in its bad state; a link enters the bad state
  with probability ``burst_enter`` and leaves it with ``burst_exit`` per
  message, so a burst lasts 1 / ``burst_exit`` messages on average;

and otherwise arrives ``latency`` + U(0, ``jitter``) after it was sent, with
its original stamp. Every robot keeps what it last heard from each teammate
(the newest stamp wins, so late or reordered messages are ignored) and its
own sample fresh. The team is deployed in a known formation (Assumption 1),
so at the first exchange every robot knows its teammates' first samples.
The defaults are a perfect radio, under which a run is the same, bit for
bit, as one without a radio.

The radio is a stage of the run (``testbed.run.runner``): each period the team's
``RadioChannel`` carries the robots' samples, and every robot runs its own copy of
the team strategy on what it has heard (``robots.team.decentralized``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

__all__ = ["RadioSpec", "RadioChannel", "radio_metrics"]

_DUE_SLACK = 1e-9
"""Relative slack on the message period, so that a send time a rounding short
of a control tick still goes out at that tick."""


@dataclass(frozen=True)
class RadioSpec:
    """The ``[radio]`` scenario table; times in the scenario's time unit.

    latency: delay of every message, >= 0. jitter: extra delay, uniform in
    [0, jitter], >= 0. message_period: time between a robot's broadcasts,
    >= 0 (0: every control period). drop: loss probability per message and
    link in the good state, in [0, 1]. range: the farthest a message
    reaches, > 0 (inf: unlimited). burst_enter, burst_exit: Gilbert-Elliott
    transition probabilities per message, in [0, 1], burst_exit > 0.
    burst_drop: loss probability in the bad state, in [0, 1].
    coping, hold_after: what the onboard software does with stale teammates
    (``robots.team.decentralized.StaleHandling``).
    """

    latency: float = field(default=0.0, metadata={"ge": 0})
    jitter: float = field(default=0.0, metadata={"ge": 0})
    message_period: float = field(default=0.0, metadata={"ge": 0})
    drop: float = field(default=0.0, metadata={"ge": 0, "le": 1})
    range: float = field(default=math.inf, metadata={"gt": 0, "inf": True})
    burst_enter: float = field(default=0.0, metadata={"ge": 0, "le": 1})
    burst_exit: float = field(default=1.0, metadata={"gt": 0, "le": 1})
    burst_drop: float = field(default=1.0, metadata={"ge": 0, "le": 1})
    coping: Literal["as_sent", "extrapolate"] = "as_sent"
    hold_after: float = field(default=math.inf, metadata={"gt": 0, "inf": True})

    @property
    def perfect(self) -> bool:
        """True when every message arrives at once: the run needs no radio at all."""
        return (self.latency == 0 and self.jitter == 0 and self.message_period == 0
                and self.drop == 0 and self.burst_enter == 0 and self.range == math.inf)

    @property
    def loss_rate(self) -> float:
        """Long-run fraction of messages lost in range: the Gilbert-Elliott stationary mix."""
        bad = self.burst_enter / (self.burst_enter + self.burst_exit)
        return (1 - bad) * self.drop + bad * self.burst_drop


class RadioChannel:
    """The messages among the ``robots`` robots of one team, with its own random stream.

    Arrays are indexed [receiver, sender]: ``exchange`` returns position
    (N, N, 2), flow (N, N, 2) and stamp (N, N), row i being what robot i
    knows of everyone (its own sample on the diagonal; NaN and stamp -inf
    for a teammate not heard from yet).
    """

    def __init__(self, spec: RadioSpec, robots: int, rng: np.random.Generator) -> None:
        self.spec, self.robots, self.rng = spec, robots, rng
        n = robots
        self._next_send = np.zeros(n)
        self._bad = np.zeros((n, n), dtype=bool)
        self._others = ~np.eye(n, dtype=bool)
        self.position = np.full((n, n, 2), np.nan)
        self.flow = np.full((n, n, 2), np.nan)
        self.stamp = np.full((n, n), -np.inf)
        self._pending = {
            "arrival": np.zeros(0), "receiver": np.zeros(0, dtype=int),
            "sender": np.zeros(0, dtype=int), "stamp": np.zeros(0),
            "position": np.zeros((0, 2)), "flow": np.zeros((0, 2)),
        }
        self.attempted = 0
        self.delivered = 0
        self._age_sum, self._age_max, self._age_count = 0.0, 0.0, 0

    def exchange(self, t: float, true_xy: np.ndarray, position: np.ndarray, flow: np.ndarray,
                 stamp: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Broadcast the samples due at ``t``, deliver what has arrived, return every view.

        ``true_xy`` (N, 2) decides the range; ``position``, ``flow`` (N, 2) and
        ``stamp`` (N,) are each robot's own latest sample.
        """
        if not np.isfinite(self.stamp).any():
            self.position[:], self.flow[:], self.stamp[:] = position, flow, stamp
        self._send(t, true_xy, position, flow, stamp)
        self._deliver(t)
        n = self.robots
        pos, uv, st = self.position.copy(), self.flow.copy(), self.stamp.copy()
        own = np.arange(n)
        pos[own, own], uv[own, own], st[own, own] = position, flow, stamp
        heard = np.isfinite(self.stamp) & self._others
        if heard.any():
            age = t - self.stamp[heard]
            self._age_sum += float(age.sum())
            self._age_count += int(age.size)
            self._age_max = max(self._age_max, float(age.max()))
        return pos, uv, st

    def _send(self, t, true_xy, position, flow, stamp) -> None:
        spec = self.spec
        due = t >= self._next_send - _DUE_SLACK * max(spec.message_period, 1.0)
        if not due.any():
            return
        self._next_send[due] += spec.message_period
        u_state, u_loss, u_delay = self.rng.random((3, self.robots, self.robots))
        gap = true_xy[:, None, :] - true_xy[None, :, :]
        links = due[None, :] & self._others
        self.attempted += int(links.sum())
        self._bad = np.where(links, np.where(self._bad, u_state >= spec.burst_exit,
                                             u_state < spec.burst_enter), self._bad)
        loss = np.where(self._bad, spec.burst_drop, spec.drop)
        in_range = np.hypot(gap[..., 0], gap[..., 1]) <= spec.range
        receiver, sender = np.nonzero(links & in_range & (u_loss >= loss))
        new = {
            "arrival": t + spec.latency + spec.jitter * u_delay[receiver, sender],
            "receiver": receiver, "sender": sender, "stamp": stamp[sender],
            "position": position[sender], "flow": flow[sender],
        }
        self._pending = {k: np.concatenate([v, new[k]]) for k, v in self._pending.items()}

    def _deliver(self, t: float) -> None:
        p = self._pending
        arrived = p["arrival"] <= t + _DUE_SLACK * max(t, 1.0)
        if not arrived.any():
            return
        got = {k: v[arrived] for k, v in p.items()}
        self._pending = {k: v[~arrived] for k, v in p.items()}
        self.delivered += int(arrived.sum())
        # the newest stamp per link wins; older or reordered messages are dropped
        order = np.argsort(got["stamp"], kind="stable")[::-1]
        link = got["receiver"][order] * self.robots + got["sender"][order]
        _, first = np.unique(link, return_index=True)
        pick = order[first]
        i, j, s = got["receiver"][pick], got["sender"][pick], got["stamp"][pick]
        newer = s > self.stamp[i, j]
        i, j, pick = i[newer], j[newer], pick[newer]
        self.stamp[i, j] = got["stamp"][pick]
        self.position[i, j] = got["position"][pick]
        self.flow[i, j] = got["flow"][pick]

    def stats(self) -> dict[str, float | None]:
        """The fraction of link messages delivered (those still in flight count as not) and
        the mean and largest age of the teammates' samples the robots held, over the run."""
        return {
            "radio_delivered_fraction":
                self.delivered / self.attempted if self.attempted else None,
            "radio_teammate_age_mean":
                self._age_sum / self._age_count if self._age_count else None,
            "radio_teammate_age_max": self._age_max if self._age_count else None,
        }


def radio_metrics(radios: list[RadioChannel | None]) -> dict[str, float | None]:
    """The radio's statistics over every team behind one (empty without a radio)."""
    stats = [radio.stats() for radio in radios if radio is not None]
    if not stats:
        return {}
    out = {}
    for key in stats[0]:
        values = [v[key] for v in stats if v[key] is not None]
        reduce = max if key.endswith("_max") else (lambda v: sum(v) / len(v))
        out[key] = float(reduce(values)) if values else None
    return out
