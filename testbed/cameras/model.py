"""Calibrated overhead pinhole cameras and the network they form (docs/cameras.md "Cameras").

Frames: the world is the arena's (x right, y up, z out of the floor, metres);
a camera's frame is OpenCV's (x along image columns, y along image rows, z
along the optical axis); pixel coordinates put the centre of pixel (0, 0) at
(0, 0). A nadir camera with ``yaw`` = 0 sees the arena like a map with +y up
the image; ``yaw`` turns the image's column axis to (cos yaw, sin yaw) on
the floor, ``tilt`` turns the optical axis about the column axis and ``lean``
about the row axis (a mounting error; any rotation near nadir is a yaw, tilt and
lean, ``mounting_angles``).

Lens: OpenCV's radial and tangential model on normalized coordinates (x, y),
r^2 = x^2 + y^2: x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2),
y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y, inverted by
fixed-point iteration as ``cv2.undistortPoints`` does.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from testbed.errors import InputError

__all__ = ["Camera", "CameraError", "CameraNetwork", "Coverage", "mounting_angles"]

UNDISTORT_ITERATIONS = 40
UNDISTORT_TOLERANCE = 1e-13
"""The fixed-point iteration stops once no coordinate moves by more (normalized units)."""
FEW_POINTS = 64
"""Up to this many points are undistorted in Python floats, more as arrays."""


class CameraError(InputError):
    """An impossible camera or a camera set that does not cover the arena (docs/design.md
    "Errors")."""


@dataclass(frozen=True)
class Camera:
    """One camera: ``position`` (x, y, z) of the optical centre (m), ``yaw``,
    ``tilt`` and ``lean`` (rad), image ``width`` x ``height`` (px), focal lengths ``fx``,
    ``fy`` and principal point ``cx``, ``cy`` (px), distortion ``k1``, ``k2``, ``p1``,
    ``p2``, ``k3`` (OpenCV's), sensor ``noise`` (standard deviation in grey levels of
    rendered frames) and ``gain`` (exposure: rendered grey levels are scaled by it)."""

    name: str
    position: tuple[float, float, float]
    yaw: float
    tilt: float
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    k1: float = 0.0
    k2: float = 0.0
    noise: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    k3: float = 0.0
    lean: float = 0.0
    gain: float = 1.0

    def __post_init__(self) -> None:
        numbers = {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy,
                   "k1": self.k1, "k2": self.k2, "p1": self.p1, "p2": self.p2, "k3": self.k3,
                   "noise": self.noise, "gain": self.gain, "yaw": self.yaw, "tilt": self.tilt,
                   "lean": self.lean, **dict(zip("xyz", self.position, strict=True))}
        for key, value in numbers.items():
            if not math.isfinite(value):
                raise CameraError(f"camera {self.name!r}: {key} = {value!r} must be finite")
        if not (isinstance(self.width, int) and isinstance(self.height, int)
                and self.width >= 16 and self.height >= 16):
            raise CameraError(f"camera {self.name!r}: resolution {self.width} x {self.height} "
                              "must be whole pixels, at least 16 x 16")
        if self.fx <= 0 or self.fy <= 0:
            raise CameraError(f"camera {self.name!r}: focal lengths must be > 0 px")
        if self.noise < 0:
            raise CameraError(f"camera {self.name!r}: noise = {self.noise} must be >= 0")
        if self.gain <= 0:
            raise CameraError(f"camera {self.name!r}: gain = {self.gain} must be > 0")
        for key in ("tilt", "lean"):
            if not abs(getattr(self, key)) < math.radians(60):
                raise CameraError(f"camera {self.name!r}: {key} = "
                                  f"{math.degrees(getattr(self, key)):.3g} deg must be within "
                                  "+-60 deg of straight down")
        corner = np.array([[-self.cx / self.fx, -self.cy / self.fy],
                           [(self.width - 1 - self.cx) / self.fx,
                            (self.height - 1 - self.cy) / self.fy]])
        r2 = float(np.max(np.sum(corner**2, axis=1))) * 1.5
        # the lens map r -> r (1 + k1 r^2 + k2 r^4 + k3 r^6) must be increasing over the image
        if min(1 + 3 * self.k1 * s + 5 * self.k2 * s * s + 7 * self.k3 * s**3
               for s in np.linspace(0, r2, 64)) <= 0.05:
            raise CameraError(f"camera {self.name!r}: distortion k1 = {self.k1}, k2 = {self.k2}, "
                              f"k3 = {self.k3} folds the image over (the radial map is not "
                              "increasing)")

    @functools.cached_property
    def rotation(self) -> np.ndarray:
        """(3, 3) camera-to-world rotation: its columns are the camera axes in the world
        (computed once: every projection of every frame uses it)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        nadir = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])
        ct, st = math.cos(self.tilt), math.sin(self.tilt)
        rotation = nadir @ np.array([[1.0, 0.0, 0.0], [0.0, ct, -st], [0.0, st, ct]])
        if self.lean != 0:
            cl, sl = math.cos(self.lean), math.sin(self.lean)
            rotation = rotation @ np.array([[cl, 0.0, sl], [0.0, 1.0, 0.0], [-sl, 0.0, cl]])
        rotation.setflags(write=False)
        return rotation

    @property
    def intrinsics(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def distortion(self) -> np.ndarray:
        """(5,) OpenCV's distortion coefficients (k1, k2, p1, p2, k3)."""
        return np.array([self.k1, self.k2, self.p1, self.p2, self.k3])

    @property
    def distorted(self) -> bool:
        return any((self.k1, self.k2, self.p1, self.p2, self.k3))

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) in the camera frame (..., 3)."""
        return (np.asarray(points, dtype=float) - np.asarray(self.position)) @ self.rotation

    def _radial_tangential(self, normalized: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The radial factor (..., 1) and tangential shift (..., 2) at ``normalized``."""
        x, y = normalized[..., 0], normalized[..., 1]
        r2 = x * x + y * y
        radial = 1 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
        shift = np.stack([2 * self.p1 * x * y + self.p2 * (r2 + 2 * x * x),
                          self.p1 * (r2 + 2 * y * y) + 2 * self.p2 * x * y], -1)
        return radial[..., None], shift

    def distort(self, normalized: np.ndarray) -> np.ndarray:
        if not self.distorted:
            return normalized
        radial, shift = self._radial_tangential(normalized)
        return normalized * radial + shift

    def undistort(self, distorted: np.ndarray) -> np.ndarray:
        """Inverse of ``distort`` on normalized coordinates (..., 2)."""
        if not self.distorted:
            return distorted
        if distorted.size <= 2 * FEW_POINTS:
            return self._undistort_few(distorted)
        x = distorted
        for _ in range(UNDISTORT_ITERATIONS):
            radial, shift = self._radial_tangential(x)
            x, last = (distorted - shift) / radial, x
            if np.max(np.abs(x - last), initial=0.0) < UNDISTORT_TOLERANCE:
                break
        return x

    def _undistort_few(self, distorted: np.ndarray) -> np.ndarray:
        """``undistort`` of a few points (a frame's marker corners) in Python floats: the same
        operations in the same order as the arrays' (so the same bits,
        tests/testbed/cameras/test_camera_model.py), at a fifth of numpy's CPU on arrays of
        a dozen points (docs/cameras.md "Footage")."""
        k1, k2, k3, p1, p2 = self.k1, self.k2, self.k3, self.p1, self.p2
        given = distorted.reshape(-1, 2).tolist()
        points = given
        for _ in range(UNDISTORT_ITERATIONS):
            moved, still = [], True
            for (du, dv), (x, y) in zip(given, points, strict=True):
                r2 = x * x + y * y
                radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
                u = (du - (2 * p1 * x * y + p2 * (r2 + 2 * x * x))) / radial
                v = (dv - (p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)) / radial
                still = still and abs(u - x) < UNDISTORT_TOLERANCE \
                    and abs(v - y) < UNDISTORT_TOLERANCE
                moved.append((u, v))
            points = moved
            if still:
                break
        return np.array(points).reshape(distorted.shape)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (..., 2) of world points (..., 3) and a mask (...) of points in front."""
        pc = self.to_camera(points)
        z = pc[..., 2:3]
        front = z[..., 0] > 1e-6
        normalized = pc[..., :2] / np.where(front[..., None], z, 1.0)
        d = self.distort(normalized)
        return np.stack([self.fx * d[..., 0] + self.cx, self.fy * d[..., 1] + self.cy], -1), front

    def normalized(self, pixels: np.ndarray) -> np.ndarray:
        """Undistorted normalized coordinates (..., 2) of pixels (..., 2)."""
        pixels = np.asarray(pixels, dtype=float)
        d = np.stack([(pixels[..., 0] - self.cx) / self.fx,
                      (pixels[..., 1] - self.cy) / self.fy], -1)
        return self.undistort(d)

    def plane_homography(self, z: float) -> np.ndarray:
        """(3, 3) H with normalized ~ H (x, y, 1) for world points (x, y, z) on the plane
        at height ``z`` (the ground-plane homography; times ``intrinsics`` for pixels
        without distortion)."""
        cx, cy, cz = self.position
        plane = np.array([[1.0, 0.0, -cx], [0.0, 1.0, -cy], [0.0, 0.0, z - cz]])
        return self.rotation.T @ plane

    def to_plane(self, pixels: np.ndarray, z: float) -> np.ndarray:
        """World (x, y) (..., 2) on the plane at height ``z`` seen at ``pixels`` (..., 2)."""
        n = self.normalized(pixels)
        h = np.concatenate([n, np.ones(n.shape[:-1] + (1,))], -1) @ self._from_plane(z)
        return h[..., :2] / h[..., 2:3]

    def _from_plane(self, z: float) -> np.ndarray:
        """(3, 3) the transposed inverse of ``plane_homography(z)``, computed once a height
        (each frame's markers are mapped through it)."""
        known = self.__dict__.setdefault("_from_planes", {})
        if z not in known:
            inverse = np.linalg.inv(self.plane_homography(z))
            inverse.setflags(write=False)
            known[z] = inverse.T
        return known[z]

    def inside(self, pixels: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Mask (...) of pixels (..., 2) at least ``margin`` px inside the image."""
        u, v = pixels[..., 0], pixels[..., 1]
        return ((u >= margin - 0.5) & (u <= self.width - 0.5 - margin)
                & (v >= margin - 0.5) & (v <= self.height - 0.5 - margin))

    def sees(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Mask (...) of world points (..., 3) in front of the camera and inside its image."""
        px, front = self.project(points)
        return front & self.inside(px, margin)


def mounting_angles(rotation: np.ndarray) -> tuple[float, float, float]:
    """(yaw, tilt, lean) rad of a camera-to-world ``rotation`` (3, 3) looking down: the
    inverse of ``Camera.rotation``."""
    r = np.asarray(rotation, dtype=float)
    yaw = math.atan2(r[0, 1], -r[1, 1])
    c, s = math.cos(yaw), math.sin(yaw)
    nadir = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])
    m = nadir.T @ r  # Rx(tilt) @ Ry(lean)
    return yaw, math.atan2(m[2, 1], m[1, 1]), math.atan2(m[0, 2], m[0, 0])


