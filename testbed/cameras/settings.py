"""The scenario's ``[cameras]`` table as typed settings (docs/design.md "Settings").

Network-wide keys: ``rate`` (Hz), ``marker_size`` (m), ``pixel_noise`` (analytic mode: standard
deviation of each detected corner, px), ``noise`` (rendered modes: sensor noise in grey levels, the
default of every camera), ``min_marker_pixels``. Cameras are either ``[[cameras.units]]`` tables
or, without units, a grid: ``grid`` [columns along x, rows along y] at ``height`` with
``resolution``, each camera centred over its cell, its focal length the longest that keeps its cell
plus ``overlap`` in view at the marker's height (``testbed.cameras.layout``). The grid keys are
None when not given, so that they can be told apart from a layout of units.

The cameras those keys describe are the nominal ones (the lab's drawing and the lens's data
sheet). Each camera's true parameters, which the renderers use, are the nominal ones moved by
errors drawn uniformly within ``[cameras.tolerance]`` (seeded by its ``seed``: the cameras are
hardware, the same whatever the run's seed); the localizer knows only ``calibration`` (a
``calibration.json`` that ``testbed calibrate`` wrote) or, without one, the nominal parameters
(docs/cameras.md "Calibration"). The default tolerances are zero: true = nominal.

Sizes are bounded so that every frame can be rendered in reasonable time: ``rate`` at most 240 Hz
(the physics rate of the shipped arena), ``resolution`` at most 4096 px a side, ``grid`` at most
10 cameras a side.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["CameraUnitSettings", "CameraSettings", "CameraTolerances", "GRID_DEFAULTS",
           "DISTORTION_LENGTHS"]

DISTORTION_LENGTHS = (2, 4, 5)
"""Lengths of a ``distortion`` list: (k1, k2), (k1, k2, p1, p2) or OpenCV's (k1, k2, p1, p2, k3)."""


def _distortion_violations(values: tuple[float, ...]) -> list[tuple[str, str]]:
    if len(values) not in DISTORTION_LENGTHS:
        return [("distortion", "needs 2, 4 or 5 values "
                 f"(k1, k2[, p1, p2[, k3]]), got {len(values)}")]
    return []

GRID_DEFAULTS = {"grid": (2, 2), "height": 3.0, "resolution": (640, 480), "overlap": 0.1}
"""The grid layout's settings where the table leaves them out: 2 x 2 cameras at 3 m."""


@dataclass(frozen=True)
class CameraUnitSettings:
    """One camera of ``[[cameras.units]]``: ``name`` (default cam<k>), ``position`` [x, y, z] m,
    ``yaw`` and ``tilt`` deg, ``resolution`` [w, h] px, ``fov`` (vertical, deg; 45 when neither
    it nor ``focal`` is given) or ``focal`` [fx, fy] px, ``principal`` [cx, cy] px (default the
    image centre), ``distortion`` [k1, k2[, p1, p2[, k3]]] (default the network's), ``noise``
    (default the network's)."""

    position: tuple[float, float, float]
    name: str | None = None
    yaw: float = 0.0
    tilt: float = 0.0
    resolution: tuple[int, int] = field(default=(640, 480), metadata={"ge": 16, "le": 4096})
    fov: float | None = field(default=None, metadata={"gt": 1, "lt": 170})
    focal: tuple[float, float] | None = field(default=None, metadata={"gt": 0})
    principal: tuple[float, float] | None = None
    distortion: tuple[float, ...] | None = None
    noise: float | None = field(default=None, metadata={"ge": 0})

    def violations(self) -> list[tuple[str, str]]:
        if self.fov is not None and self.focal is not None:
            return [("fov", "give either fov or focal, not both")]
        return _distortion_violations(self.distortion) if self.distortion is not None else []


@dataclass(frozen=True)
class CameraTolerances:
    """``[cameras.tolerance]``: each camera's true parameters lie within +- these of the nominal
    ones, drawn uniformly: ``focal`` (relative, both focal lengths by one factor),
    ``aspect`` (relative, fy against fx), ``principal`` (px, each coordinate), ``distortion``
    (each of k1, k2, p1, p2, k3), ``position`` (m, each axis), ``angle`` (deg, each of yaw,
    tilt and lean), ``gain`` (relative exposure); ``seed`` draws them."""

    focal: float = field(default=0.0, metadata={"ge": 0, "le": 0.5})
    aspect: float = field(default=0.0, metadata={"ge": 0, "le": 0.1})
    principal: float = field(default=0.0, metadata={"ge": 0, "le": 100})
    distortion: tuple[float, float, float, float, float] = field(
        default=(0.0, 0.0, 0.0, 0.0, 0.0), metadata={"ge": 0, "le": 1})
    position: float = field(default=0.0, metadata={"ge": 0, "le": 0.5})
    angle: float = field(default=0.0, metadata={"ge": 0, "le": 10})
    gain: float = field(default=0.0, metadata={"ge": 0, "lt": 1})
    seed: int = field(default=0, metadata={"ge": 0})

    @property
    def zero(self) -> bool:
        return not any((self.focal, self.aspect, self.principal, *self.distortion,
                        self.position, self.angle, self.gain))


@dataclass(frozen=True)
class CameraSettings:
    """The camera network (module docstring); ``distortion`` and ``gain`` (exposure) are
    every camera's nominal lens and exposure unless a unit gives its own ``distortion``."""

    rate: float = field(default=30.0, metadata={"gt": 0, "le": 240})
    marker_size: float = field(default=0.085, metadata={"gt": 0})
    noise: float = field(default=2.0, metadata={"ge": 0})
    pixel_noise: float = field(default=0.0, metadata={"ge": 0})
    min_marker_pixels: float = field(default=12.0, metadata={"gt": 0})
    grid: tuple[int, int] | None = field(default=None, metadata={"ge": 1, "le": 10})
    height: float | None = field(default=None, metadata={"gt": 0})
    resolution: tuple[int, int] | None = field(default=None, metadata={"ge": 16, "le": 4096})
    overlap: float | None = field(default=None, metadata={"ge": 0})
    units: tuple[CameraUnitSettings, ...] | None = None
    distortion: tuple[float, ...] = (0.0, 0.0)
    gain: float = field(default=1.0, metadata={"gt": 0})
    tolerance: CameraTolerances = CameraTolerances()
    calibration: str | None = field(default=None, metadata={"data_file": True})

    def violations(self) -> list[tuple[str, str]]:
        if self.units == ():
            return [("units", "needs at least one camera table")]
        if _distortion_violations(self.distortion):
            return _distortion_violations(self.distortion)
        if self.units:
            return [(name, "belongs to the grid layout; with cameras.units give each camera's "
                     "own settings") for name in GRID_DEFAULTS if getattr(self, name) is not None]
        return []

    def grid_value(self, name: str):
        """A grid setting, or its default (``GRID_DEFAULTS``) where the table leaves it out."""
        value = getattr(self, name)
        return GRID_DEFAULTS[name] if value is None else value
