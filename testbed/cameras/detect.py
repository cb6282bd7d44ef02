"""Marker detection and pose recovery (docs/cameras.md "The localizer").

``MarkerDetector`` finds the markers of a frame with ``cv2.aruco.ArucoDetector``;
``recover`` maps a marker's corners through the inverse ground-plane homography
at the marker's height to the floor and reads the pose off them; ``fuse``
combines the cameras that saw one robot, each weighted by the marker's area in
its image (position variance from pixel noise goes as (metres per pixel)^2,
so the area in pixels is its inverse: near, square-on views count most).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from testbed.cameras.markers import MarkerSpec, dictionary, pose_from_corners
from testbed.cameras.model import Camera

__all__ = ["MarkerDetector", "Sightings", "recover", "fuse", "polygon_area", "find_markers",
           "locate"]

SEARCH_RADIUS = 0.15
"""Half-width (m) of the window searched again about a missed marker's last fix."""
ZOOM = 2
WINDOW = 1.8
"""Half-width of a marker's magnified window, in units of its centre-to-corner distance
(room for the white plate around it)."""


def _parameters() -> cv2.aruco.DetectorParameters:
    params = cv2.aruco.DetectorParameters()
    # the floor is a fraction of the frame's larger side: 0.03 (the default) rejects markers
    # under 5 px a side in 640 px frames and 19 px ones in 2560 px frames; 0.01 leaves
    # the size to the layout's check (cameras.min_marker_pixels)
    params.minMarkerPerimeterRate = 0.01
    # markers in the overlap of two views often lie within 3 px (the default) of an edge
    params.minDistanceToBorder = 1
    # one threshold pass, a window of 5 px, where a second of 15 px was: the same errors on
    # 15-60 px markers in planar and PyBullet frames, 1 marker in 100 fewer in the whole frame
    # (the magnified search about a missed marker finds them), half the CPU (docs/cameras.md
    # "Footage")
    params.adaptiveThreshWinSizeMin = 5
    params.adaptiveThreshWinSizeMax = 5
    # line fits to the contour: on 15 px markers a quarter of the heading scatter of the
    # sub-pixel corner search (0.4 vs 1.8 deg mean) and a third of its position error
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_CONTOUR
    # 8 samples per bit (default 4) read markers near 45 deg: misses 2 instead of 13 in 240
    params.perspectiveRemovePixelPerCell = 8
    return params


@dataclass(frozen=True)
class Sightings:
    """Markers seen in frames: ``ids`` (M,), ``corners`` (M, 4, 2) px in ArUco order, and
    ``camera`` (M,) the camera that saw each."""

    ids: np.ndarray
    corners: np.ndarray
    camera: np.ndarray

    @classmethod
    def empty(cls) -> Sightings:
        return cls(np.zeros(0, dtype=int), np.zeros((0, 4, 2)), np.zeros(0, dtype=int))

    @classmethod
    def concat(cls, parts: list[Sightings]) -> Sightings:
        parts = [p for p in parts if len(p.ids)]
        if len(parts) < 2:
            return parts[0] if parts else cls.empty()
        return cls(np.concatenate([p.ids for p in parts]),
                   np.concatenate([p.corners for p in parts]),
                   np.concatenate([p.camera for p in parts]))


class MarkerDetector:
    """ArUco detection of DICT_4X4_50 markers with ids 0..n_robots - 1; other ids, and ids
    seen twice in one frame, are rejected.

    Each marker found in the whole frame is detected again in a window about it magnified
    ``ZOOM`` times, whose finer contour halves the heading bias of a 15 px marker (a
    pixel-grid effect that depends on the heading modulo 90 deg, up to 0.5 deg in the whole
    frame, 0.2 deg magnified) and its scatter (benchmarks/localizer.py). The few markers of a
    frame are handled as Python numbers: numpy's overhead on arrays of a few corners was a
    fifth of the search's CPU (docs/cameras.md "Footage")."""

    def __init__(self, n_robots: int):
        self.n_robots = n_robots
        self._detector = cv2.aruco.ArucoDetector(dictionary(), _parameters())
        plain = _parameters()
        plain.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
        self._plain = cv2.aruco.ArucoDetector(dictionary(), plain)

    def _markers(self, grey: np.ndarray) -> tuple[list[int], tuple[np.ndarray, ...]]:
        """The ids ArUco reads in ``grey`` and their corners ((1, 4, 2) each)."""
        try:
            corners, ids, _ = self._detector.detectMarkers(grey)
        except cv2.error:
            # OpenCV 5.1's contour refinement asserts on a degenerate contour (seen once in
            # a magnified window); the unrefined corners are still a detection
            corners, ids, _ = self._plain.detectMarkers(grey)
        return ([] if ids is None else ids.ravel().tolist()), corners

    def _find(self, grey: np.ndarray, camera: int) -> Sightings:
        ids, corners = self._markers(grey)
        keep = [j for j, i in enumerate(ids) if i < self.n_robots and ids.count(i) == 1]
        if not keep:
            return Sightings.empty()
        return Sightings(np.array([ids[j] for j in keep]),
                         np.array([corners[j] for j in keep], dtype=float).reshape(-1, 4, 2),
                         np.full(len(keep), camera))

    def _zoomed(self, grey: np.ndarray, marker_id: int, u: int, v: int, half: int
                ) -> np.ndarray | None:
        """The corners (4, 2) of marker ``marker_id`` found in the window of ``half`` px
        about pixel (``u``, ``v``), magnified; None if it is not found there exactly once."""
        x0, y0 = max(u - half, 0), max(v - half, 0)
        window = grey[y0:max(v + half + 1, 0), x0:max(u + half + 1, 0)]
        if min(window.shape) < 8:
            return None
        ids, corners = self._markers(cv2.resize(window, None, fx=ZOOM, fy=ZOOM,
                                                interpolation=cv2.INTER_LINEAR))
        if ids.count(marker_id) != 1:
            return None
        # pixel centres: a magnified pixel j sits at (j + 1/2) / ZOOM - 1/2 in the window
        fine = np.array(corners[ids.index(marker_id)], dtype=float).reshape(4, 2)
        return (fine + 0.5) / ZOOM - 0.5 + np.array([x0, y0])

    def detect(self, image: np.ndarray, camera: int = 0) -> Sightings:
        grey = _grey(image)
        found = self._find(grey, camera)
        if not len(found.ids):
            return found
        centres = found.corners.mean(axis=1)
        offsets = found.corners - centres[:, None]
        reach = np.sqrt(offsets[..., 0] * offsets[..., 0] + offsets[..., 1] * offsets[..., 1])
        for j, (marker_id, (u, v), far) in enumerate(zip(found.ids.tolist(), centres.tolist(),
                                                         reach.max(axis=1).tolist(),
                                                         strict=True)):
            fine = self._zoomed(grey, marker_id, round(u), round(v),
                                math.ceil(WINDOW * far) + 2)
            if fine is not None:
                found.corners[j] = fine
        return found

    def detect_near(self, image: np.ndarray, index: int, camera: Camera, robots: list[int],
                    prior: np.ndarray, marker: MarkerSpec) -> Sightings:
        """Markers of ``robots`` searched for, magnified, in windows of ``SEARCH_RADIUS``
        about their ``prior`` poses (N, 3): at 15 px a marker seen near 45 deg is missed
        ~1% of the time in the whole frame, and found in the magnified window."""
        grey, ids, corners = _grey(image), [], []
        for i in robots:
            centre = np.array([[*prior[i, :2], marker.height],
                               [prior[i, 0] + SEARCH_RADIUS, prior[i, 1], marker.height]])
            px, front = camera.project(centre)
            if front.all() and camera.inside(px[0]):
                u, v = px[0].tolist()
                fine = self._zoomed(grey, i, round(u), round(v),
                                    int(np.ceil(np.linalg.norm(px[1] - px[0]))))
                if fine is not None:
                    ids.append(i)
                    corners.append(fine)
        if not ids:
            return Sightings.empty()
        return Sightings(np.array(ids), np.array(corners), np.full(len(ids), index))


