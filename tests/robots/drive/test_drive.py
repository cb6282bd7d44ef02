"""The onboard drive: exact conversions, saturation, ramps and the NID heading controller."""

import dataclasses
import math

import numpy as np
import pytest

from robots.drive.diff_drive import (
    DiffDrive,
    DriveGains,
    ground_velocity,
    integrate_unicycle,
    limit_wheel_accel,
    saturate_wheels,
    unicycle_from_velocity,
    unicycle_from_wheels,
    wheels_from_unicycle,
)
from robots.drive.msrv1 import MSRV1

R, L = 0.02, 0.09


def test_wheels_from_unicycle_closed_form():
    np.testing.assert_allclose(wheels_from_unicycle(0.1, 0.0, R, L), [5.0, 5.0])
    # turning in place at 1 rad/s moves each rim at L/2 = 0.045 m/s
    np.testing.assert_allclose(wheels_from_unicycle(0.0, 1.0, R, L), [-2.25, 2.25])
    v, omega = unicycle_from_wheels(6.0, 12.0, R, L)
    assert v == pytest.approx(0.18)
    assert omega == pytest.approx(0.02 * 6 / 0.09)


def test_round_trips_are_exact():
    rng = np.random.default_rng(1)
    for left, right in rng.uniform(-15, 15, (50, 2)).tolist():
        v, omega = unicycle_from_wheels(left, right, R, L)
        np.testing.assert_allclose(wheels_from_unicycle(v, omega, R, L), [left, right], rtol=0,
                                   atol=1e-12)
    for v, omega in zip(rng.uniform(-0.3, 0.3, 50).tolist(), rng.uniform(-5, 5, 50).tolist(),
                        strict=True):
        v2, omega2 = unicycle_from_wheels(*wheels_from_unicycle(v, omega, R, L), R, L)
        assert v2 == pytest.approx(v, rel=0, abs=1e-15)
        assert omega2 == pytest.approx(omega, rel=0, abs=1e-13)


def test_saturation_keeps_curvature_and_bounds_the_wheels():
    wheels = np.array([[30.0, 10.0], [-4.0, 20.0], [3.0, 4.0], [0.0, 0.0]])
    out = np.array([saturate_wheels(left, right, 15.0) for left, right in wheels])
    np.testing.assert_allclose(np.max(np.abs(out[:2]), axis=-1), 15.0)
    np.testing.assert_array_equal(out[2:], wheels[2:])
    v0, w0 = unicycle_from_wheels(wheels[:2, 0], wheels[:2, 1], R, L)
    v1, w1 = unicycle_from_wheels(out[:2, 0], out[:2, 1], R, L)
    np.testing.assert_allclose(w1 / v1, w0 / v0, rtol=1e-14)
    # clipping each wheel instead would have changed the curvature: check it would
    clipped = np.clip(wheels[:2], -15, 15)
    vc, wc = unicycle_from_wheels(clipped[:, 0], clipped[:, 1], R, L)
    assert not np.allclose(wc / vc, w0 / v0)


def test_acceleration_limit_ramps_at_the_limit_and_then_holds():
    target = (10.0, 5.0)
    current = (0.0, 0.0)
    steps = 0
    while current != target:
        nxt = limit_wheel_accel(target, current, 50.0, 0.01)
        assert max(abs(nxt[0] - current[0]), abs(nxt[1] - current[1])) <= 0.5 + 1e-12
        # from rest every intermediate command has the target's curvature
        assert nxt[0] == pytest.approx(2 * nxt[1])
        current, steps = nxt, steps + 1
    assert steps == 20  # 10 rad/s at 50 rad/s^2 takes 0.2 s
    assert limit_wheel_accel(target, target, 50.0, 0.01) == target


def test_integrate_unicycle_is_exact():
    pose = (1.0, 2.0, 0.3)
    # a full circle of radius v / omega returns to the start
    np.testing.assert_allclose(
        integrate_unicycle(pose, 0.2, 2 * np.pi, 1.0), np.add(pose, [0, 0, 2 * np.pi]), atol=1e-15
    )
    straight = integrate_unicycle(pose, 0.2, 0.0, 2.0)
    np.testing.assert_allclose(straight, [1 + 0.4 * math.cos(0.3), 2 + 0.4 * math.sin(0.3), 0.3])
    # composing small steps gives the same arc as one big step
    small = pose
    for _ in range(100):
        small = integrate_unicycle(small, 0.15, 0.7, 0.01)
    np.testing.assert_allclose(small, integrate_unicycle(pose, 0.15, 0.7, 1.0), atol=1e-14)


