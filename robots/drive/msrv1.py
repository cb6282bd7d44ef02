"""The mSRV-1 differential-drive robot of the paper's testbed, in one place.

Every physical number of the robot (body, wheels, skids, top plate, limits)
lives in ``MSRV1``; the arena's URDF is generated from it and the drive
reads its limits from it (docs/design.md "Units, frames, rates": body about
0.12 x 0.10 m, r about 0.08 m, wheel radius 0.02 m, track 0.09 m, top
speed 0.3 m/s).

Body frame: origin at the midpoint of the wheel axle, x forward (the
heading theta), y to the left, z up. The pose (x, y, theta) of a robot is
this frame's; the top plate, which carries the localization marker, is
centred above it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["MSRV1"]


@dataclass(frozen=True)
class MSRV1:
    """Physical parameters of one mSRV-1-style robot (SI units).

    Geometry: a box chassis ``chassis_length`` (along x) by ``chassis_width``
    by ``chassis_height``, its bottom ``chassis_clearance`` above the floor;
    two driven wheels of ``wheel_radius`` on an axle of ``track`` through
    the chassis centre; two low-friction spherical skids of ``skid_radius``
    at +-``skid_offset`` along x keep it level; a square top plate of
    ``plate_size`` (room for an 8-9 cm marker) is its own link.

    The wheels collide as spheres: PyBullet turns cylinder collision shapes
    into convex hulls whose effective radius makes the robot drive about
    4.6% too fast, while a sphere touches the floor exactly at
    ``wheel_radius`` below the axle (unicycle motion within 0.02%).
    ``wheel_width`` is therefore visual only. ``motor_inertia`` (kg m^2) is
    the motor rotor's inertia seen at the wheel through the gearbox (rotor
    inertia times gear ratio squared; it dominates a small gearmotor wheel's
    own m r^2 / 2 by ~50x); it also keeps PyBullet's iterative solver well
    conditioned, so that the wheels reach their commanded speed with few
    solver iterations.

    Limits: ``top_speed`` is the fastest ground speed, reached with both
    wheels at ``max_wheel_speed`` = top_speed / wheel_radius;
    ``max_wheel_accel`` (rad/s^2) limits the drive's wheel-speed ramps and
    ``motor_torque`` (N m) is the force limit of each wheel's velocity motor.
    Friction coefficients are PyBullet's lateral friction, which it
    multiplies with the floor's.
    """

    chassis_length: float = field(default=0.12, metadata={"gt": 0})
    chassis_width: float = field(default=0.10, metadata={"gt": 0})
    chassis_height: float = field(default=0.035, metadata={"gt": 0})
    chassis_clearance: float = field(default=0.005, metadata={"gt": 0})
    chassis_mass: float = field(default=0.27, metadata={"gt": 0})
    wheel_radius: float = field(default=0.02, metadata={"gt": 0})
    wheel_width: float = field(default=0.01, metadata={"gt": 0})
    wheel_mass: float = field(default=0.01, metadata={"gt": 0})
    motor_inertia: float = field(default=1e-4, metadata={"gt": 0})
    track: float = field(default=0.09, metadata={"gt": 0})
    skid_radius: float = field(default=0.005, metadata={"gt": 0})
    skid_offset: float = field(default=0.05, metadata={"gt": 0})
    plate_size: float = field(default=0.10, metadata={"gt": 0})
    plate_thickness: float = field(default=0.002, metadata={"gt": 0})
    plate_mass: float = field(default=0.01, metadata={"gt": 0})
    top_speed: float = field(default=0.3, metadata={"gt": 0})
    max_wheel_accel: float = field(default=50.0, metadata={"gt": 0})
    motor_torque: float = field(default=0.03, metadata={"gt": 0})
    wheel_friction: float = field(default=1.0, metadata={"ge": 0})
    skid_friction: float = field(default=0.01, metadata={"ge": 0})

    def violations(self) -> list[tuple[str, str]]:
        """(field, what it must be) for every broken relation between the robot's parts."""
        found = []
        half_length = self.chassis_length / 2
        if self.skid_offset + self.skid_radius > half_length:
            found.append(("skid_offset", "must keep the skids under the chassis: skid_offset + "
                          f"skid_radius <= chassis_length / 2 = {half_length}"))
        if not 2 * self.skid_radius >= self.chassis_clearance:
            found.append(("chassis_clearance", f"must be <= 2 * skid_radius = "
                          f"{2 * self.skid_radius} so that the skids reach the chassis"))
        if self.chassis_clearance >= self.wheel_radius:
            found.append(("chassis_clearance", f"must be < wheel_radius = {self.wheel_radius} "
                          "(the axle passes through the chassis)"))
        if self.track <= 2 * self.wheel_radius:
            found.append(("track", f"must be > 2 * wheel_radius = {2 * self.wheel_radius} so "
                          "that the wheels do not overlap"))
        if self.plate_size > min(self.chassis_length, self.chassis_width):
            found.append(("plate_size", "must be <= the chassis footprint "
                          f"{min(self.chassis_length, self.chassis_width)}"))
        return found

    @property
    def max_wheel_speed(self) -> float:
        """Wheel angular speed limit (rad/s) that gives ``top_speed`` on a straight line."""
        return self.top_speed / self.wheel_radius

    @property
    def total_mass(self) -> float:
        return self.chassis_mass + 2 * self.wheel_mass + self.plate_mass

    @property
    def circumscribed_radius(self) -> float:
        """The paper's r: the radius of the disk about the pose point that holds the robot."""
        corner = math.hypot(self.chassis_length / 2, self.chassis_width / 2)
        wheel = self.track / 2 + self.wheel_radius
        return max(corner, wheel)

    @property
    def axle_height(self) -> float:
        """Height of the body-frame origin above the floor when the robot stands level."""
        return self.wheel_radius

    @property
    def plate_top_height(self) -> float:
        """Height of the top plate's upper face (where a marker lies) above the floor."""
        return self.chassis_clearance + self.chassis_height + self.plate_thickness
