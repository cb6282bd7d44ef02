"""ArUco markers on the robots' top plates and the pose they encode (docs/cameras.md "Markers").

Robot i carries marker id i of ``cv2.aruco.DICT_4X4_50``, centred on its top
plate, the marker's top edge facing the robot's heading (body +x) and its
left edge the robot's left (body +y). The plate texture is the marker on
white, as large as the plate; PyBullet draws it on an OBJ quad whose UVs map
the whole texture onto the plate (a box's UV mapping shows only part of it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from robots.drive.msrv1 import MSRV1

__all__ = ["MarkerSpec", "MAX_MARKERS", "dictionary", "plate_texture", "write_marker_assets",
           "QUAD_FILE", "texture_file", "marker_corners", "pose_from_corners", "MARKER_LIFT"]

DICTIONARY = cv2.aruco.DICT_4X4_50
MAX_MARKERS = 50
MARKER_LIFT = 5e-4
"""Height (m) of the marker quad above the plate, so that renderers never mix the two."""
TEXTURE_PIXELS = 400
QUAD_FILE = "marker_quad.obj"


def dictionary() -> cv2.aruco.Dictionary:
    return cv2.aruco.getPredefinedDictionary(DICTIONARY)


@dataclass(frozen=True)
class MarkerSpec:
    """``marker_size``: side (m) of the marker's black square; ``plate_size``: side (m) of
    the white plate texture around it; ``height``: of the marker face above the floor (m)."""

    marker_size: float
    plate_size: float
    height: float

    def __post_init__(self) -> None:
        if not (0 < self.marker_size < self.plate_size):
            raise ValueError(f"marker_size = {self.marker_size!r} m must be > 0 and smaller "
                             f"than the top plate ({self.plate_size} m)")
        if not self.height >= 0:
            raise ValueError(f"marker height = {self.height!r} m must be >= 0")

    @classmethod
    def on(cls, robot: MSRV1, marker_size: float) -> MarkerSpec:
        return cls(marker_size, robot.plate_size, robot.plate_top_height + MARKER_LIFT)

    def same_assets(self, other: MarkerSpec) -> bool:
        """Whether ``write_marker_assets`` writes the same files for both markers: the height
        enters none of them."""
        return (self.marker_size, self.plate_size) == (other.marker_size, other.plate_size)

    @property
    def half_diagonal(self) -> float:
        """Radius (m) of the disk that holds the plate at any heading."""
        return self.plate_size / math.sqrt(2)


def plate_texture(marker_id: int, spec: MarkerSpec, pixels: int = TEXTURE_PIXELS) -> np.ndarray:
    """(pixels, pixels) uint8: the marker on white; row 0 faces the heading (body +x),
    column 0 the robot's left (body +y)."""
    if not 0 <= marker_id < MAX_MARKERS:
        raise ValueError(f"marker id {marker_id} outside DICT_4X4_50's 0..{MAX_MARKERS - 1}")
    side = int(round(pixels * spec.marker_size / spec.plate_size))
    side += (pixels - side) % 2  # equal white margins keep the marker centred exactly
    texture = np.full((pixels, pixels), 255, dtype=np.uint8)
    margin = (pixels - side) // 2
    texture[margin:margin + side, margin:margin + side] = \
        cv2.aruco.generateImageMarker(dictionary(), marker_id, side)
    return texture


def _quad_obj(plate_size: float) -> str:
    """A square of ``plate_size`` in the body's xy plane facing +z; texture v = 1 (its top
    row) at body +x and u = 0 (its left column) at body +y."""
    h = plate_size / 2
    corners = [(h, h), (-h, h), (-h, -h), (h, -h)]
    lines = ["# marker plate quad, explicit UVs"]
    lines += [f"v {x:.9g} {y:.9g} 0" for x, y in corners]
    lines += [f"vt {(h - y) / plate_size:.9g} {(x + h) / plate_size:.9g}" for x, y in corners]
    lines += ["vn 0 0 1", "f 1/1/1 2/2/1 3/3/1", "f 1/1/1 3/3/1 4/4/1"]
    return "\n".join(lines) + "\n"


def texture_file(marker_id: int) -> str:
    """The file name of marker ``marker_id``'s plate texture."""
    return f"marker_{marker_id}.png"


def write_marker_assets(directory: str | Path, n_robots: int, spec: MarkerSpec,
                        pixels: int = TEXTURE_PIXELS) -> tuple[Path, list[Path]]:
    """Write ``marker_quad.obj`` and ``marker_<id>.png`` (``pixels`` square, area-averaged
    from the full-resolution texture) for ids 0..n_robots - 1."""
    directory = Path(directory)
    quad = directory / QUAD_FILE
    quad.write_text(_quad_obj(spec.plate_size))
    textures = []
    for i in range(n_robots):
        path = directory / texture_file(i)
        texture = cv2.resize(plate_texture(i, spec), (pixels, pixels),
                             interpolation=cv2.INTER_AREA)
        cv2.imwrite(str(path), texture)
        textures.append(path)
    return quad, textures


def marker_corners(poses: np.ndarray, spec: MarkerSpec) -> np.ndarray:
    """(N, 4, 3) world corners of the markers of robots at ``poses`` (N, 3), in ArUco's
    order: top-left, top-right, bottom-right, bottom-left of the marker image."""
    m = spec.marker_size / 2
    body = np.array([[m, m], [m, -m], [-m, -m], [-m, m]])
    poses = np.asarray(poses, dtype=float)
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    xy = poses[:, None, :2] + np.einsum("nij,kj->nki", rot, body)
    return np.concatenate([xy, np.full(xy.shape[:-1] + (1,), spec.height)], -1)


def pose_from_corners(corners: np.ndarray) -> np.ndarray:
    """Poses (..., 3) from marker corners (..., 4, 2) on the floor plane (ArUco order): the
    centre is their mean; the heading is that of (top - bottom) + rot90(right - left)."""
    c = np.asarray(corners, dtype=float)
    forward = c[..., 0, :] + c[..., 1, :] - c[..., 2, :] - c[..., 3, :]
    right = c[..., 1, :] + c[..., 2, :] - c[..., 0, :] - c[..., 3, :]
    hx, hy = forward[..., 0] - right[..., 1], forward[..., 1] + right[..., 0]
    centre = c.mean(axis=-2)
    return np.concatenate([centre, np.arctan2(hy, hx)[..., None]], -1)