def test_ground_velocity_cancels_the_current():
    u = np.array([[0.1, 0.0], [0.03, -0.04]])
    speed = np.linalg.norm(u, axis=-1)
    heading = np.arctan2(-u[:, 1], -u[:, 0])
    np.testing.assert_allclose(ground_velocity(speed, heading, u), 0.0, atol=1e-15)
    np.testing.assert_allclose(ground_velocity([0.2], [np.pi / 2], [[0.1, 0.0]]), [[0.1, 0.2]])


def test_nid_moves_the_projection_point_at_w():
    rng = np.random.default_rng(2)
    w = rng.normal(0, 0.2, (40, 2))
    theta = rng.uniform(-np.pi, np.pi, 40)
    l = 0.05
    v, omega = np.array([unicycle_from_velocity(row, heading, l)
                         for row, heading in zip(w.tolist(), theta.tolist(), strict=True)]).T
    h = np.stack([np.cos(theta), np.sin(theta)], -1)
    h_perp = np.stack([-np.sin(theta), np.cos(theta)], -1)
    np.testing.assert_allclose(v[:, None] * h + l * omega[:, None] * h_perp, w, atol=1e-15)
    # at w = 0 the controller stands still instead of spinning
    v0, omega0 = unicycle_from_velocity(np.zeros(2), 1.0, l)
    assert v0 == 0 and omega0 == 0


def test_nid_heading_error_follows_its_closed_form():
    """e' = -(|w| / l) sin e, so tan(e / 2) = tan(e0 / 2) exp(-|w| t / l)."""
    l, speed, e0, dt = 0.05, 0.1, 2.5, 1e-4
    w = (speed, 0.0)
    pose = (0.0, 0.0, -e0)
    for k in range(1, 10001):
        v, omega = unicycle_from_velocity(w, pose[2], l)
        pose = integrate_unicycle(pose, v, omega, dt)
        if k % 2500 == 0:
            expected = 2 * math.atan(math.tan(e0 / 2) * math.exp(-speed * k * dt / l))
            assert -pose[2] == pytest.approx(expected, abs=2e-4)


def test_diffdrive_converges_to_the_commanded_ground_velocity():
    robot = MSRV1()
    drive = DiffDrive(robot, DriveGains(projection_distance=0.05), n=2)
    drive.reset(np.array([[0.0, 0.0, np.pi / 2], [1.0, 0.0, -3.0]]))
    w = np.array([[0.15, 0.0], [-0.1, 0.1]])
    drive.set_ground_velocity(0.0, w)
    for _ in range(300):
        wheels = drive.update(1 / 60)
    heading_error = np.angle(np.exp(1j * (drive.odometry[:, 2] - np.arctan2(w[:, 1], w[:, 0]))))
    np.testing.assert_allclose(heading_error, 0.0, atol=1e-6)
    v, omega = unicycle_from_wheels(wheels[:, 0], wheels[:, 1], robot.wheel_radius, robot.track)
    np.testing.assert_allclose(v, np.linalg.norm(w, axis=-1), rtol=1e-6)
    np.testing.assert_allclose(omega, 0.0, atol=1e-4)
    assert not drive.saturated.any()


@pytest.mark.parametrize("feedforward", [False, True])
def test_turn_feedforward_removes_the_heading_lag(feedforward):
    """w turning at Omega: the NID alone lags by asin(Omega l / |w|); with the feedforward, 0."""
    gains = DriveGains(projection_distance=0.03, turn_feedforward=feedforward)
    drive = DiffDrive(MSRV1(), gains, n=1)
    drive.reset(np.zeros((1, 3)))
    speed, rate, dt = 0.1, 0.5, 0.01
    lag = []
    for k in range(3000):
        t = k * dt
        drive.set_ground_velocity(t, [[speed * math.cos(rate * t), speed * math.sin(rate * t)]])
        drive.update(dt)
        lag.append(rate * (t + dt) - drive.odometry[0, 2])
    expected = math.asin(rate * 0.03 / speed) if not feedforward else 0.0
    assert np.mean(lag[-100:]) == pytest.approx(expected, abs=1e-3)
    if feedforward:
        assert drive.turn_rate[0] == pytest.approx(rate)


def test_turn_feedforward_ignores_a_near_zero_target():
    drive = DiffDrive(MSRV1(), n=2)
    drive.reset(np.zeros((2, 3)))
    drive.set_ground_velocity(0.0, [[0.001, 0.0], [0.1, 0.0]])
    drive.set_ground_velocity(0.1, [[0.0, 0.001], [0.0, 0.1]])
    np.testing.assert_allclose(drive.turn_rate, [0.0, (np.pi / 2) / 0.1])


