"""The PyBullet arena: the robot's URDF and the shipped assets, the floor and the walls."""

from testbed.arena.assets import (
    PLATE_LINK,
    URDF_FILE,
    ScratchDir,
    robot_urdf,
    robot_urdf_file,
    shipped_assets,
    write_robot_urdf,
)
from testbed.arena.world import ArenaBodies, ArenaSpec, build_arena

__all__ = [
    "PLATE_LINK",
    "URDF_FILE",
    "ScratchDir",
    "robot_urdf",
    "robot_urdf_file",
    "shipped_assets",
    "write_robot_urdf",
    "ArenaBodies",
    "ArenaSpec",
    "build_arena",
]
