"""The world's side of the bus: each period's ``TeamInput`` out to every robot's node, its
``RobotCommand`` back, on DDS (docs/hardware.md). The world is the radio: behind the perfect radio
a team's robots all get the team's samples on one team topic; behind an imperfect one each robot
gets on its own topic what the radio model delivered to it (``testbed.sensors.radio``).

Two clocks. ``lockstep``: the world publishes the period on ``/clock`` and to every node and
waits for every live node's command before it steps (PX4's software in the loop), so the run
is the in-process run bit for bit. ``realtime``: the wall clock drives; the world publishes each
period on its wall-clock schedule and takes the commands that arrive within the period (the
schedule starts once every node has answered period 0, as in lockstep: the nodes' boot); a
command that does not is a missed deadline (fault ``deadline_missed`` at the onset of each
episode, every miss counted) and the robot holds its last command. Each
command's latency (the period published to its command received, on the world's clock) and
each period's jitter (published late against the schedule) are recorded.

A node that exits, or sends no command for ``node_timeout`` wall seconds, is a robot lost
(fault ``node_lost``): from the next period on its team is told so, the chain re-forms without
it (``testbed.run.robot_loss``: the world's team becomes ``Disabled`` from that time, which is
also how the run is scored) and the robot drifts, as a robot of ``start.disable`` does. Its row
of the team's commands comes, until then, from a teammate's copy, which computes the same.
Behind an imperfect radio the team has no loss logic (``start.disable`` needs the perfect radio
too): the robot drifts from the next period on and its teammates are not told.
"""

from __future__ import annotations

import ctypes
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from cyclonedds.core import ReadCondition, SampleState, WaitSet
from cyclonedds.util import duration

from robots.team import Mode
from testbed.errors import UsageError
from testbed.run.robot_loss import Disabled
from testbed.run.runner import Decision, Sensing
from testbed.run.world import World
from testbed.sim.base import Fault
from testbed.transport.dds import HISTORY, participant, reader, writer
from testbed.transport.messages import (
    Clock,
    PoseStamped,
    RobotCommand,
    TeamInput,
    Time,
    Vector3Stamped,
    flow_message,
    pose_message,
    robot_topic,
    ros_time,
    team_input,
    team_topic,
    topic,
)
from testbed.transport.scheduling import collect_due, raised_priority, settle, unsettle
from testbed.transport.settings import Ros2Settings

__all__ = ["Bus"]

POLL = 0.02
"""Wall seconds between looks at the node processes while waiting for commands."""
STOP_GRACE = 3.0
"""Wall seconds a node has to exit after the run's end before it is terminated."""


def _die_with_parent() -> None:
    """In a node process started by the world: SIGTERM when the world dies (Linux prctl)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


@dataclass
class _Node:
    """One robot's node as the world sees it: its topics, and its process if the world
    started it."""

    robot: int
    team: int
    row: int
    inputs: object
    """Behind a radio, the writer of its own team input (what the radio delivered to it)."""
    commands: object
    pose: object
    flow: object
    arrived: object = None
    """The read condition of its commands, in the world's wait set while the node is alive."""
    process: subprocess.Popen | None = None
    log: Path | None = None
    alive: bool = True
    held: RobotCommand | None = None
    """The last command received (real time: what the robot does after a missed deadline)."""
    missing: bool = False
    """Real time: its last deadline passed without its command (a fault's episode is on)."""


@dataclass
class TransportStats:
    """The per-period series of the bus: ``command_latency`` (T, N) wall seconds from the period
    published to each command received (NaN: none arrived in time), ``period_jitter`` (T,) how
    late each period was published against its schedule (real time; 0 in lockstep)."""

    latency: list[np.ndarray] = field(default_factory=list)
    jitter: list[float] = field(default_factory=list)
    deadline_misses: int = 0


