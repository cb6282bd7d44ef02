"""The lab-side nodes over real DDS, each in its own process: the camera network's localizer
from footage (``testbed localize --publish``), the base station (``testbed base-station``) and
the unchanged robot nodes (docs/hardware.md "Running against real robots")."""

import json
import os
import subprocess
import sys
import time

import numpy as np
import psutil
import pytest

from testbed.cameras.calibration_file import FORMAT, camera_entry
from testbed.cameras.layout import camera_setup
from testbed.errors import placed
from testbed.sensors.probe import FlowProbe
from testbed.settings.scenario import build_flow, load_scenario
from testbed.transport.dds import HISTORY, participant, reader, writer
from testbed.transport.messages import (
    PoseStamped,
    RobotCommand,
    TeamInput,
    Vector3Stamped,
    pose_message,
    robot_topic,
    team_topic,
    yaw_of,
)
from testbed.transport.node import observation, onboard_robot
from tests.cli_checks import cli, one_line

SCENARIO, DURATION = "arena-star-planar", 1.5
SET = ["--set", f"duration={DURATION}"]
ROBOTS = 3


def _domain(offset: int) -> int:
    """A DDS domain of this test process alone (tests/testbed/transport/test_ros2_cli.py uses
    100 + (pid + 7) % 120 and the lockstep tests 100 + pid % 120)."""
    return 100 + (os.getpid() + 40 + offset) % 120


@pytest.fixture(autouse=True)
def _no_process_left():
    """Every test stops the processes it started: none is left when it ends."""
    before = {p.pid for p in psutil.Process().children(recursive=True)}
    yield
    children = [p for p in psutil.Process().children(recursive=True) if p.pid not in before]
    assert not [p for p in children if p.is_running() and p.status() != psutil.STATUS_ZOMBIE], \
        children


@pytest.fixture(scope="module")
def footage(tmp_path_factory):
    """A 1.5 s run's footage, a calibration of its true cameras, and what ``testbed localize``
    finds in it (poses.npz)."""
    root = tmp_path_factory.mktemp("lab")
    run, poses = root / "run", root / "poses"
    from testbed.cli import main

    assert main(["run", SCENARIO, *SET, "--footage", "--out", str(run), "--quiet",
                 "--no-report"]) == 0
    scn = load_scenario(SCENARIO, [])
    with placed(scn.origin):
        setup = camera_setup(scn.cameras)
    calibration = root / "calibration.json"
    calibration.write_text(json.dumps({"format": FORMAT, "cameras": [
        camera_entry(c, 0.0, 0) for c in setup.true_cameras]}))
    assert main(["localize", str(run), "--calibration", str(calibration), "--out", str(poses),
                 "--quiet"]) == 0
    with np.load(poses / "poses.npz") as data:
        found = {key: data[key] for key in data.files}
    return run, calibration, found


class Processes:
    """Processes of ``testbed`` started by a test, each in its own session; ``stop`` ends every
    one still running (terminated, then killed)."""

    def __init__(self, tmp_path):
        self.tmp, self.started = tmp_path, []
        self.env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}

    def start(self, name: str, *argv) -> subprocess.Popen:
        log = open(self.tmp / f"{name}.log", "w")  # noqa: SIM115 - closed with the process
        process = subprocess.Popen([sys.executable, "-m", "testbed", *map(str, argv)],
                                   stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                   env=self.env, start_new_session=True)
        self.started.append((name, process, log))
        return process

    def log(self, name: str) -> str:
        return (self.tmp / f"{name}.log").read_text()

    def wait(self, timeout: float) -> dict[str, int]:
        deadline = time.monotonic() + timeout
        for _, process, _ in self.started:
            process.wait(max(deadline - time.monotonic(), 0.1))
        return {name: process.returncode for name, process, _ in self.started}

    def stop(self) -> None:
        for _, process, log in self.started:
            if process.poll() is None:
                process.terminate()
                try:
                    process.wait(3)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()
            log.close()


@pytest.fixture
def processes(tmp_path):
    started = Processes(tmp_path)
    yield started
    started.stop()


def _taken(r) -> list:
    return [m for m in r.take(N=HISTORY) if hasattr(m, "header") or hasattr(m, "stop")]


def _probe(name: str, overrides: list[str]) -> FlowProbe:
    """The world's flow probe of the scenario (no measurement noise): the current it measures
    at a point and time is the one the base station must send."""
    scn = load_scenario(name, overrides)
    return FlowProbe(build_flow(scn), 0.0, scn.control_period, np.random.default_rng(0))


