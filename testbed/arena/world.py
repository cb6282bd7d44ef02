"""The arena of the paper's hardware testbed: the floor ``testbed.flows.saddle.ARENA`` with walls.

The floor spans [0, width] x [0, height] with x right, y up, z out of the
floor (docs/design.md "Units, frames, rates"). Floor and walls are two separate
static bodies so that a wall contact is one ``getContactPoints`` query.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from testbed.arena.quiet_import import pybullet as p
from testbed.flows.base import Box
from testbed.flows.saddle import ARENA

__all__ = ["ArenaSpec", "ArenaBodies", "build_arena"]


@dataclass(frozen=True)
class ArenaSpec:
    """Floor size (m), wall height and thickness (m), and lateral friction coefficients.

    PyBullet multiplies the friction of two touching bodies, so the wheel's
    ``MSRV1.wheel_friction`` times ``floor_friction`` is the tyre's.
    """

    width: float = field(default=ARENA.width, metadata={"gt": 0})
    height: float = field(default=ARENA.height, metadata={"gt": 0})
    wall_height: float = field(default=0.15, metadata={"gt": 0})
    wall_thickness: float = field(default=0.05, metadata={"gt": 0})
    floor_friction: float = field(default=1.0, metadata={"ge": 0})
    wall_friction: float = field(default=0.5, metadata={"ge": 0})

    @property
    def box(self) -> Box:
        """The floor as a ``Box`` [0, width] x [0, height]."""
        return Box(0.0, self.width, 0.0, self.height)


@dataclass(frozen=True)
class ArenaBodies:
    """PyBullet body ids of the arena in one physics client."""

    floor: int
    walls: int


def build_arena(spec: ArenaSpec, client: int) -> ArenaBodies:
    """Create the floor (an infinite plane, drawn as the arena's rectangle) and four walls."""
    w, h, t, z = spec.width, spec.height, spec.wall_thickness, spec.wall_height
    plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client)
    floor_look = p.createVisualShape(
        p.GEOM_BOX, halfExtents=[w / 2, h / 2, 0.0005], rgbaColor=[0.82, 0.82, 0.80, 1],
        visualFramePosition=[w / 2, h / 2, -0.0005], physicsClientId=client,
    )
    floor = p.createMultiBody(0, plane, floor_look, physicsClientId=client)
    # inner faces on x = 0, x = w, y = 0, y = h; the long walls cover the corners
    centres = [[-t / 2, h / 2, z / 2], [w + t / 2, h / 2, z / 2],
               [w / 2, -t / 2, z / 2], [w / 2, h + t / 2, z / 2]]
    halves = [[t / 2, h / 2 + t, z / 2], [t / 2, h / 2 + t, z / 2],
              [w / 2, t / 2, z / 2], [w / 2, t / 2, z / 2]]
    shape = p.createCollisionShapeArray(
        [p.GEOM_BOX] * 4, halfExtents=halves, collisionFramePositions=centres,
        physicsClientId=client,
    )
    look = p.createVisualShapeArray(
        [p.GEOM_BOX] * 4, halfExtents=halves, visualFramePositions=centres,
        rgbaColors=[[0.45, 0.35, 0.25, 1]] * 4, physicsClientId=client,
    )
    walls = p.createMultiBody(0, shape, look, physicsClientId=client)
    p.changeDynamics(floor, -1, lateralFriction=spec.floor_friction, physicsClientId=client)
    p.changeDynamics(walls, -1, lateralFriction=spec.wall_friction, physicsClientId=client)
    return ArenaBodies(floor=floor, walls=walls)
