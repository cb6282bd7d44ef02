"""ChArUco calibration boards and the views a camera takes of them (docs/cameras.md
"Calibration").

Two boards of ``cv2.aruco.DICT_5X5_100`` (no robot marker is one of its codes): ``HELD``, carried
about under each camera at many poses for its intrinsics and lens, and ``FLOOR``, laid flat on the
floor at surveyed places for its pose in the arena. A board's frame is OpenCV's: its origin the
top-left corner of the pattern, x along the board image's columns, y along its rows, z into the
board. A view is rendered through the camera's true model like every frame (``Canvas``: the
pinhole image, then the lens, the exposure and the sensor noise), the board texture drawn at
about twice the supersampled image's scale so that the warp never shrinks it by more than 2x,
and the supersampled image area-averaged down to the canvas (``SUPERSAMPLE``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from testbed.cameras.model import Camera
from testbed.cameras.render import Canvas, SensorNoise

__all__ = ["BoardSpec", "HELD", "FLOOR", "held_poses", "floor_placements", "render_held",
           "render_floor", "rendered_views", "BACKGROUND_GREY"]

FACTOR = 2
SUPERSAMPLE = 4
"""Board views are drawn at 4x the canvas's resolution and area-averaged down: every pixel then
integrates the board over its area, as a sensor does (a plain bilinear warp puts 0.3-0.7 px of
scatter on the chessboard corners)."""
BACKGROUND_GREY = 150
FLOOR_GREY = 205
DEPTHS = (1.0, 2.4)
"""Distances (m) from the camera at which the held board is shown."""
MAX_TURN = math.radians(40)
"""The largest tilt of the held board out of the image plane (each of two axes)."""


@dataclass(frozen=True)
class BoardSpec:
    """A ChArUco board of ``squares`` (columns, rows) of ``square`` m with ``marker`` m
    markers."""

    squares: tuple[int, int]
    square: float
    marker: float

    def board(self) -> cv2.aruco.CharucoBoard:
        return cv2.aruco.CharucoBoard(self.squares, self.square, self.marker,
                                      cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_5X5_100))

    @property
    def size(self) -> tuple[float, float]:
        return self.squares[0] * self.square, self.squares[1] * self.square

    def texture(self, pixels_per_square: int) -> tuple[np.ndarray, np.ndarray]:
        """The board image and the (3, 3) map from its pixels (column, row, 1) to board
        (x, y, 1) metres."""
        p = max(8, int(pixels_per_square))
        image = self.board().generateImage((self.squares[0] * p, self.squares[1] * p),
                                           marginSize=0)
        step = self.square / p
        return image, np.array([[step, 0.0, step / 2], [0.0, step, step / 2], [0.0, 0.0, 1.0]])


HELD = BoardSpec((7, 5), 0.11, 0.066)
FLOOR = BoardSpec((6, 5), 0.16, 0.12)


def _rotation(ax: float, ay: float, az: float) -> np.ndarray:
    rx, _ = cv2.Rodrigues(np.array([ax, 0.0, 0.0]))
    ry, _ = cv2.Rodrigues(np.array([0.0, ay, 0.0]))
    rz, _ = cv2.Rodrigues(np.array([0.0, 0.0, az]))
    return rx @ ry @ rz


def held_poses(camera: Camera, n: int, rng: np.random.Generator, margin: float = 8.0
               ) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` poses (R, t) board to camera frame of the held board wholly in ``camera``'s
    image (``margin`` px from its border), at ``DEPTHS``, turned up to ``MAX_TURN`` out of the
    image plane and anywhere in it."""
    w, h = HELD.size
    outline = np.array([[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0]], dtype=float)
    poses = []
    while len(poses) < n:
        rotation = _rotation(rng.uniform(-MAX_TURN, MAX_TURN), rng.uniform(-MAX_TURN, MAX_TURN),
                             rng.uniform(-math.pi / 6, math.pi / 6))
        depth = rng.uniform(*DEPTHS)
        u, v = rng.uniform(0.1, 0.9) * camera.width, rng.uniform(0.1, 0.9) * camera.height
        centre = depth * np.array([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1])
        t = centre - rotation @ np.array([w / 2, h / 2, 0.0])
        corners = outline @ rotation.T + t
        d = camera.distort(corners[:, :2] / corners[:, 2:])
        px = d * [camera.fx, camera.fy] + [camera.cx, camera.cy]
        if np.all(corners[:, 2] > 0.3) and camera.inside(px, margin).all():
            poses.append((rotation, t))
    return poses