def _until(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, what
        time.sleep(0.05)


def _assert_poses_are_localizes(poses: dict[int, list], found: dict) -> None:
    """Every robot's poses received are ``testbed localize``'s fixes of the frames that saw it,
    stamped at the frame's time, frame ``arena``."""
    for i in range(ROBOTS):
        fresh = found["fresh"][:, i]
        got = poses[i]
        assert len(got) == fresh.sum() > 0
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in got]
        np.testing.assert_allclose(stamps, found["t"][fresh], rtol=0, atol=1e-9)
        assert {m.header.frame_id for m in got} == {"arena"}
        xy = np.array([[m.pose.position.x, m.pose.position.y] for m in got])
        assert np.array_equal(xy, found["xy"][fresh, i])
        np.testing.assert_allclose([yaw_of(m.pose) for m in got], found["heading"][fresh, i],
                                   rtol=0, atol=1e-12)


def test_footage_through_the_base_station_drives_the_unchanged_nodes(footage, processes):
    """The footage published at its pace, the base station and three ``testbed node``s: the
    poses on the bus are ``localize``'s, each team input carries the newest of them with the
    flow evaluated there, the flow topics say the same, and each node answers every period
    with the command its own copy of the team computes on that input; every process exits 0."""
    run, calibration, found = footage
    domain = _domain(0)
    dp = participant(domain)
    poses = [reader(dp, robot_topic(i, "pose"), PoseStamped) for i in range(ROBOTS)]
    flows = [reader(dp, robot_topic(i, "flow"), Vector3Stamped) for i in range(ROBOTS)]
    commands = [reader(dp, robot_topic(i, "command"), RobotCommand) for i in range(ROBOTS)]
    inputs = reader(dp, team_topic(0), TeamInput)
    for i in range(ROBOTS):
        processes.start(f"node{i}", "node", i, SCENARIO, *SET, "--domain", domain)
    processes.start("station", "base-station", SCENARIO, *SET, "--domain", domain)
    _until(lambda: all(r.get_matched_publications() for r in commands + flows), 120,
           "the nodes and the base station came up")
    processes.start("camera", "localize", run, "--calibration", calibration, "--publish",
                    "--domain", domain, "--quiet")
    codes = processes.wait(120)
    assert codes == {"node0": 0, "node1": 0, "node2": 0, "station": 0, "camera": 0}, \
        {name: processes.log(name) for name in codes}
    assert f"published {found['fresh'].sum()} poses of {len(found['t'])} frames" in \
        processes.log("camera")
    assert "robots lost none" in processes.log("station")

    received = {i: _taken(poses[i]) for i in range(ROBOTS)}
    _assert_poses_are_localizes(received, found)
    flow = _probe(SCENARIO, SET[1:])
    for i in range(ROBOTS):  # the current at each pose the station had, at the pose's time
        pose_at = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in received[i]}
        got = _taken(flows[i])
        assert len(got) >= len(received[i]) - 2  # the first frames may go before it is matched
        for sample in got:
            pose = pose_at[sample.header.stamp.sec, sample.header.stamp.nanosec]
            t = pose.header.stamp.sec + 1e-9 * pose.header.stamp.nanosec
            uv = flow.measure(t, np.array([[pose.pose.position.x, pose.pose.position.y]]))[0]
            assert (sample.vector.x, sample.vector.y) == (uv[0], uv[1])

    team = _taken(inputs)
    assert team[-1].stop and not any(m.stop for m in team[:-1])
    team = team[:-1]
    assert [m.period for m in team] == list(range(len(team))) and len(team) >= 8
    np.testing.assert_allclose(np.diff([m.t for m in team]), 0.1, atol=1e-12)
    frame_of = {round(t, 6): k for k, t in enumerate(found["t"])}
    for m in team:
        assert m.robot == [0, 1, 2] and m.lost == []
        for row in range(ROBOTS):
            k = frame_of[round(m.stamp[row], 6)]  # a frame's fix, the newest by the period's time
            assert m.stamp[row] <= m.t + 1e-9 and found["t"][k] == pytest.approx(m.stamp[row])
            assert (m.x[row], m.y[row]) == tuple(found["xy"][k, row])
            uv = flow.measure(m.stamp[row], np.array([[m.x[row], m.y[row]]]))[0]
            assert (m.u[row], m.v[row]) == (uv[0], uv[1])

    scn = load_scenario(SCENARIO, SET[1:])
    answered = []
    for i in range(ROBOTS):  # each node's command, its copy of the team stepped on each input
        got = _taken(commands[i])
        assert [c.period for c in got] == [m.period for m in team]
        onboard = onboard_robot(scn, i)
        for c, m in zip(got, team, strict=True):
            cmd = onboard.step(observation(m), list(m.lost))
            assert (c.robot, c.speed, c.heading, c.mode) == (
                i, cmd.speed[i], cmd.heading[i], cmd.mode[i])
        answered += got
    assert any(c.speed > 0 and c.mode == 2 for c in answered)  # the tracker moves


