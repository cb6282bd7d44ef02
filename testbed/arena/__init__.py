"""The PyBullet arena: the robot's URDF, the floor and the walls."""

from testbed.arena.assets import PLATE_LINK, robot_urdf, write_robot_urdf
from testbed.arena.world import ArenaBodies, ArenaSpec, build_arena

__all__ = [
    "PLATE_LINK",
    "robot_urdf",
    "write_robot_urdf",
    "ArenaBodies",
    "ArenaSpec",
    "build_arena",
]
