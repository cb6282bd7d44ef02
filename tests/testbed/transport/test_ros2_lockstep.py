"""Runs over ROS 2 (DDS, one node process per robot) in lockstep: the in-process run bit for
bit, a killed node a robot lost as ``start.disable`` loses one, and no process left behind
(docs/hardware.md)."""

import os
import signal

import numpy as np
import psutil
import pytest

from testbed.run.rundir import summarize
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario
from testbed.transport.bag import score_bag, write_bag
from testbed.transport.bus import Bus
from testbed.transport.settings import Ros2Settings

ROS2_TYPES = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/robot_0/pose": "geometry_msgs/msg/PoseStamped",
    "/robot_0/truth": "geometry_msgs/msg/PoseStamped",
    "/robot_0/flow": "geometry_msgs/msg/Vector3Stamped",
    "/robot_0/command": "lcs_testbed_msgs/msg/RobotCommand",
    "/team_0/team_input": "lcs_testbed_msgs/msg/TeamInput",
    "/team_0/estimate": "visualization_msgs/msg/Marker",
    "/truth/boundary": "visualization_msgs/msg/Marker",
    "/faults": "lcs_testbed_msgs/msg/Fault",
}
"""The bag's topics and their ROS 2 types (docs/hardware.md "The bag")."""


def _domain() -> int:
    """A DDS domain of this test process alone, so that parallel runs on the machine never
    hear each other."""
    return 100 + os.getpid() % 120


@pytest.fixture(autouse=True)
def _no_process_left():
    """Every test starts and stops its own node processes: none it started is left when it
    ends (a process an earlier test of the session left is not this test's)."""
    before = {p.pid for p in psutil.Process().children(recursive=True)}
    yield
    children = [p for p in psutil.Process().children(recursive=True) if p.pid not in before]
    assert not [p for p in children if p.is_running() and p.status() != psutil.STATUS_ZOMBIE], \
        children


def _in_process(name, overrides):
    with build_world(load_scenario(name, overrides)) as world:
        return run_world(world)


def _over_bus(name, overrides, after_period=None, bag=None, **settings):
    """The run over the bus; ``after_period(bus, k)`` is called after period k's decision; with
    ``bag`` the run's summary is ``summarize``'s and its messages are written there."""
    scn = load_scenario(name, overrides)
    launch = (name, *(f"--set={o}" for o in overrides))
    with build_world(scn) as world:
        with Bus(world, Ros2Settings(domain=_domain(), launch=launch, record=bag is not None,
                                     **settings)) as bus:
            def decide(world, sensing):
                decision = bus.decide(world, sensing)
                if after_period is not None:
                    after_period(bus, bus.k - 1)
                return decision

            record = run_world(world, False, decide)
        series = dict(record.series)
        summary = summarize(world, record) if bag is not None else {}
        bus.annotate(series, summary)
        if bag is not None:
            write_bag(bag, world, record, bus.log)
        return record, series, summary, world.disabled_at


def _assert_same_arrays(bus, local):
    assert set(local.series) <= set(bus.series)
    for key, value in local.series.items():
        assert np.array_equal(bus.series[key], value, equal_nan=True), key
    assert [f.as_dict() for f in bus.faults] == [f.as_dict() for f in local.faults]
    assert bus.status == local.status


@pytest.mark.parametrize("name, overrides", [
    ("star", ["duration=4"]),
    ("star", ["duration=4", "radio.latency=0.3", "radio.drop=0.3", "radio.hold_after=0.5"]),
    ("arena-star", ["duration=2"]),
], ids=["kinematic", "kinematic-lossy-radio", "pybullet"])
def test_a_lockstep_run_over_the_bus_is_the_in_process_run_bit_for_bit(name, overrides):
    local = _in_process(name, overrides)
    bus, series, summary, _ = _over_bus(name, overrides)
    _assert_same_arrays(bus, local)
    latency = series["command_latency"]
    assert latency.shape == bus.series["command"].shape[:2]
    assert np.isfinite(latency).all() and (latency > 0).all()
    assert summary["transport"]["clock"] == "lockstep"
    assert summary["transport"]["nodes_lost"] == []
    if "radio.drop=0.3" in overrides:  # each robot stepped on what the radio delivered to it
        assert (bus.series["mode"] == 3).any()


