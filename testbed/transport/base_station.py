"""The base station: ``testbed base-station SCENARIO`` (docs/hardware.md "The base station").

The lab-side half of the world's radio: it subscribes to every robot's ``/robot_<i>/pose`` (the
camera network's fixes), evaluates the scenario's virtual current at each fix as it arrives (the
paper's lab: the current is computed at the robot's localized pose and injected), publishes it as
``/robot_<i>/flow`` and keeps the robot's samples; each control period of the wall clock
it sends each team, on ``/team_<k>/team_input``, each robot's newest sample taken by the
period's time (one stamped later waits for its period), the ``TeamInput`` the world sends
(``testbed.transport.messages.team_input``), with the robots lost so far: a robot is lost once
it has had no pose for ``lost_after`` wall seconds, and stays lost.

Times are the run's: a pose stamped s (the localizer's clock) was taken at s - ``epoch``
(``epoch`` 0: the stamps are the run's time already, as footage's are; ``first``: the first
pose's stamp). The flow is evaluated at that time. Period 0 goes out once every robot has a pose
and every team's topic has as many readers as the team has robots (its nodes); its time is the
newest pose's, and period k's k control periods later; after the scenario's duration the station
tells the nodes the run has ended (``stop``), as it does when it is stopped (Ctrl-C).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from cyclonedds.core import ReadCondition, SampleState, WaitSet
from cyclonedds.util import duration

from testbed.errors import UsageError
from testbed.run.world import random_streams, team_count
from testbed.sensors.probe import FlowProbe
from testbed.settings.scenario import Scenario, build_flow
from testbed.transport.dds import HISTORY, participant, reader, writer
from testbed.transport.messages import (
    PoseStamped,
    TeamInput,
    Vector3Stamped,
    flow_message,
    robot_topic,
    team_input,
    team_topic,
)

__all__ = ["StationStats", "BaseStation"]

POLL = 0.05
"""Wall seconds between looks for the nodes' readers before period 0."""
ACK_TIMEOUT = 2.0
"""Wall seconds the last message has to reach its readers before the station exits."""
TIME_SLACK = 1e-9
"""Seconds by which a sample's time may pass its period's and still be in it (nanosecond
stamps)."""


@dataclass
class StationStats:
    """What a run of the station did: ``periods`` published, ``poses`` received, ``latency``
    (s) from each pose written (the publisher's wall clock, DDS's source time stamp) after
    period 0 to the first team input that carries it written, ``flow_latency`` (s) from each
    pose written to its flow sample written (the bus and the station's own work), ``jitter``
    (s) of each period against its wall clock schedule, ``cpu_seconds`` of the process from
    period 0 on, and the robots ``lost`` (over all teams, in the order they were lost)."""

    periods: int = 0
    poses: int = 0
    latency: list[float] = field(default_factory=list)
    flow_latency: list[float] = field(default_factory=list)
    jitter: list[float] = field(default_factory=list)
    cpu_seconds: float = 0.0
    lost: list[int] = field(default_factory=list)