SPREAD = 0.63
"""How far towards the corners and edges of a camera's view the floor board is laid (0: all at
its centre, 1: at its corners). On the default grid markers through the calibration were off by
0.18 mm at 0.63 (0.13 mm through the true cameras), 0.20 mm at 0.49 and at 0.77 (boards partly
out of view), 0.33 mm with five places at 0.39."""


def floor_placements(camera: Camera) -> list[tuple[float, float, float]]:
    """Surveyed places (x, y, yaw rad) of the floor board's origin: nine over the floor that
    ``camera`` (as the lab drew it) sees, its centre and ``SPREAD`` of the way to each corner and
    edge of its view, turned by different yaws."""
    w, h = camera.width, camera.height
    px = np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], dtype=float)
    floor = camera.to_plane(px, 0.0)
    centre = floor.mean(axis=0)
    edges = (floor + np.roll(floor, -1, axis=0)) / 2
    spots = [centre] + [centre + SPREAD * (p - centre) for p in (*floor, *edges)]
    half = np.array(FLOOR.size) / 2
    out = []
    for k, spot in enumerate(spots):
        yaw = camera.yaw + math.radians(8 * (k - 4))
        c, s = math.cos(yaw), math.sin(yaw)
        origin = spot - np.array([[c, -s], [s, c]]) @ half
        out.append((float(origin[0]), float(origin[1]), yaw))
    return out


def placement_matrix(place: tuple[float, float, float]) -> np.ndarray:
    """(3, 3) from floor-board (x, y, 1) to arena (x, y, 1) for a board at ``place``; the
    board's y axis runs along the arena's -y turned by yaw, so that it faces up."""
    x, y, yaw = place
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, s, x], [s, -c, y], [0.0, 0.0, 1.0]])


def _finish(canvas: Canvas, image: np.ndarray, noise: SensorNoise) -> np.ndarray:
    return noise(canvas.finish(image), canvas.camera.noise, canvas.camera.gain)


def _draw(canvas: Canvas, background: int, to_canvas: np.ndarray, spec: BoardSpec,
          scale: float) -> np.ndarray:
    """The canvas with ``spec``'s texture drawn through ``to_canvas`` (board metres to canvas
    pixels) at about ``scale`` canvas px per m."""
    n = SUPERSAMPLE
    texture, from_texture = spec.texture(round(FACTOR * n * scale * spec.square))
    w, h = canvas.size
    image = np.full((n * h, n * w), background, dtype=np.uint8)
    # canvas pixel centre u is supersampled pixel n (u + 1/2) - 1/2
    fine = np.array([[n, 0.0, (n - 1) / 2], [0.0, n, (n - 1) / 2], [0.0, 0.0, 1.0]])
    cv2.warpPerspective(texture, fine @ to_canvas @ from_texture, (n * w, n * h), dst=image,
                        flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_TRANSPARENT)
    return cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA)


def render_held(canvas: Canvas, pose: tuple[np.ndarray, np.ndarray],
                noise: SensorNoise) -> np.ndarray:
    """The view of the held board at ``pose`` (board to camera) through ``canvas``'s camera."""
    rotation, t = pose
    to_canvas = canvas.intrinsics @ np.column_stack([rotation[:, :2], t])
    return _finish(canvas, _draw(canvas, BACKGROUND_GREY, to_canvas, HELD,
                                 canvas.camera.fx / t[2]), noise)


def render_floor(canvas: Canvas, place: tuple[float, float, float],
                 noise: SensorNoise) -> np.ndarray:
    """The view of the floor board at the surveyed ``place`` through ``canvas``'s camera."""
    to_canvas = canvas.homography(0.0) @ placement_matrix(place)
    scale = canvas.camera.fx / canvas.camera.position[2]
    return _finish(canvas, _draw(canvas, FLOOR_GREY, to_canvas, FLOOR, scale), noise)


def rendered_views(true: Camera, nominal: Camera, n_views: int, rng: np.random.Generator
                   ) -> tuple[list[np.ndarray], list[np.ndarray], list[tuple[float, float, float]]]:
    """The held-board views (``n_views``, posed within the true camera's image, as someone
    watching its picture would hold it), and the floor-board views at places surveyed where
    the ``nominal`` camera looks, all through the ``true`` camera."""
    canvas = Canvas(true)
    noise = SensorNoise(true.width, true.height, rng)
    held = [render_held(canvas, pose, noise) for pose in held_poses(true, n_views, rng)]
    places = floor_placements(nominal)
    return held, [render_floor(canvas, place, noise) for place in places], places
