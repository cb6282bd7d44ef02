"""The arena backend: mSRV-1 robots on a floor in PyBullet, emulating the current.

As on the paper's hardware, the current is virtual: each control period the
world evaluates u(x_hat, t) at every robot's localized position and the
robot's onboard drive (``robots.drive``) turns w = V (cos theta, sin theta)
+ u(x_hat) (eq. kinematics) into wheel speeds, which PyBullet's velocity
motors track within the motor torque limit.

Rates: physics at ``physics_rate`` (240 Hz); the drive at ``drive_rate``,
holding u(x_hat) over the control period and steering between localizer
fixes by its own dead reckoning (``DriveGains.dead_reckoning``); both must
divide evenly (checked up front). Robot states are read once per control
period; wall and robot-robot contacts are polled after every drive update.

Every PyBullet call names its physics client, so several simulators live in
one process; each owns a fresh DIRECT client (GUI only when asked and a
display exists), and ``reset`` rebuilds the world, so equal inputs give
bit-identical poses.
"""

from __future__ import annotations

import functools
import math
import os
import weakref
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robots.drive.diff_drive import DiffDrive, DriveGains, ground_velocity
from robots.drive.msrv1 import MSRV1
from testbed.arena.assets import (
    LEFT_WHEEL_JOINT,
    RIGHT_WHEEL_JOINT,
    ScratchDir,
    robot_urdf_file,
)
from testbed.arena.quiet_import import pybullet as p
from testbed.arena.world import ArenaBodies, ArenaSpec, build_arena
from testbed.errors import InputError
from testbed.sensors.probe import kernel_sampler
from testbed.sim.base import Simulator
from testbed.sim.faults import (
    EpisodeTracker,
    FaultLimits,
    Grounding,
    StuckDetector,
    all_inside,
)
from testbed.sim.settings import ArenaSettings, substeps

__all__ = ["PyBulletSimulator"]

GRAVITY = 9.81
CONTACT_BREAKING = 2e-4
"""Distance (m) at which PyBullet drops a contact point. The default (2 cm)
keeps the stale points a rolling sphere wheel leaves behind (10 per robot
instead of 4 when driving straight) and costs ~40% of the physics time with
no change in the motion (measured: same unicycle error to 1e-4 %)."""


def _whole_steps(slow_period: float, fast_period: float, what: str) -> int:
    """``substeps`` of the kinematic backend, its error naming the setting at fault."""
    try:
        return substeps(slow_period, fast_period)
    except ValueError as err:
        raise ValueError(f"{what}: {err}") from None


def _release(client: int, scratch: ScratchDir) -> None:
    if p.isConnected(physicsClientId=client):
        p.disconnect(physicsClientId=client)
    scratch.close()


GUI = "arena.gui"
"""The key that asks for a window."""


def _connect(gui: bool) -> int:
    if not gui:
        return p.connect(p.DIRECT)
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise InputError("gui = true needs a display (DISPLAY is not set); use gui = false",
                         key=GUI)
    try:
        client = p.connect(p.GUI)
    except p.error as err:
        raise InputError(f"PyBullet could not open a window ({err})", key=GUI) from err
    if client < 0:
        raise InputError("PyBullet could not open a window", key=GUI)
    return client


