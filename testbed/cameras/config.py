"""The scenario's ``[cameras]`` table, validated into a ``CameraSetup``.

Network-wide keys: ``rate`` (Hz, 30), ``marker_size`` (m, 0.085), ``pixel_noise``
(analytic mode: standard deviation of each detected corner, px, 0.0),
``noise`` (rendered modes: sensor noise in grey levels, 2.0, the default of
every camera), ``min_marker_pixels`` (12). Cameras are either ``[[cameras.units]]`` tables
(``name``, ``position`` [x, y, z] m, ``yaw`` and ``tilt`` deg, ``resolution``
[w, h] px, ``fov`` vertical deg or ``focal`` [fx, fy] px, ``principal``
[cx, cy] px, ``distortion`` [k1, k2], ``noise``) or, without units, a grid:
``grid`` [columns along x, rows along y] ([2, 2]) at ``height`` (3 m) with
``resolution`` ([640, 480]), each camera centred over its cell, its image's
long side along the cell's long side and its focal length the longest that
keeps its cell plus ``overlap`` (0.1 m) in view at the marker's height.

The network must see a whole marker, at ``min_marker_pixels`` or more per
side, everywhere a robot's centre can be (the arena inset by the robot's
circumscribed radius); otherwise the error names the part no camera sees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robots.drive.msrv1 import MSRV1
from testbed.arena.world import ArenaSpec
from testbed.cameras.markers import MarkerSpec
from testbed.cameras.model import Camera, CameraError, CameraNetwork
from testbed.errors import UsageError
from testbed.settings.scenario import _Table

__all__ = ["CameraSetup", "camera_setup", "ROBOT", "ARENA"]

BORDER_PX = 2.0
GRID_KEYS = ("grid", "height", "resolution", "overlap")
ROBOT = MSRV1()
ARENA = ArenaSpec()
"""The robot and arena the cameras are laid out for (the arena's defaults)."""


@dataclass(frozen=True)
class CameraSetup:
    """A validated camera network with the markers it looks for and its noise."""

    network: CameraNetwork
    marker: MarkerSpec
    pixel_noise: float = 0.0
    min_marker_pixels: float = 12.0

    @property
    def cameras(self) -> tuple[Camera, ...]:
        return self.network.cameras


def _grid(t: _Table, noise: float, marker: MarkerSpec) -> list[Camera]:
    value = t.get("grid", list, [2, 2])
    if not (len(value) == 2 and all(isinstance(v, int) and v >= 1 for v in value)):
        raise t._fail("grid", f"expected [columns, rows] of whole numbers >= 1, got {value!r}")
    cols, rows = value
    z = t.get("height", float, 3.0, positive=True)
    width, height = _resolution(t)
    overlap = t.get("overlap", float, 0.1, nonneg=True)
    dx, dy = ARENA.width / cols, ARENA.height / rows
    depth = z - marker.height
    if depth <= 0:
        raise t._fail("height", f"{z} m is not above the markers ({marker.height:.3f} m)")
    reach = ((dx / 2 + overlap) / depth, (dy / 2 + overlap) / depth)
    usable = (width / 2 - BORDER_PX, height / 2 - BORDER_PX)
    # columns along x (yaw 0) or along y (yaw 90 deg): whichever allows the longer focal length
    f0 = min(usable[0] / reach[0], usable[1] / reach[1])
    f90 = min(usable[0] / reach[1], usable[1] / reach[0])
    yaw = 0.0 if f0 >= f90 else math.pi / 2
    f = max(f0, f90)
    return [Camera(f"cam{r * cols + c}", ((c + 0.5) * dx, (r + 0.5) * dy, z), yaw, 0.0,
                   width, height, f, f, (width - 1) / 2, (height - 1) / 2, noise=noise)
            for r in range(rows) for c in range(cols)]


def _resolution(t: _Table) -> tuple[int, int]:
    value = t.get("resolution", list, [640, 480])
    if not (len(value) == 2 and all(isinstance(v, int) and v >= 16 for v in value)):
        raise t._fail("resolution", f"expected [width, height] in whole pixels >= 16, got "
                      f"{value!r}")
    return int(value[0]), int(value[1])


def _unit(t: _Table, k: int, noise: float) -> Camera:
    name = t.get("name", str, f"cam{k}")
    position = t.floats("position", 3)
    width, height = _resolution(t)
    if "focal" in t.data and "fov" in t.data:
        raise t._fail("fov", "give either fov or focal, not both")
    if "focal" in t.data:
        fx, fy = t.floats("focal", 2)
    else:
        fov = t.get("fov", float, 45.0)
        if not 1.0 < fov < 170.0:
            raise t._fail("fov", f"{fov} deg must be in (1, 170)")
        fx = fy = (height / 2) / math.tan(math.radians(fov) / 2)
    cx, cy = t.floats("principal", 2, [(width - 1) / 2, (height - 1) / 2])
    k1, k2 = t.floats("distortion", 2, [0.0, 0.0])
    camera = Camera(name, position, math.radians(t.get("yaw", float, 0.0)),
                    math.radians(t.get("tilt", float, 0.0)), width, height, fx, fy, cx, cy,
                    k1, k2, t.get("noise", float, noise, nonneg=True))
    t.done()
    return camera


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


def _check_coverage(setup: CameraSetup, robot: MSRV1, where: str) -> None:
    arena, r = ARENA, robot.circumscribed_radius
    region = (r, arena.width - r, r, arena.height - r)
    cover = setup.network.coverage(region, setup.marker.height, setup.marker.half_diagonal,
                                   margin_px=BORDER_PX)
    blind = cover.views == 0
    if blind.any():
        raise UsageError(f"{where}: no camera sees a whole marker on {100 * blind.mean():.0f}% "
                         f"of the floor the robots can reach: {_blind_tiles(cover, region)}; "
                         "move or add cameras or widen their field of view")
    side = cover.scale * setup.marker.marker_size
    worst = int(np.argmin(side))
    if side[worst] < setup.min_marker_pixels:
        x, y = cover.points[worst]
        raise UsageError(
            f"{where}: the marker spans only {side[worst]:.1f} px at ({x:.2f}, {y:.2f}) in its "
            f"best view, fewer than cameras.min_marker_pixels = {setup.min_marker_pixels:g}; "
            "bring the cameras closer, narrow their field of view or use a larger marker")


def camera_setup(table: dict, source: str, robot: MSRV1 = ROBOT) -> CameraSetup:
    """Validate a ``[cameras]`` table (see the module docstring); errors name file and key."""
    t = _Table(table, "cameras", source)
    try:
        marker = MarkerSpec.on(robot, t.get("marker_size", float, 0.085, positive=True))
    except ValueError as err:
        raise t._fail("marker_size", str(err)) from None
    noise = t.get("noise", float, 2.0, nonneg=True)
    rate = t.get("rate", float, 30.0, positive=True)
    pixel_noise = t.get("pixel_noise", float, 0.0, nonneg=True)
    min_pixels = t.get("min_marker_pixels", float, 12.0, positive=True)
    try:
        if "units" in t.data:
            mixed = sorted(set(GRID_KEYS) & set(t.data))
            if mixed:
                raise t._fail(mixed[0], "belongs to the grid layout; with cameras.units give "
                              "each camera's own settings")
            units = t.get("units", list)
            if not units:
                raise t._fail("units", "needs at least one camera table")
            cameras = [_unit(_Table(u, f"cameras.units[{k}]", source), k, noise)
                       for k, u in enumerate(units)]
        else:
            cameras = _grid(t, noise, marker)
        network = CameraNetwork(tuple(cameras), rate)
    except CameraError as err:
        raise UsageError(f"{source}: [cameras] {err}") from None
    t.used |= set(GRID_KEYS)
    t.done()
    setup = CameraSetup(network, marker, pixel_noise, min_pixels)
    _check_coverage(setup, robot, f"{source}: [cameras]")
    return setup