def test_a_node_killed_mid_run_is_a_robot_lost_as_start_disable_loses_one(tmp_path):
    """Robot 0's node is killed with SIGKILL at period 10: the world records ``node_lost``, its
    team re-forms from the next period on, and the run is, array for array, the in-process run
    that disables robot 0 at that time. Its bag (run.mcap: ROS 2 schemas read with the mcap
    library, one message per period and robot) scores as the run: ``score_bag`` gives its
    straddle fraction and C error, the loss included."""
    from mcap.reader import make_reader

    overrides = ["duration=3", "strategy.robots=5"]
    bag = tmp_path / "run.mcap"

    def kill(bus, k):
        if k == 10:
            os.kill(bus.nodes[0].process.pid, signal.SIGKILL)

    bus, series, summary, disabled_at = _over_bus("star", overrides, kill, bag=bag)
    lost = [f for f in bus.faults if f.kind == "node_lost"]
    assert [f.robot for f in lost] == [0]
    assert "exited" in lost[0].detail
    assert summary["transport"]["nodes_lost"] == [0]
    t_lost = float(disabled_at[0])
    assert np.isfinite(t_lost) and np.isinf(disabled_at[1:]).all()
    assert t_lost == bus.series["t"][np.searchsorted(bus.series["t"], lost[0].t) + 1]
    local = _in_process("star", [*overrides, f"start.disable=[[0, {t_lost!r}]]"])
    for key, value in local.series.items():
        assert np.array_equal(bus.series[key], value, equal_nan=True), key
    after = bus.series["t"] >= t_lost
    assert (bus.series["mode"][after, 0] == 3).all() and (bus.series["command"][after, 0, 0]
                                                           == 0).all()
    assert np.isnan(series["command_latency"][after, 0]).all()

    with open(bag, "rb") as fh:
        found = make_reader(fh).get_summary()
    types = {c.topic: found.schemas[c.schema_id].name for c in found.channels.values()}
    counts = {found.channels[c].topic: n
              for c, n in found.statistics.channel_message_counts.items()}
    assert all(found.schemas[c.schema_id].encoding == "ros2msg" and c.message_encoding == "cdr"
               for c in found.channels.values())
    assert {topic: types.get(topic) for topic in ROS2_TYPES} == ROS2_TYPES
    periods = len(bus.series["t"])
    assert counts["/clock"] == counts["/team_0/team_input"] == counts["/robot_0/truth"] \
        == periods
    assert counts["/robot_0/command"] < periods == counts["/robot_1/command"]
    scored = score_bag(bag, load_scenario("star", overrides), tmp_path / "scored")
    for key in ("straddle_fraction", "c_error_mean", "c_error_p95", "first_straddle_loss_t"):
        assert scored["metrics"][key] == summary["metrics"][key], key
    assert [f["kind"] for f in scored["faults"]] == [f["kind"] for f in summary["faults"]]
    assert (tmp_path / "scored" / "summary.json").exists()


def test_behind_a_lossy_radio_a_killed_node_drifts_and_the_run_goes_on():
    """Behind an imperfect radio the team has no loss logic: robot 2's node killed at period 5
    is a ``node_lost`` fault, the robot drifts (zero speed, hold) from the next period on, no
    robot is disabled, and the run goes to its end."""
    overrides = ["duration=2", "radio.latency=0.2", "radio.drop=0.2"]

    def kill(bus, k):
        if k == 5:
            os.kill(bus.nodes[2].process.pid, signal.SIGKILL)

    bus, _, summary, disabled_at = _over_bus("star", overrides, kill)
    lost = [f for f in bus.faults if f.kind == "node_lost"]
    assert [f.robot for f in lost] == [2] and summary["transport"]["nodes_lost"] == [2]
    assert np.isinf(disabled_at).all()
    assert bus.status == "completed" and len(bus.series["t"]) == 20
    k = int(np.searchsorted(bus.series["t"], lost[0].t)) + 1
    assert (bus.series["command"][k:, 2, 0] == 0).all() and (bus.series["mode"][k:, 2] == 3).all()
    assert (bus.series["command"][k:, :2, 0] > 0).any()