@dataclass
class PyBulletSimulator(Simulator):
    """``n_robots`` mSRV-1 robots in the arena, driven through the onboard drive.

    flow: any object with ``velocity(t, xy)`` in arena metres and seconds.
    ``settings`` (``[arena]``): physics_rate and drive_rate (Hz), checked here against the
    control_period (s): the period must be a whole number of drive updates and a drive update
    a whole number of physics steps; solver_iterations: PyBullet's constraint-solver
    iterations per physics step; gui: a window. With the wheels' lumped motor inertia the
    solver has converged in driving at 10 (5 doubles the unicycle error,
    50 leaves it as it is); what is left, ~omega dt / 2 of the distance when
    turning at omega, is the drift of PyBullet's explicit integrator
    (benchmarks/pybullet_rtf.py).

    ``drive`` is the team's onboard ``DiffDrive``; ``client`` and ``bodies``
    name the PyBullet world for renderers that share it.
    """

    flow: Any
    n_robots: int
    settings: ArenaSettings = ArenaSettings()
    robot: MSRV1 = MSRV1()
    control_period: float = 0.1
    gains: DriveGains = DriveGains()
    arena: ArenaSpec = ArenaSpec()
    limits: FaultLimits = FaultLimits()
    client: int = field(init=False, default=-1)
    bodies: list[int] = field(init=False, default_factory=list)
    arena_bodies: ArenaBodies | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        if not isinstance(self.n_robots, int) or self.n_robots < 1:
            raise ValueError(f"n_robots = {self.n_robots!r}: must be an integer >= 1")
        rates = self.settings
        if not isinstance(rates.solver_iterations, int) or rates.solver_iterations < 1:
            raise ValueError(
                f"solver_iterations = {rates.solver_iterations!r}: must be an integer >= 1"
            )
        if not (self.control_period > 0 and rates.physics_rate > 0 and rates.drive_rate > 0):
            raise ValueError("control_period, physics_rate and drive_rate must be > 0")
        self._physics_dt = 1.0 / rates.physics_rate
        self._drive_dt = 1.0 / rates.drive_rate
        self._substeps = _whole_steps(
            self._drive_dt, self._physics_dt,
            f"drive_rate = {rates.drive_rate} Hz must divide physics_rate = "
            f"{rates.physics_rate} Hz",
        )
        self._updates = _whole_steps(
            self.control_period, self._drive_dt,
            f"control_period = {self.control_period} s must be a whole number of drive "
            f"updates at drive_rate = {rates.drive_rate} Hz",
        )
        # the drive period is rounded to whole physics steps so that time adds up exactly
        self._drive_dt = self._substeps * self._physics_dt
        self.drive = DiffDrive(self.robot, self.gains, self.n_robots)
        self._episodes = EpisodeTracker(self.n_robots)
        self._stuck = StuckDetector(self.n_robots, self.limits)
        self._grounding = Grounding(self.n_robots)
        self._poses = np.zeros((self.n_robots, 3))
        self._wheel_speed = np.zeros((self.n_robots, 2))
        self._motor_torque = np.zeros((self.n_robots, 2))
        self._tilt = np.zeros(self.n_robots)
        self._t0, self._steps = 0.0, 0
        self.client = _connect(rates.gui)
        scratch = ScratchDir(prefix="lcs-arena-")
        self._finalizer = weakref.finalize(self, _release, self.client, scratch)
        self._urdf = str(robot_urdf_file(self.robot, scratch))
        compiled = self.flow.compiled() if hasattr(self.flow, "compiled") else None
        self._current = (self._flow_velocity if compiled is None else
                         functools.partial(kernel_sampler(compiled.kernel), compiled.params))

    def _flow_velocity(self, t: float, xy: np.ndarray) -> np.ndarray:
        return np.asarray(self.flow.velocity(t, xy), dtype=float)

    # -- world building -------------------------------------------------------------

    def _build(self, poses: np.ndarray) -> None:
        cid = self.client
        p.resetSimulation(physicsClientId=cid)
        p.setGravity(0, 0, -GRAVITY, physicsClientId=cid)
        p.setTimeStep(self._physics_dt, physicsClientId=cid)
        p.setPhysicsEngineParameter(
            numSolverIterations=self.settings.solver_iterations, numSubSteps=0,
            deterministicOverlappingPairs=1, contactBreakingThreshold=CONTACT_BREAKING,
            physicsClientId=cid,
        )
        self.arena_bodies = build_arena(self.arena, cid)
        self.bodies = []
        for x, y, theta in poses:
            body = p.loadURDF(
                self._urdf, [x, y, self.robot.axle_height],
                p.getQuaternionFromEuler([0, 0, theta]),
                flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid,
            )
            # no hidden drag: the skids' friction is the robot's only resistance
            for link in range(-1, p.getNumJoints(body, physicsClientId=cid)):
                p.changeDynamics(body, link, linearDamping=0.0, angularDamping=0.0,
                                 physicsClientId=cid)
            self.bodies.append(body)
        names = {
            p.getJointInfo(self.bodies[0], j, physicsClientId=cid)[1].decode(): j
            for j in range(p.getNumJoints(self.bodies[0], physicsClientId=cid))
        }
        self._wheel_joints = [names[LEFT_WHEEL_JOINT], names[RIGHT_WHEEL_JOINT]]
        self._forces = [self.robot.motor_torque] * 2
        self._body_index = {body: i for i, body in enumerate(self.bodies)}
        self._apply([[0.0, 0.0]] * self.n_robots)

    # -- the Simulator contract -----------------------------------------------------

    def reset(self, poses: np.ndarray, t0: float) -> None:
        """Build a fresh world with the robots standing at ``poses`` (N, 3)."""
        poses = self._check("poses", poses, (self.n_robots, 3))
        self._build(poses)
        self.drive.reset(poses)
        self._episodes.reset()
        self._stuck.reset()
        self._grounding.reset()
        self.faults.clear()
        self._t0, self._steps = float(t0), 0
        self._read_states()

    def step(self, speed: np.ndarray, heading: np.ndarray, localized: np.ndarray) -> None:
        """One control period of w = V h + u(x_hat, t) through the drive.

        The virtual current is re-evaluated at every drive update at the
        robot's own estimate of where it is (the localizer fix, dead-reckoned
        since): held over the whole period instead, the emulated current is a
        forward-Euler step that drifts off curved streamlines by about
        kappa (|u| dt)^2 / 2 per period (4 cm over a lap of the star at 10 Hz).
        A robot whose current has no value there, or at its true position at the
        end of a period (a no-go cell), runs aground: its drive is told to stand
        still for the rest of the run (``testbed.sim.faults.Grounding``).
        """
        n = self.n_robots
        speed = self._check("speed", speed, (n,))
        heading = self._check("heading", heading, (n,))
        localized = self._check("localized", localized, (n, 3))
        self.drive.localize(localized)
        through_water = ground_velocity(speed, heading, np.zeros((n, 2)))
        start, updates = self.t, iter(range(self._updates))

        def emulate(dt: float) -> np.ndarray:
            t = start + next(updates) * dt
            believed = self.drive.odometry if self.gains.dead_reckoning else self.drive.fix
            # the flow's compiled kernel where it has one: the same numbers, far fewer calls
            current = self._current(t, np.ascontiguousarray(believed[:, :2]))
            # a robot whose current has no value (a no-go cell) runs aground: it stops
            self._ground_where_no_value(t, current, believed)
            ground = through_water + current
            if self._grounding.any_stopped:
                ground[self._grounding.stopped] = 0.0
            self.drive.set_ground_velocity(t, ground)
            return self.drive.update(dt)

        self._period(emulate)

    def step_wheels(self, wheels: np.ndarray, localized: np.ndarray | None = None) -> None:
        """One control period holding wheel-speed targets (N, 2) (through the drive's ramp).

        Bypasses the heading controller and the current: for calibration and
        the unicycle-tracking checks. ``localized`` restarts the odometry.
        """
        wheels = self._check("wheels", wheels, (self.n_robots, 2))
        if localized is not None:
            self.drive.localize(self._check("localized", localized, (self.n_robots, 3)))
        self._period(lambda dt: self.drive.update_wheels(wheels, dt))

    @property
    def t(self) -> float:
        return self._t0 + self._steps * self.control_period

    def poses(self) -> np.ndarray:
        return self._poses.copy()

    def series(self) -> dict[str, np.ndarray]:
        """Measured ``wheel_speed`` (N, 2) rad/s and applied ``motor_torque`` (N, 2) N m at the
        end of the period, the drive's ``wheel_command`` (N, 2) and ``drive_saturated`` (N,)."""
        return {
            "wheel_speed": self._wheel_speed.copy(),
            "motor_torque": self._motor_torque.copy(),
            "wheel_command": self.drive.wheels.copy(),
            "drive_saturated": self.drive.saturated.copy(),
        }

    def close(self) -> None:
        self._finalizer()

    # -- one control period ---------------------------------------------------------

    def _period(self, command) -> None:
        if not self.bodies:
            raise ValueError("the arena is empty: call reset(poses, t0) before stepping")
        n, cid, radius = self.n_robots, self.client, self.robot.wheel_radius
        start = self._poses.copy()
        rim = [0.0] * n  # each robot's commanded rim speed, summed over the drive updates
        walls, touching = np.zeros(n, dtype=bool), [set() for _ in range(n)]
        pairs = self._near_pairs(start)
        for _ in range(self._updates):
            wheels = command(self._drive_dt).tolist()
            rim = [total + radius * max(abs(left), abs(right))
                   for total, (left, right) in zip(rim, wheels, strict=True)]
            self._apply(wheels)
            for _ in range(self._substeps):
                p.stepSimulation(physicsClientId=cid)
            self._poll_contacts(pairs, walls, touching)
        self._steps += 1
        self._read_states()
        self._record_faults(start, np.array(rim) / self._updates, walls, touching)

    def _apply(self, wheels) -> None:
        """Each robot's wheel-speed targets, ``wheels`` (N, 2) as an array or nested lists."""
        cid, joints, forces = self.client, self._wheel_joints, self._forces
        for body, target in zip(self.bodies, wheels, strict=True):
            p.setJointMotorControlArray(body, joints, p.VELOCITY_CONTROL,
                                        targetVelocities=target, forces=forces,
                                        physicsClientId=cid)

    def _poll_contacts(self, pairs: list[tuple[int, int]], walls: np.ndarray,
                       touching: list[set]) -> None:
        cid, index = self.client, self._body_index
        for contact in p.getContactPoints(bodyA=self.arena_bodies.walls, physicsClientId=cid):
            i = index.get(contact[2])
            if i is not None:
                walls[i] = True
        for i, j in pairs:
            if p.getContactPoints(bodyA=self.bodies[i], bodyB=self.bodies[j], physicsClientId=cid):
                touching[i].add(j)
                touching[j].add(i)

    def _near_pairs(self, start: np.ndarray) -> list[tuple[int, int]]:
        """Pairs that could touch during a period that began at poses ``start``."""
        if self.n_robots < 2:
            return []
        reach = 2 * self.robot.circumscribed_radius + 2 * self.robot.top_speed * self.control_period
        xy = start[:, :2]
        square = np.square(xy[:, None, :] - xy[None, :, :])
        # the distances as np.linalg.norm takes them (sqrt of the sum of squares), in fewer calls
        i, j = np.nonzero(np.sqrt(square[..., 0] + square[..., 1]) < reach)
        return [(a, b) for a, b in zip(i.tolist(), j.tolist(), strict=True) if a < b]

    def _read_states(self) -> None:
        cid = self.client
        for i, body in enumerate(self.bodies):
            (x, y, _), (qx, qy, qz, qw) = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            self._poses[i] = x, y, math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
            # the world z component of the body's up axis is cos(tilt)
            self._tilt[i] = math.acos(max(-1.0, min(1.0, 1 - 2 * (qx * qx + qy * qy))))
            left, right = p.getJointStates(body, self._wheel_joints, physicsClientId=cid)
            self._wheel_speed[i] = left[1], right[1]
            self._motor_torque[i] = left[3], right[3]

    def _ground_where_no_value(self, t: float, current: np.ndarray, xy: np.ndarray) -> None:
        """Run aground the robots at ``xy`` whose ``current`` (N, 2) has no value; a finite sum
        says at once that every value is finite, and that nobody runs aground."""
        if not math.isfinite(current.sum()):
            self.faults += self._grounding.observe(t, ~np.isfinite(current).all(axis=-1), xy)

    def _record_faults(self, start: np.ndarray, rim: np.ndarray, walls: np.ndarray,
                       touching: list[set]) -> None:
        t, period, track = self.t, self.control_period, self.robot.track
        end = self._poses
        change = end - start
        turned = np.abs((change[:, 2] + np.pi) % (2 * np.pi) - np.pi)
        # the distance as np.linalg.norm takes it (sqrt of the sum of squares), in fewer calls
        distance = np.sqrt(change[:, 0] * change[:, 0] + change[:, 1] * change[:, 1])
        moved = (distance + turned * track / 2) / period
        stuck = self._stuck.update(rim, moved, period)
        box = self.arena.box
        outside = np.zeros(self.n_robots, dtype=bool) if all_inside(box, end[:, :2]) else \
            ~box.contains(end[:, :2])

        def at(i: int) -> str:
            return f"at ({end[i, 0]:.3f}, {end[i, 1]:.3f})"

        ep = self._episodes
        self._ground_where_no_value(t, self._current(t, np.ascontiguousarray(end[:, :2])), end)
        self.faults += ep.observe(t, "wall_contact", walls, at)
        self.faults += ep.observe(
            t, "robot_contact", [bool(s) for s in touching],
            lambda i: "with " + ", ".join(f"robot {j}" for j in sorted(touching[i])),
        )
        self.faults += ep.observe(t, "tipped", self._tilt > self.limits.tip_angle,
                                  lambda i: f"tilt {math.degrees(self._tilt[i]):.0f} deg")
        self.faults += ep.observe(
            t, "stuck", stuck,
            lambda i: f"moving at {moved[i]:.3f} m/s of {rim[i]:.3f} m/s commanded",
        )
        self.faults += ep.observe(
            t, "left_domain", outside,
            lambda i: f"left the arena {self.arena.box.as_tuple()} {at(i)}",
        )

    @staticmethod
    def _check(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
        value = np.asarray(value, dtype=float)
        if value.shape != shape:
            raise ValueError(f"{name} of shape {value.shape}: expected {shape}")
        if not np.all(np.isfinite(value)):
            raise ValueError(f"{name} has non-finite entries")
        return value
