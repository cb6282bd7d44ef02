"""The PyBullet arena: URDF vs parameters, unicycle motion, current emulation, faults."""

import math

import numpy as np
import pybullet as p
import pytest

from robots.drive.msrv1 import MSRV1
from testbed.arena.assets import PLATE_LINK
from testbed.errors import UsageError
from testbed.sim.faults import EpisodeTracker, FaultLimits, StuckDetector
from testbed.sim.pybullet_sim import PyBulletSimulator
from testbed.sim.settings import ArenaSettings


class Uniform:
    """A steady uniform current (m/s)."""

    def __init__(self, u):
        self.u = np.asarray(u, dtype=float)

    def velocity(self, t, xy):
        return np.broadcast_to(self.u, np.shape(xy)).copy()


class Rotating:
    """A spatially sheared current of ~0.1 m/s whose direction turns in time."""

    def velocity(self, t, xy):
        xy = np.asarray(xy, dtype=float)
        phase = 0.3 * t + 0.5 * (xy[..., 1] - 2.7)
        return 0.1 * np.stack([np.cos(phase), np.sin(phase)], axis=-1)


@pytest.fixture
def make_sim():
    sims = []

    def make(flow=None, n=1, **kw):
        sim = PyBulletSimulator(flow if flow is not None else Uniform([0, 0]), n, **kw)
        sims.append(sim)
        return sim

    yield make
    for sim in sims:
        sim.close()


def _kinds(faults):
    return [(f.robot, f.kind) for f in faults]


def test_urdf_agrees_with_the_parameters(make_sim):
    robot = MSRV1()
    sim = make_sim(robot=robot)
    sim.reset(np.array([[1.0, 1.0, 0.0]]), 0.0)
    cid, body = sim.client, sim.bodies[0]
    joints = {p.getJointInfo(body, j, physicsClientId=cid)[1].decode(): j
              for j in range(p.getNumJoints(body, physicsClientId=cid))}
    links = {p.getJointInfo(body, j, physicsClientId=cid)[12].decode(): j for j in joints.values()}
    left, right = joints["left_wheel_joint"], joints["right_wheel_joint"]
    for j, side in ((left, 1), (right, -1)):
        info = p.getJointInfo(body, j, physicsClientId=cid)
        assert info[2] == p.JOINT_REVOLUTE
        np.testing.assert_allclose(info[13], [0, 1, 0])
        np.testing.assert_allclose(info[14], [0, side * robot.track / 2, 0], atol=1e-12)
        (shape,) = p.getCollisionShapeData(body, j, physicsClientId=cid)
        assert shape[2] == p.GEOM_SPHERE and shape[3][0] == pytest.approx(robot.wheel_radius)
        dyn = p.getDynamicsInfo(body, j, physicsClientId=cid)
        assert dyn[0] == pytest.approx(robot.wheel_mass)
        spin = robot.wheel_mass * robot.wheel_radius**2 / 2 + robot.motor_inertia
        assert dyn[2][1] == pytest.approx(spin)
        assert dyn[1] == pytest.approx(robot.wheel_friction)
    base = p.getDynamicsInfo(body, -1, physicsClientId=cid)
    assert base[0] == pytest.approx(robot.chassis_mass)
    assert base[1] == pytest.approx(robot.skid_friction)
    shapes = p.getCollisionShapeData(body, -1, physicsClientId=cid)
    boxes = [s for s in shapes if s[2] == p.GEOM_BOX]
    spheres = [s for s in shapes if s[2] == p.GEOM_SPHERE]
    np.testing.assert_allclose(
        boxes[0][3], [robot.chassis_length, robot.chassis_width, robot.chassis_height]
    )
    skid_x = sorted(s[5][0] for s in spheres)
    assert skid_x == pytest.approx([-robot.skid_offset, robot.skid_offset])
    plate = links[PLATE_LINK]
    (look,) = [v for v in p.getVisualShapeData(body, physicsClientId=cid) if v[1] == plate]
    np.testing.assert_allclose(look[3], [robot.plate_size, robot.plate_size, robot.plate_thickness])
    top = p.getLinkState(body, plate, physicsClientId=cid)[4][2] + robot.plate_thickness / 2
    # the robot rests level on wheels and skids, its plate at the designed height
    for _ in range(5):
        sim.step_wheels(np.zeros((1, 2)))
    assert top == pytest.approx(robot.plate_top_height, abs=1e-4)
    x, y, z = p.getBasePositionAndOrientation(body, physicsClientId=cid)[0]
    assert z == pytest.approx(robot.axle_height, abs=1e-4)
    assert sim.poses()[0, 2] == pytest.approx(0.0, abs=1e-5)