@dataclass(frozen=True)
class Coverage:
    """Where a network sees a whole marker: ``points`` (M, 2) on a grid of the reachable
    floor, ``views`` (M,) how many cameras see the marker there in full, ``scale`` (M,)
    the finest image scale (px per m) among those cameras (0 where none)."""

    points: np.ndarray
    views: np.ndarray
    scale: np.ndarray


@dataclass(frozen=True)
class CameraNetwork:
    """Synchronized cameras triggered together at ``rate`` Hz."""

    cameras: tuple[Camera, ...]
    rate: float

    def __post_init__(self) -> None:
        if not self.cameras:
            raise CameraError("a camera network needs at least one camera")
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names):
            raise CameraError(f"camera names must be unique, got {names}")
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise CameraError(f"rate = {self.rate!r} Hz must be > 0")

    def coverage(self, region: tuple[float, float, float, float], z: float, radius: float,
                 step: float = 0.05, margin_px: float = 2.0) -> Coverage:
        """Sample ``region`` (xmin, xmax, ymin, ymax) every ``step`` m at height ``z``; a
        camera sees a marker at a point when the disk of ``radius`` about it lies in its
        image ``margin_px`` from the border."""
        xmin, xmax, ymin, ymax = region
        xs = np.linspace(xmin, xmax, max(2, int(math.ceil((xmax - xmin) / step)) + 1))
        ys = np.linspace(ymin, ymax, max(2, int(math.ceil((ymax - ymin) / step)) + 1))
        gx, gy = np.meshgrid(xs, ys)
        points = np.column_stack([gx.ravel(), gy.ravel()])
        angles = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        ring = radius * np.column_stack([np.cos(angles), np.sin(angles)])
        disk = np.concatenate([points[:, None, :] + ring[None], np.full((len(points), 16, 1), z)],
                              -1)
        views = np.zeros(len(points), dtype=int)
        scale = np.zeros(len(points))
        for camera in self.cameras:
            px, front = camera.project(disk)
            seen = np.all(front & camera.inside(px, margin_px), axis=1)
            diameter = np.linalg.norm(px[:, :8] - px[:, 8:], axis=-1).min(axis=1)
            views += seen
            scale = np.where(seen, np.maximum(scale, diameter / (2 * radius)), scale)
        return Coverage(points, views, scale)
