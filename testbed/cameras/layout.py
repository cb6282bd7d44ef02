"""The scenario's camera settings (``testbed.cameras.settings``) made into a ``CameraSetup``.

The grid layout puts each camera over its cell, its image's long side along the cell's long side
and its focal length the longest that keeps its cell plus ``overlap`` in view at the marker's
height. The network must see a whole marker, at ``min_marker_pixels`` or more per side,
everywhere a robot's centre can be (the arena inset by the robot's circumscribed radius);
otherwise the error names the part no camera sees.

The cameras laid out so are the nominal ones. Their true parameters (the renderers') are the
nominal ones moved by errors drawn within ``[cameras.tolerance]``; the localizer's are those of
the ``calibration`` file, or the nominal ones without one (docs/cameras.md "Calibration").
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from robots.drive.msrv1 import MSRV1
from testbed.arena.world import ArenaSpec
from testbed.cameras.markers import MarkerSpec
from testbed.cameras.model import Camera, CameraError, CameraNetwork
from testbed.cameras.settings import CameraSettings, CameraTolerances, CameraUnitSettings

__all__ = ["CameraSetup", "camera_setup", "true_cameras", "nominal_cameras", "ROBOT",
           "ARENA"]

BORDER_PX = 2.0
ROBOT = MSRV1()
ARENA = ArenaSpec()
"""The robot and arena the cameras are laid out for (the arena's defaults)."""


@dataclass(frozen=True)
class CameraSetup:
    """A validated camera network with the markers it looks for, laid out from ``settings``
    (``[cameras]``), which the parts that need them read (the analytic mode its
    ``pixel_noise``, the coverage check its ``min_marker_pixels``). ``network`` is what the
    localizer knows of the cameras (calibrated, or nominal: ``parameters`` says which),
    ``truth`` the cameras the renderers draw through (``network`` when None: a network built
    by hand, whose cameras are what they were said to be)."""

    network: CameraNetwork
    marker: MarkerSpec
    settings: CameraSettings = CameraSettings()
    truth: CameraNetwork | None = None
    parameters: str = "nominal"

    @property
    def cameras(self) -> tuple[Camera, ...]:
        """The cameras as the localizer knows them."""
        return self.network.cameras

    @property
    def true_cameras(self) -> tuple[Camera, ...]:
        """The cameras as they are: what the renderers and the analytic mode see through."""
        return (self.truth or self.network).cameras


def _lens(values: tuple[float, ...]) -> dict[str, float]:
    k1, k2, p1, p2, k3 = (tuple(values) + (0.0, 0.0, 0.0))[:5]
    return {"k1": k1, "k2": k2, "p1": p1, "p2": p2, "k3": k3}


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
                   width, height, f, f, (width - 1) / 2, (height - 1) / 2, noise=settings.noise,
                   gain=settings.gain, **_lens(settings.distortion))
            for r in range(rows) for c in range(cols)]


def _unit(unit: CameraUnitSettings, k: int, settings: CameraSettings) -> Camera:
    width, height = unit.resolution
    if unit.focal is not None:
        fx, fy = unit.focal
    else:
        fov = 45.0 if unit.fov is None else unit.fov
        fx = fy = (height / 2) / math.tan(math.radians(fov) / 2)
    cx, cy = unit.principal if unit.principal is not None else ((width - 1) / 2,
                                                                 (height - 1) / 2)
    lens = _lens(settings.distortion if unit.distortion is None else unit.distortion)
    return Camera(unit.name or f"cam{k}", unit.position, math.radians(unit.yaw),
                  math.radians(unit.tilt), width, height, fx, fy, cx, cy,
                  noise=settings.noise if unit.noise is None else unit.noise,
                  gain=settings.gain, **lens)


def true_cameras(nominal: tuple[Camera, ...], tolerance: CameraTolerances
                 ) -> tuple[Camera, ...]:
    """The cameras as built: each of ``nominal``'s parameters moved by an error drawn uniformly
    within +- its ``tolerance`` (seeded by ``tolerance.seed``, camera by camera in order)."""
    if tolerance.zero:
        return nominal
    rng = np.random.default_rng(tolerance.seed)
    out = []
    for cam in nominal:
        u = rng.uniform(-1.0, 1.0, 17)
        scale = 1 + tolerance.focal * u[0]
        fy = cam.fy * scale * (1 + tolerance.aspect * u[1])
        lens = cam.distortion + np.asarray(tolerance.distortion) * u[4:9]
        position = tuple(float(v) for v in np.asarray(cam.position)
                         + tolerance.position * u[9:12])
        yaw, tilt, lean = np.radians(tolerance.angle) * u[12:15]
        out.append(dataclasses.replace(
            cam, fx=cam.fx * scale, fy=fy, cx=cam.cx + tolerance.principal * u[2],
            cy=cam.cy + tolerance.principal * u[3], position=position, yaw=cam.yaw + yaw,
            tilt=cam.tilt + tilt, lean=cam.lean + lean,
            gain=cam.gain * (1 + tolerance.gain * u[15]),
            **_lens(tuple(float(v) for v in lens))))
    return tuple(out)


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


def nominal_cameras(settings: CameraSettings, marker: MarkerSpec) -> tuple[Camera, ...]:
    """The cameras ``settings`` lay out, as drawn and specified (module docstring)."""
    try:
        cameras = ([_unit(u, k, settings) for k, u in enumerate(settings.units)]
                   if settings.units else _grid(settings, marker))
        return CameraNetwork(tuple(cameras), settings.rate).cameras
    except CameraError as err:
        raise CameraError(err.reason, table="cameras") from None


def camera_setup(settings: CameraSettings | None = None, robot: MSRV1 = ROBOT) -> CameraSetup:
    """The camera network of ``settings`` (the default grid when None), checked to see every
    robot (module docstring); a CameraError of the ``cameras`` key to blame if not
    (docs/design.md "Errors"). The localizer's cameras are the ``calibration``'s, else the
    nominal ones; the true ones are drawn within the tolerances."""
    from testbed.cameras.calibration_file import check_matches, read_calibration

    settings = settings if settings is not None else CameraSettings()
    try:
        marker = MarkerSpec.on(robot, settings.marker_size)
    except ValueError as err:
        raise CameraError(str(err), key="cameras.marker_size") from None
    nominal = nominal_cameras(settings, marker)
    try:
        truth = CameraNetwork(true_cameras(nominal, settings.tolerance), settings.rate)
    except CameraError as err:
        raise CameraError(f"a camera drawn within the tolerances is impossible: {err.reason}",
                          table="cameras.tolerance") from None
    known, parameters = nominal, "nominal"
    if settings.calibration is not None:
        known = check_matches(read_calibration(settings.calibration), nominal,
                              settings.calibration)
        parameters = f"calibration {settings.calibration}"
    # the layout as drawn must see the floor (what a calibration believes cannot make it blind)
    _check_coverage(CameraSetup(CameraNetwork(nominal, settings.rate), marker, settings), robot)
    return CameraSetup(CameraNetwork(known, settings.rate), marker, settings, truth, parameters)