def _grey(image: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image


def polygon_area(px: np.ndarray) -> np.ndarray:
    """Areas (...) of polygons (..., K, 2) by the shoelace formula."""
    x, y = px[..., 0], px[..., 1]
    x_next = np.concatenate([x[..., 1:], x[..., :1]], -1)
    y_next = np.concatenate([y[..., 1:], y[..., :1]], -1)
    return 0.5 * np.abs(np.sum(x * y_next - x_next * y, axis=-1))


def recover(camera: Camera, corners: np.ndarray, height: float) -> tuple[np.ndarray, np.ndarray]:
    """Poses (M, 3) and fusion weights (M,) of markers at ``height`` from their corners
    (M, 4, 2) in ``camera``'s image."""
    floor = camera.to_plane(corners, height)
    return pose_from_corners(floor), polygon_area(corners)


def fuse(n_robots: int, ids: np.ndarray, poses: np.ndarray, weights: np.ndarray
         ) -> tuple[np.ndarray, np.ndarray]:
    """Per-robot poses (N, 3) as weighted means (headings on the circle) of the per-camera
    poses (M, 3) of robots ``ids`` (M,), and views (N,) the number of cameras fused."""
    views = np.bincount(ids, minlength=n_robots)
    total = np.bincount(ids, weights, minlength=n_robots)
    safe = np.where(total > 0, total, 1.0)
    fused = np.zeros((n_robots, 3))
    for k in range(2):
        fused[:, k] = np.bincount(ids, weights * poses[:, k], minlength=n_robots) / safe
    fused[:, 2] = np.arctan2(np.bincount(ids, weights * np.sin(poses[:, 2]), minlength=n_robots),
                             np.bincount(ids, weights * np.cos(poses[:, 2]), minlength=n_robots))
    return fused, views


def find_markers(detector: MarkerDetector, image: np.ndarray, index: int, camera: Camera,
                 wanted: np.ndarray, prior: np.ndarray, marker: MarkerSpec) -> Sightings:
    """The markers in one frame of camera number ``index`` (``camera`` as the localizer knows
    it): the whole frame searched, then each ``wanted`` (N,) robot it missed searched again,
    magnified, about its ``prior`` pose (N, 3)."""
    found = detector.detect(image, index)
    seen = set(found.ids.tolist())
    missed = [i for i in np.flatnonzero(wanted).tolist() if i not in seen]
    if not missed:
        return found
    return Sightings.concat([found, detector.detect_near(image, index, camera, missed, prior,
                                                         marker)])


def locate(seen: Sightings, cameras: tuple[Camera, ...], height: float, n_robots: int
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Robots seen (N,), their poses (N, 3) fused over the cameras and views (N,) from the
    ``seen`` markers at ``height`` in the images of ``cameras``."""
    cameras_seen = sorted(set(seen.camera.tolist()))
    if len(cameras_seen) == 1:
        estimates, weights = recover(cameras[cameras_seen[0]], seen.corners, height)
    else:
        estimates, weights = np.zeros((len(seen.ids), 3)), np.zeros(len(seen.ids))
        for k in cameras_seen:
            rows = seen.camera == k
            estimates[rows], weights[rows] = recover(cameras[k], seen.corners[rows], height)
    fused, views = fuse(n_robots, seen.ids, estimates, weights)
    return views > 0, fused, views
