"""The PyBullet arena: the robot's URDF, the floor and walls, and fault episodes."""

from testbed.arena.assets import PLATE_LINK, robot_urdf, write_robot_urdf
from testbed.arena.faults import EpisodeTracker, FaultLimits, StuckDetector
from testbed.arena.world import ArenaBodies, ArenaSpec, build_arena

__all__ = [
    "PLATE_LINK",
    "robot_urdf",
    "write_robot_urdf",
    "EpisodeTracker",
    "FaultLimits",
    "StuckDetector",
    "ArenaBodies",
    "ArenaSpec",
    "build_arena",
]
