"""The arena of the paper's hardware testbed: the floor ``testbed.flows.saddle.ARENA`` with walls.

The floor spans [0, width] x [0, height] with x right, y up, z out of the
floor (docs/design.md "Units, frames, rates"). Floor and walls are two separate
static bodies so that a wall contact is one ``getContactPoints`` query.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import pybullet as p

from testbed.errors import UsageError
from testbed.flows.base import Box
from testbed.flows.saddle import ARENA

__all__ = ["ArenaSpec", "ArenaBodies", "build_arena"]


@dataclass(frozen=True)
class ArenaSpec:
    """Floor size (m), wall height and thickness (m), and lateral friction coefficients.

    PyBullet multiplies the friction of two touching bodies, so the wheel's
    ``MSRV1.wheel_friction`` times ``floor_friction`` is the tyre's.
    """

    width: float = ARENA.width
    height: float = ARENA.height
    wall_height: float = 0.15
    wall_thickness: float = 0.05
    floor_friction: float = 1.0
    wall_friction: float = 0.5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            low_ok = value >= 0 if f.name.endswith("friction") else value > 0
            if not (isinstance(value, int | float) and math.isfinite(value) and low_ok):
                bound = ">= 0" if f.name.endswith("friction") else "> 0"
                raise UsageError(f"ArenaSpec.{f.name} = {value!r}: must be a finite number {bound}")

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