def test_diffdrive_saturates_keeping_curvature_and_flags_it():
    robot = MSRV1(max_wheel_accel=1e9)  # no ramp, so the saturation alone shapes the command
    drive = DiffDrive(robot, n=2)
    drive.reset(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]))
    w = np.array([[0.5, 0.2], [0.1, 0.0]])  # robot 0 asks for more than the 0.3 m/s top speed
    v_cmd, om_cmd = unicycle_from_velocity(w[0], drive.heading[0], drive.gains.projection_distance)
    drive.set_ground_velocity(0.0, w)
    wheels = drive.update(1 / 60)
    np.testing.assert_array_equal(drive.saturated, [True, False])
    assert np.max(np.abs(wheels[0])) == pytest.approx(robot.max_wheel_speed)
    v, om = unicycle_from_wheels(wheels[:, 0], wheels[:, 1], robot.wheel_radius, robot.track)
    assert om[0] / v[0] == pytest.approx(om_cmd / v_cmd, rel=1e-12)
    assert v[1] == pytest.approx(0.1) and om[1] == pytest.approx(0.0)


def test_each_row_of_the_team_drive_is_its_robot_alone():
    """The team's drive steps its robots one by one: row i is bit for bit robot i's own drive."""
    rng = np.random.default_rng(3)
    poses = rng.uniform(0, 4, (3, 3))
    team = DiffDrive(MSRV1(), n=3)
    team.reset(poses)
    alone = [DiffDrive(MSRV1(), n=1) for _ in range(3)]
    for drive, pose in zip(alone, poses, strict=True):
        drive.reset(pose[None])
    saturated = []
    for k in range(50):
        w = rng.normal(0, 0.2, (3, 2))
        team.set_ground_velocity(0.1 * k, w)
        wheels = team.update(1 / 60)
        saturated += team.saturated.tolist()
        for i, drive in enumerate(alone):
            drive.set_ground_velocity(0.1 * k, w[i:i + 1])
            np.testing.assert_array_equal(drive.update(1 / 60), wheels[i:i + 1])
            np.testing.assert_array_equal(drive.odometry, team.odometry[i:i + 1])
            assert drive.saturated[0] == team.saturated[i]
    assert any(saturated) and not all(saturated)  # both branches of the saturation taken


def test_diffdrive_odometry_and_fix():
    robot = MSRV1()
    drive = DiffDrive(robot, DriveGains(dead_reckoning=False), n=1)
    drive.reset(np.array([[0.0, 0.0, 0.0]]))
    for _ in range(60):
        drive.update_wheels(np.array([[10.0, 10.0]]), 1 / 60)
    # ramp 0.2 s at 50 rad/s^2 in steps of 1/60 s, then 10 rad/s: all on x
    ramp = sum(min(10.0, 50 / 60 * k) for k in range(1, 61)) / 60
    assert drive.odometry[0, 0] == pytest.approx(robot.wheel_radius * ramp, rel=1e-12)
    assert drive.heading[0] == 0.0  # steering by the last fix, not the odometry
    drive.localize(np.array([[5.0, 5.0, 1.0]]))
    np.testing.assert_array_equal(drive.odometry, [[5.0, 5.0, 1.0]])
    with pytest.raises(ValueError, match=r"\(1, 3\)"):
        drive.localize(np.zeros((2, 3)))


def test_msrv1_defaults_and_validation():
    robot = MSRV1()
    assert robot.max_wheel_speed == pytest.approx(15.0)
    assert robot.circumscribed_radius == pytest.approx(math.hypot(0.06, 0.05))
    assert 0.07 < robot.circumscribed_radius < 0.085
    assert robot.total_mass == pytest.approx(0.3)
    assert robot.violations() == []
    # the relations between parts are the robot's to state (the testbed validates them)
    assert [name for name, _ in MSRV1(skid_offset=0.06).violations()] == ["skid_offset"]
    assert [name for name, _ in MSRV1(track=0.04).violations()] == ["track"]
    assert [name for name, _ in MSRV1(chassis_clearance=0.03).violations()] == \
        ["chassis_clearance", "chassis_clearance"]
    bounds = {f.name: dict(f.metadata) for f in dataclasses.fields(MSRV1)}
    assert bounds["track"] == {"gt": 0} and bounds["skid_friction"] == {"ge": 0}
    assert {f.name: dict(f.metadata) for f in dataclasses.fields(DriveGains)}[
        "projection_distance"] == {"gt": 0}