def test_in_lockstep_the_publisher_goes_as_fast_as_its_readers_and_writes_what_localize_does(
        footage, processes, tmp_path):
    """``--clock lockstep`` with ``--out``: every frame's fixes reach the reader (one per robot,
    none lost), they are ``localize``'s, and poses.npz is ``localize``'s bit for bit."""
    run, calibration, found = footage
    domain = _domain(1)
    dp = participant(domain)
    poses = [reader(dp, robot_topic(i, "pose"), PoseStamped) for i in range(ROBOTS)]
    camera = processes.start("camera", "localize", run, "--calibration", calibration,
                             "--publish", "--clock", "lockstep", "--domain", domain, "--out",
                             tmp_path / "published", "--quiet")
    assert camera.wait(120) == 0, processes.log("camera")
    _assert_poses_are_localizes({i: _taken(poses[i]) for i in range(ROBOTS)}, found)
    with np.load(tmp_path / "published" / "poses.npz") as data:
        for key, value in found.items():
            assert np.array_equal(data[key], value, equal_nan=True), key
    assert "clock lockstep" in processes.log("camera")
    summary = json.loads((tmp_path / "published" / "summary.json").read_text())
    assert summary["published"] == "lockstep", "its speed includes the wait for readers"


def test_a_robot_without_poses_is_announced_lost_and_its_last_sample_kept(processes):
    """The test is the camera network: robot 2's poses stop after the first, so once it has had
    none for ``--lost-after`` (1 s) every team input lists it lost, and keeps its last
    sample; robots 0 and 1 stay fresh."""
    domain = _domain(2)
    dp = participant(domain)
    out = [writer(dp, robot_topic(i, "pose"), PoseStamped) for i in range(ROBOTS)]
    listeners = [reader(dp, team_topic(0), TeamInput) for _ in range(ROBOTS)]
    station = processes.start("station", "base-station", "star", "--set", "duration=3",
                              "--domain", domain, "--lost-after", 1.0, "--epoch", "first")
    _until(lambda: all(w.get_matched_subscriptions() for w in out), 120, "the station came up")
    start, t0 = time.monotonic(), 1000.0  # a localizer whose clock is not the run's: --epoch
    k = 0
    while station.poll() is None and time.monotonic() - start < 60:
        for i in range(ROBOTS if k == 0 else 2):
            out[i].write(pose_message(t0 + 0.05 * k, [3.0 + 0.01 * k, 2.0 + i, 0.0]))
        k += 1
        time.sleep(0.05)
    assert station.wait(10) == 0, processes.log("station")
    team = [m for m in _taken(listeners[0]) if not m.stop]
    assert len(team) >= 20
    flow = _probe("star", ["duration=3"])
    lost = [m.lost for m in team]
    assert [2] in lost and lost == sorted(lost, key=len)  # once lost, lost
    assert lost[0] == []  # period 0 goes out once every robot has a pose
    for m in team:
        assert m.stamp[2] == 0.0 and (m.x[2], m.y[2]) == (3.0, 4.0)
        for row in range(ROBOTS):
            uv = flow.measure(m.stamp[row], np.array([[m.x[row], m.y[row]]]))[0]
            assert (m.u[row], m.v[row]) == (uv[0], uv[1])
    # the robots still seen are fresh (a period may fall between the two poses of one step)
    assert team[-1].stamp[0] > 0.5 and abs(team[-1].stamp[1] - team[-1].stamp[0]) <= 0.05 + 1e-9
    log = processes.log("station")
    assert "robot 2 lost" in log and "robots lost [2]" in log