def test_straight_line_matches_the_unicycle(make_sim):
    sim = make_sim()
    start = np.array([[1.0, 1.0, 0.4]])
    sim.reset(start, 0.0)
    for _ in range(50):
        sim.step_wheels(np.array([[12.0, 12.0]]))
    true, odo = sim.poses()[0], sim.drive.odometry[0]
    travelled = np.linalg.norm(odo[:2] - start[0, :2])
    # 0.24 m/s after a 0.24 s ramp at 50 rad/s^2: about 1.17 m in 5 s
    assert travelled == pytest.approx(0.02 * (12 * 5 - 12**2 / (2 * 50)), rel=0.01)
    assert np.linalg.norm(true[:2] - odo[:2]) < 0.01 * travelled
    assert abs(true[2] - 0.4) < 0.01
    np.testing.assert_allclose(sim.series()["wheel_speed"], [[12.0, 12.0]], rtol=0.01)


def test_circle_of_known_radius(make_sim):
    sim = make_sim()
    sim.reset(np.array([[2.0, 2.0, 0.0]]), 0.0)
    wheels = np.array([[6.0, 12.0]])
    radius = 0.09 / 2 * (12 + 6) / (12 - 6)  # L/2 (wR + wL) / (wR - wL) = 0.135 m
    centre = np.array([2.0, 2.0 + radius])
    path, heading = [], 0.0
    for _ in range(60):
        before = sim.poses()[0, 2]
        sim.step_wheels(wheels)
        heading += np.angle(np.exp(1j * (sim.poses()[0, 2] - before)))
        path.append(sim.poses()[0, :2])
    off = np.linalg.norm(np.array(path) - centre, axis=-1) - radius
    assert np.max(np.abs(off)) < 0.01 * radius
    # about 7.9 rad in 6 s; the heading tracks the odometry within 1%
    assert heading == pytest.approx(sim.drive.odometry[0, 2], rel=0.01)
    assert heading > 7.5


def test_a_passive_robot_drifts_with_the_current(make_sim):
    """V = 0 (the straddlers' U_P): the ground velocity is the emulated current."""
    u = np.array([0.08, 0.06])
    sim = make_sim(Uniform(u), n=2)
    start = np.array([[1.0, 1.0, math.atan2(0.06, 0.08)], [1.0, 3.0, 2.0]])
    sim.reset(start, 0.0)
    for _ in range(100):
        sim.step(np.zeros(2), np.zeros(2), sim.poses())
    end = sim.poses()
    drift = end[:, :2] - start[:, :2]
    # facing the current, the robot moves at u within 1% of the distance
    assert np.linalg.norm(drift[0] - u * 10) < 0.01 * 10 * np.linalg.norm(u)
    # turned away, the NID's point P still moves at u and the axle lags it by
    # l (h(T) - h(0)); the wheels' 50 rad/s^2 ramp delays P by a further ~0.07 s
    l = sim.gains.projection_distance
    lag = l * (np.array([np.cos(end[1, 2]), np.sin(end[1, 2])]) - [np.cos(2.0), np.sin(2.0)])
    assert np.linalg.norm(lag) > 0.03
    assert np.linalg.norm(drift[1] - (u * 10 - lag)) < 0.01
    np.testing.assert_allclose(end[:, 2], math.atan2(0.06, 0.08), atol=1e-3)


def test_holding_station_against_a_current(make_sim):
    """V (cos theta, sin theta) = -u(x_hat) against a turning, sheared ~0.1 m/s current.

    Robot 0 also closes on its station from 5 cm off with P1's k (p - x_hat),
    k = 1/s; robot 1 starts on its station and only cancels the current.
    """
    flow = Rotating()
    sim = make_sim(flow, n=2)
    target = np.array([[2.4, 2.7], [1.0, 4.0]])
    sim.reset(np.array([[2.45, 2.7, 1.5], [1.0, 4.0, 0.0]]), 0.0)
    gain = np.array([[1.0], [0.0]])
    err = []
    for _ in range(200):
        x_hat = sim.poses()
        cmd = gain * (target - x_hat[:, :2]) - flow.velocity(sim.t, x_hat[:, :2])
        speed, heading = np.linalg.norm(cmd, axis=-1), np.arctan2(cmd[:, 1], cmd[:, 0])
        assert np.all(speed > 0.09)
        sim.step(speed, heading, x_hat)
        err.append(np.linalg.norm(sim.poses()[:, :2] - target, axis=-1))
    err = np.array(err)
    assert np.max(err[:, 0]) < 0.06
    # The emulated current follows the robot and time within the period while the command cancels
    # u(x_hat) at its start, as in the kinematic model: in this sheared current the
    # robot holds within 3 cm after 5 s and keeps closing on its station.
    assert np.max(err[50:, 0]) < 0.03
    assert err[-1, 0] < 0.5 * err[50, 0]
    # robot 1 cancels u at each period's start; the current turns within the period
    assert np.max(err[:, 1]) < 0.01
    assert sim.faults == []