class BaseStation:
    """The base station of ``scn`` on DDS domain ``domain`` (module docstring)."""

    def __init__(self, scn: Scenario, domain: int, lost_after: float,
                 epoch: float | None = 0.0) -> None:
        if not scn.radio.perfect:
            raise UsageError("the base station sends each team its samples on its team's topic "
                             "(the perfect radio): the scenario's [radio] is not perfect",
                             key="radio")
        if not (math.isfinite(lost_after) and lost_after > 0):
            raise UsageError(f"--lost-after {lost_after:g}: must be a finite time > 0 s")
        self.scn, self.lost_after, self.epoch = scn, lost_after, epoch
        self.size, teams = scn.strategy.team.robots, team_count(scn)
        n = self.size * teams
        self.probe = FlowProbe(build_flow(scn), scn.noise.measurement, scn.control_period,
                               random_streams(scn.seed)["measurement"])
        self.probe.prepare()
        self._dp = participant(domain)
        self._poses = [reader(self._dp, robot_topic(i, "pose"), PoseStamped) for i in range(n)]
        self._flows = [writer(self._dp, robot_topic(i, "flow"), Vector3Stamped)
                       for i in range(n)]
        self._inputs = [writer(self._dp, team_topic(k), TeamInput) for k in range(teams)]
        self._waitset = WaitSet(self._dp)
        for r in self._poses:
            self._waitset.attach(ReadCondition(r, SampleState.Any))
        self.xy, self.uv = np.full((n, 2), np.nan), np.full((n, 2), np.nan)
        self.stamp = np.full(n, np.nan)
        """Each robot's sample in the team's input: position, flow there, its time (the
        run's), the newest taken by the period's time."""
        self._pending: list[list[tuple]] = [[] for _ in range(n)]
        """Each robot's samples (time, position, flow, the pose's write time) received but not
        yet in a team input, oldest first: a sample waits for a period at or after its time."""
        self._newest = np.full(n, np.nan)
        """The time of each robot's newest pose received."""
        self._heard = np.full(n, np.nan)
        """The wall time (monotonic) each robot's newest pose arrived."""
        self._written: dict[int, float] = {}
        """Robots whose sample no team input has carried yet: its pose's write time."""
        self._lost: list[list[int]] = [[] for _ in self._inputs]
        self.stats = StationStats()

    def _take(self) -> None:
        """Every pose arrived: its sample (the flow at it) kept, its flow published."""
        for i, r in enumerate(self._poses):
            for msg in r.take(N=HISTORY):
                if not isinstance(msg, PoseStamped):  # a publisher gone: no data
                    continue
                stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
                if self.epoch is None:
                    self.epoch = stamp
                t = stamp - self.epoch
                if t <= self._newest[i]:  # late or repeated: the newest stamp wins (docs/radio.md)
                    continue
                xy = np.array([[msg.pose.position.x, msg.pose.position.y]])
                uv = self.probe.measure(t, xy)[0]
                self._flows[i].write(flow_message(msg.header.stamp, uv))
                written = 1e-9 * msg.sample_info.source_timestamp
                self.stats.flow_latency.append(time.time() - written)
                self._pending[i].append((t, xy[0], uv, written))
                self._newest[i], self._heard[i] = t, time.monotonic()
                self.stats.poses += 1

    def _carry(self, t: float) -> None:
        """Each robot's newest sample taken by ``t`` becomes its sample; later ones wait (two
        clocks: a pose may arrive stamped after the period the station's clock has reached)."""
        for i, pending in enumerate(self._pending):
            due = [sample for sample in pending if sample[0] <= t + TIME_SLACK]
            if due:
                self.stamp[i], self.xy[i], self.uv[i], self._written[i] = due[-1]
                self._pending[i] = pending[len(due):]

    def run(self) -> StationStats:
        """Serve until the scenario's duration has passed (module docstring); the stop message
        goes out however the run ends."""
        try:
            self._serve()
        finally:
            for w in self._inputs:
                w.write(TeamInput(stop=True))
            for w in self._inputs:
                w.wait_for_acks(duration(seconds=ACK_TIMEOUT))
        return self.stats

    def _serve(self) -> None:
        period = self.scn.control_period
        while np.isnan(self._newest).any() or any(
                len(w.get_matched_subscriptions()) < self.size for w in self._inputs):
            self._waitset.wait(duration(seconds=POLL))
            self._take()
        schedule, t0 = time.monotonic(), float(np.max(self._newest))
        self._carry(t0)
        self._written.clear()  # the latency of a pose that waited for the nodes is not the bus's
        cpu = time.process_time()
        k = 0
        while t0 + k * period < self.scn.duration - period / 2:
            due = schedule + k * period
            while (remaining := due - time.monotonic()) > 0:
                self._waitset.wait(duration(seconds=remaining))
                self._take()
            self._take()
            self.stats.jitter.append(time.monotonic() - due)
            self._publish(k, t0 + k * period)
            k += 1
        self.stats.periods = k
        self.stats.cpu_seconds = time.process_time() - cpu

    def _publish(self, k: int, t: float) -> None:
        self._carry(t)
        now = time.monotonic()
        for team, w in enumerate(self._inputs):
            part = slice(team * self.size, (team + 1) * self.size)
            for row in range(self.size):
                i = part.start + row
                if row not in self._lost[team] and now - self._heard[i] > self.lost_after:
                    self._lost[team].append(row)
                    self.stats.lost.append(i)
                    print(f"testbed base-station: robot {i} lost at t = {t:g} s (no pose for "
                          f"{self.lost_after:g} s)", file=sys.stderr, flush=True)
            w.write(team_input(k, t, self.xy[part], self.uv[part], self.stamp[part],
                               self._lost[team]))
        written = time.time()
        self.stats.latency += [written - at for at in self._written.values()]
        self._written.clear()