def test_bad_lab_node_inputs_are_one_line_and_exit_2(footage, tmp_path, capsys):
    run, calibration, _ = footage
    code, err = cli(["localize", run, "--calibration", calibration, "--clock", "lockstep",
                     "--out", tmp_path / "x"], capsys)
    assert code == 2
    one_line(err, "--clock", "--publish")
    code, err = cli(["localize", run, "--calibration", calibration], capsys)
    assert code == 2
    one_line(err, "--out", "--publish")
    code, err = cli(["localize", run, "--calibration", calibration, "--publish", "--domain",
                     "999"], capsys)
    assert code == 2
    one_line(err, "0 ... 232")
    code, err = cli(["base-station", "star", "--set", "radio.drop=0.2"], capsys)
    assert code == 2
    one_line(err, "perfect radio")
    code, err = cli(["base-station", "star", "--lost-after", "0"], capsys)
    assert code == 2
    one_line(err, "--lost-after", "> 0")
    code, err = cli(["base-station", "star", "--epoch", "yesterday"], capsys)
    assert code == 2
    one_line(err, "--epoch", "first")
    code, err = cli(["driver", "7", "star"], capsys)
    assert code == 2
    one_line(err, "robot 7", "0 ... 2")
    code, err = cli(["driver", "0", "star", "--rate", "0"], capsys)
    assert code == 2
    one_line(err, "--rate", "> 0 Hz")
    for timeout in ("nan", "0"):
        code, err = cli(["driver", "0", "star", "--idle-timeout", timeout], capsys)
        assert code == 2
        one_line(err, "--idle-timeout", "> 0 s")
    assert not (tmp_path / "x").exists()


def test_the_driver_turns_command_and_current_into_the_onboard_drives_wheel_speeds(processes):
    """The test is the base station and robot 1's node: given a fix, a current and a command,
    the driver's first wheel speeds are the onboard drive's (``DiffDrive``) for w = V h + u at
    that fix, bit for bit; it drives at its rate while the command holds; once commands stop
    for ``--idle-timeout`` it stops the wheels and exits 0."""
    from robots.drive.diff_drive import DiffDrive, ground_velocity
    from robots.drive.msrv1 import MSRV1
    from testbed.transport.messages import (
        WHEELS,
        JointState,
        RobotCommand,
        flow_message,
        ros_time,
    )

    domain, rate = _domain(3), 50.0
    dp = participant(domain)
    pose_out = writer(dp, robot_topic(1, "pose"), PoseStamped)
    flow_out = writer(dp, robot_topic(1, "flow"), Vector3Stamped)
    command_out = writer(dp, robot_topic(1, "command"), RobotCommand)
    wheels_in = reader(dp, robot_topic(1, "wheel_speeds"), JointState)
    driver = processes.start("driver", "driver", 1, "arena-star", "--domain", domain, "--rate",
                             rate, "--idle-timeout", 0.5)
    _until(lambda: all(w.get_matched_subscriptions() for w in (pose_out, flow_out, command_out))
           and wheels_in.get_matched_publications(), 120, "the driver came up")
    fix, uv = [4.0, 2.5, 0.3], (0.02, -0.01)
    pose_out.write(pose_message(1.2, fix))
    flow_out.write(flow_message(ros_time(1.2), uv))
    time.sleep(0.3)
    assert not _taken(wheels_in)  # no command yet: no wheel speeds
    command_out.write(RobotCommand(pose_message(1.25, fix).header, 12, 1, 0.2, 1.0))
    got, start, again = [], time.monotonic(), True
    while driver.poll() is None and time.monotonic() - start < 30:  # more than 64 messages
        time.sleep(0.1)
        got += _taken(wheels_in)
        if again and time.monotonic() - start > 0.5:
            command_out.write(RobotCommand(pose_message(1.35, fix).header, 13, 1, 0.2, 1.0))
            again = False
    assert driver.wait(30) == 0, processes.log("driver")
    got += _taken(wheels_in)
    assert len(got) >= 10 and {tuple(m.name) for m in got} == {tuple(WHEELS)}
    drive = DiffDrive(MSRV1())
    drive.reset(np.array([fix]))
    drive.set_ground_velocity(1.25, ground_velocity(np.array([0.2]), np.array([1.0]),
                                                    np.array([uv])))
    first = drive.update(1.0 / rate)[0]
    assert got[0].velocity == [first[0], first[1]] and got[0].header.stamp == ros_time(1.25)
    assert all(m.velocity != [0.0, 0.0] for m in got[:-1]) and got[-1].velocity == [0.0, 0.0]
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in got]
    assert stamps[1] > stamps[0] == 1.25  # the drive's time goes on between commands
    assert "wheels stopped" in processes.log("driver") and "ms CPU each" in processes.log("driver")