def test_driving_into_a_wall_is_recorded_once_and_the_run_goes_on(make_sim):
    sim = make_sim()
    sim.reset(np.array([[4.5, 2.7, 0.0]]), 0.0)
    here = sim.poses
    for _ in range(30):
        sim.step(np.array([0.2]), np.array([0.0]), here())
    kinds = _kinds(sim.faults)
    assert kinds.count((0, "wall_contact")) == 1
    assert kinds.count((0, "stuck")) == 1
    wall = next(f for f in sim.faults if f.kind == "wall_contact")
    assert 1.0 < wall.t < 2.0  # 0.22 m to go at 0.2 m/s
    assert sim.t == pytest.approx(3.0)
    # stopped with its front at the wall (x = 4.8), not through it
    assert sim.poses()[0, 0] == pytest.approx(4.8 - MSRV1().chassis_length / 2, abs=0.005)
    for _ in range(20):  # back off, then hit it again: a second episode
        sim.step(np.array([0.2]), np.array([np.pi]), here())
    for _ in range(30):
        sim.step(np.array([0.2]), np.array([0.0]), here())
    assert _kinds(sim.faults).count((0, "wall_contact")) == 2


def test_robots_that_collide_are_recorded(make_sim):
    sim = make_sim(n=3)
    sim.reset(np.array([[1.0, 1.0, 0.0], [1.5, 1.0, np.pi], [3.0, 3.0, 0.0]]), 0.0)
    for _ in range(20):
        sim.step(np.array([0.15, 0.15, 0.15]), np.array([0.0, np.pi, 0.0]), sim.poses())
    contacts = [f for f in sim.faults if f.kind == "robot_contact"]
    assert sorted(f.robot for f in contacts) == [0, 1]
    assert {f.detail for f in contacts} == {"with robot 1", "with robot 0"}
    assert all(f.robot != 2 for f in sim.faults)


def test_tipped_and_outside_the_arena(make_sim):
    sim = make_sim(n=2)
    sim.reset(np.array([[1.0, 1.0, 0.0], [5.2, 1.0, 0.0]]), 0.0)
    p.resetBasePositionAndOrientation(
        sim.bodies[0], [1.0, 1.0, 0.06], p.getQuaternionFromEuler([math.pi / 2, 0, 0]),
        physicsClientId=sim.client,
    )
    sim.step(np.zeros(2), np.zeros(2), sim.poses())
    sim.step(np.zeros(2), np.zeros(2), sim.poses())
    assert _kinds(sim.faults) == [(0, "tipped"), (1, "left_domain")]


def test_repeats_are_bit_identical_and_clients_are_independent(make_sim):
    poses = np.array([[1.0, 1.0, 0.3], [1.3, 1.2, 2.0], [3.0, 4.0, -1.0]])
    a, b = make_sim(Rotating(), 3), make_sim(Rotating(), 3)
    a.reset(poses, 0.0)
    b.reset(poses, 0.0)
    speed, heading = np.array([0.1, 0.2, 0.05]), np.array([0.5, -2.0, 1.0])
    trail = []
    for _ in range(30):  # interleaved: each client steps only its own world
        a.step(speed, heading, a.poses())
        b.step(speed, heading, b.poses())
        np.testing.assert_array_equal(a.poses(), b.poses())
        trail.append(a.poses())
    a.reset(poses, 0.0)  # reset rebuilds the world: the same run again
    for k in range(30):
        a.step(speed, heading, a.poses())
        np.testing.assert_array_equal(a.poses(), trail[k])
    assert not np.array_equal(trail[0], trail[-1])


def test_rates_and_display_are_checked_up_front(monkeypatch):
    with pytest.raises(ValueError, match="control_period = 0.105 s must be a whole number"):
        PyBulletSimulator(Uniform([0, 0]), 1, control_period=0.105)
    with pytest.raises(ValueError, match="drive_rate = 70.0 Hz must divide"):
        PyBulletSimulator(Uniform([0, 0]), 1, ArenaSettings(drive_rate=70.0))
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(UsageError, match="display"):
        PyBulletSimulator(Uniform([0, 0]), 1, ArenaSettings(gui=True))


def test_episode_tracker_records_onsets_only():
    ep = EpisodeTracker(2)
    seq = [[True, False], [True, False], [False, True], [True, True]]
    onsets = [ep.observe(0.1 * k, "wall_contact", c, lambda i: f"r{i}") for k, c in enumerate(seq)]
    assert [[f.robot for f in o] for o in onsets] == [[0], [], [1], [0]]
    assert onsets[3][0].t == pytest.approx(0.3)
    assert onsets[0][0].detail == "r0"


def test_stuck_detector_needs_a_sustained_stall():
    det = StuckDetector(2, FaultLimits(stuck_time=0.3))
    commanded, moved = np.array([0.2, 0.2]), np.array([0.01, 0.15])
    assert [det.update(commanded, moved, 0.1)[0] for _ in range(3)] == [False, False, True]
    assert not det.update(commanded, moved, 0.1)[1]
    det.update(np.array([0.0, 0.0]), np.zeros(2), 0.1)  # told to stand still: not stuck
    assert not det.update(commanded, moved, 0.1)[0]
