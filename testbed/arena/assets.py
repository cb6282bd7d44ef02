"""The robot's URDF, generated from ``robots.drive.msrv1.MSRV1`` so the two never disagree,
and the shipped folder of asset files.

Links: ``chassis`` (the base: a box and two spherical skids), ``left_wheel``
and ``right_wheel`` (continuous joints about the body y axis, so a positive
joint speed rolls the robot forward; spheres for collision, cylinders for
looks), and ``top_plate`` (fixed, visual only), which a renderer textures
with the localization marker.

The repository's top-level ``assets/`` folder ships the files the PyBullet world loads, written
from the defaults by ``testbed assets`` (assets/README.md); a wheel installs it as
``share/lcs-testbed/assets``. A world loads a shipped file when its parameters are the ones the
file was written from, and otherwise writes its own into a ``ScratchDir``, so that no world ever
loads a stale file.
"""

from __future__ import annotations

import functools
import importlib.metadata
import math
import tempfile
from pathlib import Path

from robots.drive.msrv1 import MSRV1

__all__ = [
    "LEFT_WHEEL_JOINT",
    "RIGHT_WHEEL_JOINT",
    "PLATE_LINK",
    "URDF_FILE",
    "robot_urdf",
    "write_robot_urdf",
    "shipped_assets",
    "ScratchDir",
    "robot_urdf_file",
    "write_shipped_urdf",
]

LEFT_WHEEL_JOINT = "left_wheel_joint"
RIGHT_WHEEL_JOINT = "right_wheel_joint"
PLATE_LINK = "top_plate"
URDF_FILE = "msrv1.urdf"
DISTRIBUTION = "lcs-testbed"
INSTALLED = ("share", "lcs-testbed", "assets")
"""Where a wheel puts the folder, below its install scheme's data path (pyproject.toml
``[tool.setuptools.data-files]``)."""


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
    path = Path(directory) / URDF_FILE
    path.write_text(robot_urdf(robot))
    return path


@functools.cache
def shipped_assets() -> Path:
    """The shipped asset folder of this code: the checkout's ``assets/`` when the code runs from
    a checkout (an editable install too), else the folder a wheel installed with it."""
    checkout = Path(__file__).resolve().parents[2] / "assets"
    if (checkout / URDF_FILE).is_file():
        return checkout
    try:
        dist = importlib.metadata.distribution(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        dist = None
    # where the file list says, or, after pip's --target (which moves the data but not the
    # list), beside the packages
    folders = [] if dist is None else [
        *(Path(dist.locate_file(f)).parent for f in dist.files or ()
          if f.parts[-4:] == (*INSTALLED, URDF_FILE)),
        Path(dist.locate_file("")).joinpath(*INSTALLED),
    ]
    for folder in folders:
        if (folder / URDF_FILE).is_file():
            return folder.resolve()
    raise FileNotFoundError(f"no {URDF_FILE} in {checkout} nor in an installed "
                            f"{'/'.join(INSTALLED)}: write it with 'testbed assets'")


class ScratchDir:
    """A temporary folder, made on first use and removed by ``close()``: where a world writes
    the asset files that its parameters need and the shipped folder does not hold."""

    def __init__(self, prefix: str = "lcs-assets-") -> None:
        self._prefix = prefix
        self._tmp: tempfile.TemporaryDirectory | None = None

    @property
    def path(self) -> Path:
        if self._tmp is None:
            self._tmp = tempfile.TemporaryDirectory(prefix=self._prefix)
        return Path(self._tmp.name)

    def close(self) -> None:
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None


def write_shipped_urdf(directory: str | Path) -> list[Path]:
    """Write the URDF that assets/ ships: the robot of the ``MSRV1`` defaults."""
    return [write_robot_urdf(MSRV1(), directory)]


def robot_urdf_file(robot: MSRV1, scratch: ScratchDir) -> Path:
    """The URDF to load for ``robot``: the shipped one for the ``MSRV1`` defaults it was written
    from, else one written into ``scratch``."""
    if robot == MSRV1():
        return shipped_assets() / URDF_FILE
    return write_robot_urdf(robot, scratch.path)
