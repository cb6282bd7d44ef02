"""The scenario's ``[cameras]`` table as typed settings (docs/design.md "Settings").

Network-wide keys: ``rate`` (Hz), ``marker_size`` (m), ``pixel_noise`` (analytic mode: standard
deviation of each detected corner, px), ``noise`` (rendered modes: sensor noise in grey levels, the
default of every camera), ``min_marker_pixels``. Cameras are either ``[[cameras.units]]`` tables
or, without units, a grid: ``grid`` [columns along x, rows along y] at ``height`` with
``resolution``, each camera centred over its cell, its focal length the longest that keeps its cell
plus ``overlap`` in view at the marker's height (``testbed.cameras.layout``). The grid keys are
None when not given, so that they can be told apart from a layout of units.

Sizes are bounded so that every frame can be rendered in reasonable time: ``rate`` at most 240 Hz
(the physics rate of the shipped arena), ``resolution`` at most 4096 px a side, ``grid`` at most
10 cameras a side.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["CameraUnitSettings", "CameraSettings", "GRID_DEFAULTS"]

GRID_DEFAULTS = {"grid": (2, 2), "height": 3.0, "resolution": (640, 480), "overlap": 0.1}
"""The grid layout's settings where the table leaves them out: 2 x 2 cameras at 3 m."""


@dataclass(frozen=True)
class CameraUnitSettings:
    """One camera of ``[[cameras.units]]``: ``name`` (default cam<k>), ``position`` [x, y, z] m,
    ``yaw`` and ``tilt`` deg, ``resolution`` [w, h] px, ``fov`` (vertical, deg; 45 when neither
    it nor ``focal`` is given) or ``focal`` [fx, fy] px, ``principal`` [cx, cy] px (default the
    image centre), ``distortion`` [k1, k2], ``noise`` (default the network's)."""

    position: tuple[float, float, float]
    name: str | None = None
    yaw: float = 0.0
    tilt: float = 0.0
    resolution: tuple[int, int] = field(default=(640, 480), metadata={"ge": 16, "le": 4096})
    fov: float | None = field(default=None, metadata={"gt": 1, "lt": 170})
    focal: tuple[float, float] | None = field(default=None, metadata={"gt": 0})
    principal: tuple[float, float] | None = None
    distortion: tuple[float, float] = (0.0, 0.0)
    noise: float | None = field(default=None, metadata={"ge": 0})

    def violations(self) -> list[tuple[str, str]]:
        if self.fov is not None and self.focal is not None:
            return [("fov", "give either fov or focal, not both")]
        return []


@dataclass(frozen=True)
class CameraSettings:
    """The camera network (module docstring)."""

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

    def violations(self) -> list[tuple[str, str]]:
        if self.units == ():
            return [("units", "needs at least one camera table")]
        if self.units:
            return [(name, "belongs to the grid layout; with cameras.units give each camera's "
                     "own settings") for name in GRID_DEFAULTS if getattr(self, name) is not None]
        return []

    def grid_value(self, name: str):
        """A grid setting, or its default (``GRID_DEFAULTS``) where the table leaves it out."""
        value = getattr(self, name)
        return GRID_DEFAULTS[name] if value is None else value