class Bus:
    """The world ``world``'s half of the bus (module docstring); ``decide`` is its turn of the
    onboard software, as ``testbed.run.runner.decide``. Use as a context manager: entering
    starts the nodes it launches and waits for all it expects; leaving stops them all."""

    def __init__(self, world: World, settings: Ros2Settings) -> None:
        self.world, self.settings = world, settings
        self.k = 0
        self.stats = TransportStats()
        self._pending_losses: list[int] = []
        """The robots found lost in the period under way."""
        self._tmp: tempfile.TemporaryDirectory | None = None
        self._scheduling = ExitStack()
        self.scheduling = self._scheduling.enter_context(raised_priority(settings.priority))
        """What ``settings.priority`` got (``testbed.transport.scheduling``), taken before DDS
        starts its threads, which inherit it."""
        try:
            self._open(world)
        except BaseException:
            self._scheduling.close()
            raise
        self._schedule = math.nan
        self._t = math.nan
        self.log: list[tuple[float, str, str, object]] | None = [] if settings.record else None
        """With ``record``: every message of the run, (time, ROS topic, ROS type, message)."""

    def _open(self, world: World) -> None:
        """The world's participant, its writers and readers, and its wait set of commands."""
        settings = self.settings
        self._dp = participant(settings.domain)
        self._clock = writer(self._dp, topic("clock"), Clock)
        self._waitset = WaitSet(self._dp)
        self._inputs = [writer(self._dp, team_topic(team), TeamInput) if radio is None else None
                        for team, radio in enumerate(world.radios)]
        """Each team's input writer behind the perfect radio; None behind a radio (each node has
        its own)."""
        self._drifting: dict[int, float] = {}
        """Behind a radio, where the team has no loss logic: each robot lost, from when."""
        self.nodes: list[_Node] = []
        for team, part in enumerate(world.teams):
            for row in range(part.stop - part.start):
                i = part.start + row
                node = _Node(i, team, row,
                             None if world.radios[team] is None else
                             writer(self._dp, robot_topic(i, "team_input"), TeamInput),
                             reader(self._dp, robot_topic(i, "command"), RobotCommand),
                             writer(self._dp, robot_topic(i, "pose"), PoseStamped),
                             writer(self._dp, robot_topic(i, "flow"), Vector3Stamped))
                node.arrived = ReadCondition(node.commands, SampleState.Any)
                self._waitset.attach(node.arrived)
                self.nodes.append(node)

    # -- the nodes' lives -------------------------------------------------------------------

    def __enter__(self) -> Bus:
        try:
            if self.settings.launch is not None:
                self._launch()
            self._wait_for_nodes()
            settle()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _launch(self) -> None:
        self._tmp = tempfile.TemporaryDirectory(prefix="lcs-nodes-")
        env = {**os.environ, "ROS_DOMAIN_ID": str(self.settings.domain)}
        priority = () if self.settings.priority is None else \
            ("--priority", str(self.settings.priority))
        for node in self.nodes:
            node.log = Path(self._tmp.name) / f"robot_{node.robot}.log"
            with open(node.log, "wb") as log:
                node.process = subprocess.Popen(
                    [sys.executable, "-m", "testbed", "node", str(node.robot),
                     *self.settings.launch, "--domain", str(self.settings.domain), *priority],
                    stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, env=env,
                    start_new_session=True, preexec_fn=_die_with_parent)

    def _wait_for_nodes(self) -> None:
        """Until every node reads its inputs and writes its commands; UsageError when one of
        the world's own exits first or ``startup_timeout`` passes."""
        deadline = time.monotonic() + self.settings.startup_timeout
        while True:
            missing = [n.robot for n in self.nodes if not n.commands.get_matched_publications()
                       or len(self._input_writer(n).get_matched_subscriptions())
                       < (1 if n.inputs is not None else n.row + 1)]
            if not missing:
                return
            for node in self.nodes:
                if node.process is not None and node.process.poll() is not None:
                    raise UsageError(f"robot {node.robot}'s node exited before the run "
                                     f"started: {self._last_words(node)}")
            if time.monotonic() > deadline:
                raise UsageError(f"no node answered for robot(s) {missing} within "
                                 f"{self.settings.startup_timeout:g} s; start each with "
                                 "`testbed node ROBOT_ID SCENARIO` (same --set, --seed, "
                                 f"--domain {self.settings.domain})")
            time.sleep(POLL)

    def _input_writer(self, node: _Node):
        return node.inputs if node.inputs is not None else self._inputs[node.team]

    @staticmethod
    def _last_words(node: _Node) -> str:
        code = node.process.poll() if node.process is not None else None
        lines = node.log.read_text(errors="replace").strip().splitlines() if node.log else []
        said = f": {lines[-1]}" if lines else ""
        return f"exit code {code}{said}"

    def close(self) -> None:
        """Tell every node the run has ended, then stop the processes the world started: they
        exit, or are terminated and at last killed; closing twice is harmless."""
        for inputs in {id(w): w for w in map(self._input_writer, self.nodes)}.values():
            inputs.write(TeamInput(stop=True))
        started = [n.process for n in self.nodes if n.process is not None]
        deadline = time.monotonic() + STOP_GRACE
        for process in started:
            try:
                process.wait(max(deadline - time.monotonic(), 0.01))
            except subprocess.TimeoutExpired:
                process.terminate()
        for process in started:
            try:
                process.wait(STOP_GRACE)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        for node in self.nodes:
            node.process = None
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
        unsettle()
        self._scheduling.close()

    # -- one period -------------------------------------------------------------------------

    def decide(self, world: World, sensing: Sensing) -> Decision:
        """The commands of the period ``sensing`` opens, from the nodes over the bus."""
        t, k = sensing.t, self.k
        self._t = t
        self._take_losses(t)
        published = self._publish(sensing)
        got = self._collect(k, published)
        self.k += 1
        return self._decision(t, got)

    def _take_losses(self, t: float) -> None:
        """The robots found lost in the last period are lost from ``t`` on (module docstring)."""
        world = self.world
        for robot in self._pending_losses:
            node = self.nodes[robot]
            if world.radios[node.team] is not None:
                self._drifting.setdefault(robot, t)
                continue
            team = world.strategies[node.team]
            if not isinstance(team, Disabled):
                team = world.strategies[node.team] = Disabled(team, {})
            team.at.setdefault(node.row, t)
        self._pending_losses.clear()

    def _lost(self, team: int, t: float) -> list[int]:
        strategy = self.world.strategies[team]
        if not isinstance(strategy, Disabled):
            return []
        return [row for row, at in strategy.losses() if t >= at]

    def _publish(self, sensing: Sensing) -> float:
        """Publish the period (``/clock``, every robot's pose, flow and team input); the wall
        time it went out."""
        t, k, reading = sensing.t, self.k, sensing.reading
        collect_due()  # in real time before the sleep to the period: no one waits for it yet
        if self.settings.clock == "realtime" and k > 0:
            due = self._schedule + k * self.world.scenario.control_period
            pause = due - time.monotonic()
            if pause > 0:
                time.sleep(pause)
            self.stats.jitter.append(max(time.monotonic() - due, 0.0))
        else:
            self.stats.jitter.append(0.0)
        stamp = ros_time(t)
        self._clock.write(Clock(stamp))
        self._logged(t, "/clock", "rosgraph_msgs/msg/Clock", Clock(stamp))
        self._publish_standard(sensing, stamp)
        published = time.monotonic()
        for team, part in enumerate(self.world.teams):
            heard = sensing.heard[team]
            if heard is None:  # the perfect radio: every robot holds the team's own samples
                views = [(reading.pose[part, :2], sensing.flow[part], reading.stamp[part])]
                writers = [(self._inputs[team], f"/team_{team}/team_input")]
            else:  # what the radio delivered to each robot, [receiver, sender]
                views = [(heard[0][row], heard[1][row], heard[2][row])
                         for row in range(part.stop - part.start)]
                writers = [(self.nodes[i].inputs, f"/robot_{i}/team_input")
                           for i in range(part.start, part.stop)]
            lost = self._lost(team, t)
            for (xy, uv, st), (writer_, name) in zip(views, writers, strict=True):
                msg = team_input(k, t, xy, uv, st, lost)
                writer_.write(msg)
                self._logged(t, name, "lcs_testbed_msgs/msg/TeamInput", msg)
        return published

    def _logged(self, t: float, name: str, kind: str, msg: object) -> None:
        if self.log is not None:
            self.log.append((t, name, kind, msg))

    def _publish_standard(self, sensing: Sensing, stamp: Time) -> None:
        """Every robot's pose (``PoseStamped``, stamped when the fix was taken) and flow sample
        (``Vector3Stamped``), each only while someone listens (a ROS 2 tool, a recorder): the
        nodes read their team input, and a write nobody reads is time lost in lockstep."""
        reading, recording = sensing.reading, self.log is not None
        for node in self.nodes:
            i = node.robot
            if recording or node.pose.get_matched_subscriptions():
                pose = pose_message(float(reading.stamp[i]), reading.pose[i])
                node.pose.write(pose)
                self._logged(sensing.t, f"/robot_{i}/pose", "geometry_msgs/msg/PoseStamped",
                             pose)
            if recording or node.flow.get_matched_subscriptions():
                flow = flow_message(stamp, sensing.flow[i])
                node.flow.write(flow)
                self._logged(sensing.t, f"/robot_{i}/flow", "geometry_msgs/msg/Vector3Stamped",
                             flow)

    def _collect(self, k: int, published: float) -> dict[int, RobotCommand]:
        """Every live node's command for period ``k``: lockstep waits up to ``node_timeout``
        for each, real time until the period ends (a command taken after that is late: its
        deadline is missed, whenever it was sent)."""
        realtime = self.settings.clock == "realtime" and k > 0
        period = self.world.scenario.control_period
        deadline = (self._schedule + (k + 1) * period) if realtime else \
            published + self.settings.node_timeout
        got: dict[int, RobotCommand] = {}
        latency = np.full(len(self.nodes), np.nan)
        waiting = [n for n in self.nodes if n.alive]
        while waiting:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                for node in waiting:
                    self._missed(node, realtime)
                break
            # a wait that ends without a command is the time to look at the node processes
            quiet = self._waitset.wait(duration(seconds=min(remaining, POLL))) == 0
            for node in list(waiting):
                for msg in node.commands.take(N=HISTORY):
                    received = time.monotonic()
                    if msg.period == k and not (realtime and received > deadline) \
                            and node in waiting:
                        got[node.robot] = msg
                        self._logged(self._t, f"/robot_{node.robot}/command",
                                     "lcs_testbed_msgs/msg/RobotCommand", msg)
                        latency[node.robot] = received - published
                        waiting.remove(node)
            for node in list(waiting) if quiet else ():
                if node.process is not None and node.process.poll() is not None:
                    self._lose(node, f"its node exited ({self._last_words(node)})")
                    waiting.remove(node)
        self.stats.latency.append(latency)
        if k == 0:  # the wall clock's schedule starts once every node has answered period 0
            self._schedule = time.monotonic() - period
        for robot, msg in got.items():
            self.nodes[robot].held, self.nodes[robot].missing = msg, False
        return got

    def _lose(self, node: _Node, why: str) -> None:
        node.alive = False
        self._waitset.detach(node.arrived)  # a command it sends late must not wake the world
        self._pending_losses.append(node.robot)
        self.world.simulator.faults.append(Fault(self.world.simulator.t, node.robot,
                                                 "node_lost", why))

    def _missed(self, node: _Node, realtime: bool) -> None:
        """No command from ``node`` by the deadline: lost in lockstep; in real time a
        ``deadline_missed`` fault, and lost once it has been silent for ``node_timeout``."""
        sim = self.world.simulator
        if not realtime:
            self._lose(node, f"no command within {self.settings.node_timeout:g} s")
            return
        self.stats.deadline_misses += 1
        if not node.missing:  # one fault per episode, at its onset (docs/design.md "Faults")
            sim.faults.append(Fault(sim.t, node.robot, "deadline_missed",
                                    "no command within the "
                                    f"{self.world.scenario.control_period:g} s period"))
        node.missing = True
        silent = (self.k - (node.held.period if node.held is not None else -1)) * \
            self.world.scenario.control_period
        if silent >= self.settings.node_timeout:
            self._lose(node, f"no command for {silent:g} s")

    def _decision(self, t: float, got: dict[int, RobotCommand]) -> Decision:
        n = len(self.nodes)
        speed, heading = np.zeros(n), np.zeros(n)
        mode, saturated = np.full(n, int(Mode.HOLD), dtype=np.int8), np.zeros(n, dtype=bool)
        world = self.world
        estimate = np.full((len(world.strategies), 2), np.nan)
        for team, part in enumerate(world.teams):
            heard = [got[i] for i in range(part.start, part.stop) if i in got]
            for row, i in enumerate(range(part.start, part.stop)):
                own = got.get(i) or (self.nodes[i].held if self.settings.clock == "realtime"
                                     else None)
                if own is not None:
                    speed[i], heading[i] = own.speed, own.heading
                    mode[i], saturated[i] = own.mode, own.saturated
                elif heard and world.radios[team] is None:  # a teammate's copy computed it too
                    speed[i], heading[i] = heard[0].team_speed[row], heard[0].team_heading[row]
                    mode[i], saturated[i] = heard[0].team_mode[row], heard[0].team_saturated[row]
            estimator = part.start + world.strategies[team].estimator
            source = got.get(estimator) or (heard[0] if heard else None) or \
                (self.nodes[estimator].held if self.settings.clock == "realtime" else None)
            if source is not None:
                estimate[team] = source.estimate.x, source.estimate.y
            dead = [part.start + row for row in self._lost(team, t)]
            dead += [i for i, at in self._drifting.items() if part.start <= i < part.stop
                     and t >= at]
            for i in dead:
                speed[i], mode[i], saturated[i] = 0.0, Mode.HOLD, False
        return speed, heading, mode, saturated, estimate

    def annotate(self, series: dict, summary: dict) -> None:
        """``command_latency`` (T, N) and ``period_jitter`` (T,) into ``series`` (``run.npz``);
        into ``summary`` the ``transport``: its clock, the latency's and jitter's percentiles
        (wall seconds), the deadlines missed and the nodes lost."""
        latency = np.array(self.stats.latency).reshape(-1, len(self.nodes))
        jitter = np.array(self.stats.jitter)
        series["command_latency"], series["period_jitter"] = latency, jitter
        seen = latency[np.isfinite(latency)]

        def pct(values: np.ndarray, q: float) -> float | None:
            return float(np.percentile(values, q)) if values.size else None

        summary["transport"] = {
            "name": "ros2", "clock": self.settings.clock, "domain": self.settings.domain,
            "latency_p50": pct(seen, 50), "latency_p99": pct(seen, 99),
            "latency_max": pct(seen, 100), "jitter_p99": pct(jitter, 99),
            "jitter_max": pct(jitter, 100), "deadline_misses": self.stats.deadline_misses,
            "nodes_lost": [n.robot for n in self.nodes if not n.alive],
            "scheduling": self.scheduling,
        }