def test_the_realtime_clock_records_latency_jitter_and_a_missed_deadline():
    """The wall clock drives: robot 2's node is frozen (SIGSTOP) from period 5 to period 12, so
    its deadlines pass: one ``deadline_missed`` fault at the onset, every miss counted, its
    latency NaN there, and it is not lost (frozen for less than ``node_timeout``)."""
    import time

    def freeze(bus, k):
        if k == 5:
            os.kill(bus.nodes[2].process.pid, signal.SIGSTOP)
        if k == 12:
            os.kill(bus.nodes[2].process.pid, signal.SIGCONT)

    started = time.monotonic()
    record, series, summary, _ = _over_bus("star", ["duration=3"], freeze, clock="realtime")
    assert time.monotonic() - started >= 3.0
    missed = [f for f in record.faults if f.kind == "deadline_missed"]
    assert [f.robot for f in missed] == [2]
    assert missed[0].t == pytest.approx(0.6)
    transport = summary["transport"]
    assert transport["clock"] == "realtime" and transport["nodes_lost"] == []
    assert transport["deadline_misses"] >= 6
    latency = series["command_latency"]
    assert np.isnan(latency[6:12, 2]).all()
    assert np.isfinite(latency[:, :2]).all() and np.isfinite(latency[-5:, 2]).all()
    # a command is taken for its period only before the period's deadline, so after period 0
    # (the handshake, which waits for every node however long it starts) each latency recorded
    # is under the control period, however loaded the machine
    later = latency[1:]
    assert (later[np.isfinite(later)] < 0.1).all()
    assert series["period_jitter"].shape == (30,) and (series["period_jitter"] >= 0).all()


def test_the_bag_of_a_camera_run_holds_each_cameras_frames(tmp_path):
    """Where the localizer renders frames, the bag holds each camera's, every period, as
    ``sensor_msgs/msg/CompressedImage``: JPEG images of the camera's resolution."""
    import cv2
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = tmp_path / "run.mcap"
    record, _, _, _ = _over_bus("arena-star-planar", ["duration=0.3"], bag=bag)
    frames = {}
    with open(bag, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, channel, _, msg in reader.iter_decoded_messages():
            if schema.name == "sensor_msgs/msg/CompressedImage":
                assert msg.format == "jpeg"
                image = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_COLOR)
                frames.setdefault(channel.topic, []).append(image.shape)
    assert sorted(frames) == [f"/cameras/cam{i}/image/compressed" for i in range(4)]
    assert all(shapes == [(480, 640, 3)] * len(record.series["t"]) for shapes in frames.values())


def test_a_world_whose_nodes_never_come_says_which_and_how_to_start_them():
    from testbed.errors import UsageError

    with build_world(load_scenario("star", ["duration=1"])) as world:
        with pytest.raises(UsageError, match=r"robot\(s\) \[0, 1, 2\] within 0.5 s.*testbed "
                                             r"node ROBOT_ID SCENARIO"):
            with Bus(world, Ros2Settings(domain=_domain(), startup_timeout=0.5)):
                pass


def test_a_period_whose_every_deadline_passes_keeps_the_teams_last_estimate(tmp_path):
    """Real time: every node frozen from period 5 to period 8, so no command of those periods
    arrives in time; each robot holds its last command and the team its last estimate, and
    the run is scored (a NaN estimate there stopped ``summarize``)."""

    def freeze(bus, k):
        for node in bus.nodes if k in (5, 8) else ():
            os.kill(node.process.pid, signal.SIGSTOP if k == 5 else signal.SIGCONT)

    record, _, summary, _ = _over_bus("star", ["duration=2"], freeze, bag=tmp_path / "run.mcap",
                                      clock="realtime")
    assert summary["transport"]["deadline_misses"] >= 6
    assert np.isfinite(record.series["estimate_xy"]).all()
    assert summary["metrics"]["c_error_mean"] is not None
