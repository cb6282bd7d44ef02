"""The robot's URDF, generated from ``robots.drive.msrv1.MSRV1`` so the two never disagree.

Links: ``chassis`` (the base: a box and two spherical skids), ``left_wheel``
and ``right_wheel`` (continuous joints about the body y axis, so a positive
joint speed rolls the robot forward; spheres for collision, cylinders for
looks), and ``top_plate`` (fixed, visual only), which a renderer textures
with the localization marker.
"""

from __future__ import annotations

import math
from pathlib import Path

from robots.drive.msrv1 import MSRV1

__all__ = [
    "LEFT_WHEEL_JOINT",
    "RIGHT_WHEEL_JOINT",
    "PLATE_LINK",
    "robot_urdf",
    "write_robot_urdf",
]

LEFT_WHEEL_JOINT = "left_wheel_joint"
RIGHT_WHEEL_JOINT = "right_wheel_joint"
PLATE_LINK = "top_plate"


def _box_inertia(mass: float, sx: float, sy: float, sz: float) -> str:
    k = mass / 12.0
    return (
        f'<inertia ixx="{k * (sy**2 + sz**2):.9g}" iyy="{k * (sx**2 + sz**2):.9g}" '
        f'izz="{k * (sx**2 + sy**2):.9g}" ixy="0" ixz="0" iyz="0"/>'
    )


def _wheel_inertia(robot: MSRV1) -> str:
    m, r, w = robot.wheel_mass, robot.wheel_radius, robot.wheel_width
    spin = m * r**2 / 2 + robot.motor_inertia
    # a lumped rotor about the spin axis (the link's y axis) must still satisfy
    # the triangle inequality of principal moments, hence at least spin / 2 across
    radial = max(m * (3 * r**2 + w**2) / 12.0, spin / 2)
    return (
        f'<inertia ixx="{radial:.9g}" iyy="{spin:.9g}" izz="{radial:.9g}" '
        'ixy="0" ixz="0" iyz="0"/>'
    )


def _wheel(robot: MSRV1, side: str, y: float) -> str:
    r = robot.wheel_radius
    return f"""
  <link name="{side}_wheel">
    <contact><lateral_friction value="{robot.wheel_friction:.9g}"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="{robot.wheel_mass:.9g}"/>
      {_wheel_inertia(robot)}</inertial>
    <visual><origin xyz="0 0 0" rpy="{math.pi / 2:.9g} 0 0"/>
      <geometry><cylinder radius="{r:.9g}" length="{robot.wheel_width:.9g}"/></geometry>
      <material name="tyre"/></visual>
    <collision><origin xyz="0 0 0"/><geometry><sphere radius="{r:.9g}"/></geometry></collision>
  </link>
  <joint name="{side}_wheel_joint" type="continuous">
    <parent link="chassis"/><child link="{side}_wheel"/>
    <origin xyz="0 {y:.9g} 0"/><axis xyz="0 1 0"/>
  </joint>"""


def robot_urdf(robot: MSRV1) -> str:
    """URDF text of ``robot``; heights are relative to the axle (body-frame origin)."""
    floor = -robot.axle_height
    chassis_z = floor + robot.chassis_clearance + robot.chassis_height / 2
    plate_z = floor + robot.plate_top_height - robot.plate_thickness / 2
    skid_z = floor + robot.skid_radius
    box = f"{robot.chassis_length:.9g} {robot.chassis_width:.9g} {robot.chassis_height:.9g}"
    plate = f"{robot.plate_size:.9g} {robot.plate_size:.9g} {robot.plate_thickness:.9g}"
    skids = "".join(
        f"""
    <collision><origin xyz="{x:.9g} 0 {skid_z:.9g}"/>
      <geometry><sphere radius="{robot.skid_radius:.9g}"/></geometry></collision>"""
        for x in (robot.skid_offset, -robot.skid_offset)
    )
    chassis_inertia = _box_inertia(
        robot.chassis_mass, robot.chassis_length, robot.chassis_width, robot.chassis_height
    )
    plate_inertia = _box_inertia(
        robot.plate_mass, robot.plate_size, robot.plate_size, robot.plate_thickness
    )
    # the chassis' inertial frame is the body-frame origin, so PyBullet's base
    # position (the base's centre of mass) is the pose point itself
    return f"""<?xml version="1.0"?>
<robot name="msrv1">
  <material name="body"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="tyre"><color rgba="0.05 0.05 0.05 1"/></material>
  <material name="plate"><color rgba="1 1 1 1"/></material>
  <link name="chassis">
    <contact><lateral_friction value="{robot.skid_friction:.9g}"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="{robot.chassis_mass:.9g}"/>
      {chassis_inertia}</inertial>
    <visual><origin xyz="0 0 {chassis_z:.9g}"/><geometry><box size="{box}"/></geometry>
      <material name="body"/></visual>
    <collision><origin xyz="0 0 {chassis_z:.9g}"/><geometry><box size="{box}"/></geometry>
    </collision>{skids}
  </link>{_wheel(robot, "left", robot.track / 2)}{_wheel(robot, "right", -robot.track / 2)}
  <link name="{PLATE_LINK}">
    <inertial><origin xyz="0 0 0"/><mass value="{robot.plate_mass:.9g}"/>
      {plate_inertia}</inertial>
    <visual><origin xyz="0 0 0"/><geometry><box size="{plate}"/></geometry>
      <material name="plate"/></visual>
  </link>
  <joint name="{PLATE_LINK}_joint" type="fixed">
    <parent link="chassis"/><child link="{PLATE_LINK}"/><origin xyz="0 0 {plate_z:.9g}"/>
  </joint>
</robot>
"""


def write_robot_urdf(robot: MSRV1, directory: str | Path) -> Path:
    """Write ``msrv1.urdf`` for ``robot`` into ``directory`` and return its path."""
    path = Path(directory) / "msrv1.urdf"
    path.write_text(robot_urdf(robot))
    return path
