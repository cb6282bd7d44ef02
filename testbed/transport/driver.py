"""One robot's driver: ``testbed driver ROBOT_ID SCENARIO`` (docs/hardware.md "The robot's
driver").

What the simulator's drive does in the arena, on the robot: it subscribes to the robot's
``/robot_<i>/command`` (V, theta), ``/robot_<i>/flow`` (the virtual current at its localized
pose, from the base station) and ``/robot_<i>/pose`` (the localizer's fix), and at its own rate
(the scenario's ``drive_rate``) turns w = V (cos theta, sin theta) + u (eq. kinematics) into
wheel speeds with the onboard drive (``robots.drive.DiffDrive``: the heading controller, the
saturation, the ramp, the odometry from each fix) and publishes them on
``/robot_<i>/wheel_speeds`` (``sensor_msgs/msg/JointState``, rad/s). It drives once it has a
command, a fix and a current; the current is held between samples (in the arena's simulator the
drive evaluates it at every update, where the robot believes it is). A robot whose commands
stop for ``idle_timeout`` is stopped: zero wheel speeds, and the driver exits.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from cyclonedds.core import ReadCondition, SampleState, WaitSet
from cyclonedds.util import duration

from robots.drive.diff_drive import DiffDrive, ground_velocity
from robots.drive.msrv1 import MSRV1
from testbed.errors import UsageError
from testbed.settings.scenario import Scenario
from testbed.transport.dds import HISTORY, participant, reader, writer
from testbed.transport.messages import (
    JointState,
    PoseStamped,
    RobotCommand,
    Vector3Stamped,
    robot_topic,
    wheel_message,
    yaw_of,
)
from testbed.transport.node import onboard_robot

__all__ = ["drive_robot"]

WAIT = 1.0
"""Wall seconds of a wait for the first command, fix and current (any of them ends it)."""
ACK_TIMEOUT = 2.0
"""Wall seconds the last wheel speeds have to reach their readers before the driver exits."""


def _seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def _newest(r) -> object | None:
    taken = [m for m in r.take(N=HISTORY) if hasattr(m, "header")]
    return taken[-1] if taken else None


def drive_robot(scn: Scenario, robot: int, domain: int, rate: float, idle_timeout: float) -> int:
    """Drive robot ``robot`` of ``scn`` (module docstring) at ``rate`` Hz until its commands
    have stopped for ``idle_timeout`` wall seconds; 0."""
    onboard_robot(scn, robot)  # a robot the scenario has, or a UsageError
    if not (np.isfinite(rate) and rate > 0):
        raise UsageError(f"--rate {rate:g}: must be a finite rate > 0 Hz")
    if not (np.isfinite(idle_timeout) and idle_timeout > 0):
        raise UsageError(f"--idle-timeout {idle_timeout:g}: must be a finite time > 0 s")
    dp = participant(domain)
    commands = reader(dp, robot_topic(robot, "command"), RobotCommand)
    flows = reader(dp, robot_topic(robot, "flow"), Vector3Stamped)
    poses = reader(dp, robot_topic(robot, "pose"), PoseStamped)
    wheels = writer(dp, robot_topic(robot, "wheel_speeds"), JointState)
    waitset = WaitSet(dp)
    for r in (commands, flows, poses):
        waitset.attach(ReadCondition(r, SampleState.Any))
    drive = DiffDrive(MSRV1())
    command = current = fix = None
    heard = 0.0
    """The wall time (monotonic) the newest command arrived."""
    dt = 1.0 / rate
    due = time.monotonic()
    ticks, cpu = 0, 0.0
    while True:
        if command is None or fix is None or current is None:
            waitset.wait(duration(seconds=WAIT))
        else:
            due += dt
            time.sleep(max(due - time.monotonic(), 0.0))
        now = time.monotonic()
        if (msg := _newest(commands)) is not None:
            command, heard = msg, now
        if (msg := _newest(flows)) is not None:
            current = np.array([[msg.vector.x, msg.vector.y]])
        if (msg := _newest(poses)) is not None:
            pose = np.array([[msg.pose.position.x, msg.pose.position.y, yaw_of(msg.pose)]])
            if fix is None:
                drive.reset(pose)
            else:
                drive.localize(pose)
            fix = pose
        if command is not None and now - heard > idle_timeout:  # also before a fix or a flow
            t = _seconds(command.header.stamp) + (now - heard)
            wheels.write(wheel_message(t, (0.0, 0.0)))
            wheels.wait_for_acks(duration(seconds=ACK_TIMEOUT))
            print(f"testbed driver: robot {robot}: no command for {idle_timeout:g} s; wheels "
                  f"stopped ({ticks} wheel speeds at {rate:g} Hz, "
                  f"{1e3 * (time.process_time() - cpu) / max(ticks, 1):.2f} ms CPU each)",
                  file=sys.stderr, flush=True)
            return 0
        if command is None or fix is None or current is None:
            due = now
            cpu = time.process_time()
            continue
        t = _seconds(command.header.stamp) + (now - heard)
        drive.set_ground_velocity(t, ground_velocity(np.array([command.speed]),
                                                     np.array([command.heading]), current))
        wheels.write(wheel_message(t, drive.update(dt)[0]))
        ticks += 1
