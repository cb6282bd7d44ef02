"""The scenario's camera settings (``testbed.cameras.settings``) made into a ``CameraSetup``.

The grid layout puts each camera over its cell, its image's long side along the cell's long side
and its focal length the longest that keeps its cell plus ``overlap`` in view at the marker's
height. The network must see a whole marker, at ``min_marker_pixels`` or more per side,
everywhere a robot's centre can be (the arena inset by the robot's circumscribed radius);
otherwise the error names the part no camera sees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robots.drive.msrv1 import MSRV1
from testbed.arena.world import ArenaSpec
from testbed.cameras.markers import MarkerSpec
from testbed.cameras.model import Camera, CameraError, CameraNetwork
from testbed.cameras.settings import CameraSettings, CameraUnitSettings

__all__ = ["CameraSetup", "camera_setup", "ROBOT", "ARENA"]

BORDER_PX = 2.0
ROBOT = MSRV1()
ARENA = ArenaSpec()
"""The robot and arena the cameras are laid out for (the arena's defaults)."""


@dataclass(frozen=True)
class CameraSetup:
    """A validated camera network with the markers it looks for, laid out from ``settings``
    (``[cameras]``), which the parts that need them read (the analytic mode its
    ``pixel_noise``, the coverage check its ``min_marker_pixels``)."""

    network: CameraNetwork
    marker: MarkerSpec
    settings: CameraSettings = CameraSettings()

    @property
    def cameras(self) -> tuple[Camera, ...]:
        return self.network.cameras


def _grid(settings: CameraSettings, marker: MarkerSpec) -> list[Camera]:
    cols, rows = settings.grid_value("grid")
    z = settings.grid_value("height")
    width, height = settings.grid_value("resolution")
    overlap = settings.grid_value("overlap")
    dx, dy = ARENA.width / cols, ARENA.height / rows
    depth = z - marker.height
    if depth <= 0:
        raise CameraError(f"{z} m is not above the markers ({marker.height:.3f} m)",
                          key="cameras.height")
    reach = ((dx / 2 + overlap) / depth, (dy / 2 + overlap) / depth)
    usable = (width / 2 - BORDER_PX, height / 2 - BORDER_PX)
    # columns along x (yaw 0) or along y (yaw 90 deg): whichever allows the longer focal length
    f0 = min(usable[0] / reach[0], usable[1] / reach[1])
    f90 = min(usable[0] / reach[1], usable[1] / reach[0])
    yaw = 0.0 if f0 >= f90 else math.pi / 2
    f = max(f0, f90)
    return [Camera(f"cam{r * cols + c}", ((c + 0.5) * dx, (r + 0.5) * dy, z), yaw, 0.0,
                   width, height, f, f, (width - 1) / 2, (height - 1) / 2, noise=settings.noise)
            for r in range(rows) for c in range(cols)]


def _unit(unit: CameraUnitSettings, k: int, noise: float) -> Camera:
    width, height = unit.resolution
    if unit.focal is not None:
        fx, fy = unit.focal
    else:
        fov = 45.0 if unit.fov is None else unit.fov
        fx = fy = (height / 2) / math.tan(math.radians(fov) / 2)
    cx, cy = unit.principal if unit.principal is not None else ((width - 1) / 2,
                                                                 (height - 1) / 2)
    k1, k2 = unit.distortion
    return Camera(unit.name or f"cam{k}", unit.position, math.radians(unit.yaw),
                  math.radians(unit.tilt), width, height, fx, fy, cx, cy, k1, k2,
                  noise if unit.noise is None else unit.noise)


def _blind_tiles(cover, region: tuple[float, float, float, float], tiles: int = 3,
                 listed: int = 4) -> str:
    """The blindest of ``tiles`` x ``tiles`` parts of ``region``, as text."""
    xmin, xmax, ymin, ymax = region
    ix = np.minimum(((cover.points[:, 0] - xmin) / (xmax - xmin) * tiles).astype(int), tiles - 1)
    iy = np.minimum(((cover.points[:, 1] - ymin) / (ymax - ymin) * tiles).astype(int), tiles - 1)
    parts = []
    for i in range(tiles):
        for j in range(tiles):
            inside = (ix == i) & (iy == j)
            blind = float(np.mean(cover.views[inside] == 0))
            if blind > 0:
                x0, x1 = xmin + i * (xmax - xmin) / tiles, xmin + (i + 1) * (xmax - xmin) / tiles
                y0, y1 = ymin + j * (ymax - ymin) / tiles, ymin + (j + 1) * (ymax - ymin) / tiles
                parts.append((blind, f"x {x0:.2f}-{x1:.2f} y {y0:.2f}-{y1:.2f} m "
                                     f"({100 * blind:.0f}% blind)"))
    parts.sort(key=lambda item: -item[0])
    more = f" and {len(parts) - listed} more" if len(parts) > listed else ""
    return ", ".join(text for _, text in parts[:listed]) + more


def _check_coverage(setup: CameraSetup, robot: MSRV1) -> None:
    arena, r = ARENA, robot.circumscribed_radius
    region = (r, arena.width - r, r, arena.height - r)
    cover = setup.network.coverage(region, setup.marker.height, setup.marker.half_diagonal,
                                   margin_px=BORDER_PX)
    blind = cover.views == 0
    if blind.any():
        raise CameraError(f"no camera sees a whole marker on {100 * blind.mean():.0f}% of the "
                          f"floor the robots can reach: {_blind_tiles(cover, region)}; move or "
                          "add cameras or widen their field of view", table="cameras")
    side = cover.scale * setup.marker.marker_size
    worst = int(np.argmin(side))
    least = setup.settings.min_marker_pixels
    if side[worst] < least:
        x, y = cover.points[worst]
        raise CameraError(
            f"the marker spans only {side[worst]:.1f} px at ({x:.2f}, {y:.2f}) in its best "
            f"view, fewer than cameras.min_marker_pixels = {least:g}; bring the cameras "
            "closer, narrow their field of view or use a larger marker", table="cameras")


def camera_setup(settings: CameraSettings | None = None, robot: MSRV1 = ROBOT) -> CameraSetup:
    """The camera network of ``settings`` (the default grid when None), checked to see every
    robot (module docstring); a CameraError of the ``cameras`` key to blame if not
    (docs/design.md "Errors")."""
    settings = settings if settings is not None else CameraSettings()
    try:
        marker = MarkerSpec.on(robot, settings.marker_size)
    except ValueError as err:
        raise CameraError(str(err), key="cameras.marker_size") from None
    try:
        cameras = ([_unit(u, k, settings.noise) for k, u in enumerate(settings.units)]
                   if settings.units else _grid(settings, marker))
        network = CameraNetwork(tuple(cameras), settings.rate)
    except CameraError as err:
        raise CameraError(err.reason, table="cameras") from None
    setup = CameraSetup(network, marker, settings)
    _check_coverage(setup, robot)
    return setup
