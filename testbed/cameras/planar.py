"""The fast planar renderer: floor, chassis tops and markers warped through homographies.

Every surface the cameras look at is a horizontal plane: the floor (z = 0),
each robot's chassis top and its marker plate. Each is drawn into the canvas
through the ground-plane homography at its own height (docs/cameras.md
"Rendering"); marker textures come from a pyramid so that a warp never shrinks
one by more than 2x (bilinear sampling would alias). Walls are drawn flat and nothing
casts shadows; ``PyBulletRenderer`` draws the full 3-D scene.
"""

from __future__ import annotations

import cv2
import numpy as np

from robots.drive.msrv1 import MSRV1
from testbed.arena.world import ArenaSpec
from testbed.cameras.layout import ARENA, ROBOT, CameraSetup
from testbed.cameras.markers import plate_texture
from testbed.cameras.render import Canvas, Renderer, SensorNoise

__all__ = ["PlanarRenderer"]

FLOOR_GREY = 205
WALL_GREY = 110
CHASSIS_GREY = 64
SHIFT = 4  # sub-pixel bits of cv2's polygon fill


class PlanarRenderer(Renderer):
    """Grey frames of ``setup``'s cameras with ``n_robots`` robots (marker ids 0..n-1)."""

    def __init__(self, setup: CameraSetup, n_robots: int, rng: np.random.Generator,
                 robot: MSRV1 = ROBOT, arena: ArenaSpec = ARENA):
        self.setup, self.robot = setup, robot
        self.canvases = [Canvas(c) for c in setup.true_cameras]
        self.noise = SensorNoise(max(c.width for c in setup.true_cameras),
                                 max(c.height for c in setup.true_cameras), rng)
        self.pyramids = []
        for i in range(n_robots):
            levels = [plate_texture(i, setup.marker)]
            while levels[-1].shape[0] >= 24:
                side = levels[-1].shape[0] // 2
                levels.append(cv2.resize(levels[-1], (side, side), interpolation=cv2.INTER_AREA))
            self.pyramids.append(levels)
        corners = np.array([[0, 0], [arena.width, 0], [arena.width, arena.height],
                            [0, arena.height]], dtype=float)
        self._backgrounds = [self._background(c, corners) for c in self.canvases]
        half = np.array([robot.chassis_length, robot.chassis_width]) / 2
        self._chassis = half * np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]])
        self._chassis_z = robot.chassis_clearance + robot.chassis_height

    @staticmethod
    def _background(canvas: Canvas, corners: np.ndarray) -> np.ndarray:
        w, h = canvas.size
        image = np.full((h, w), WALL_GREY, dtype=np.uint8)
        px = _apply(canvas.homography(0.0), corners)
        if px is None:
            image[:] = FLOOR_GREY
        else:
            cv2.fillConvexPoly(image, np.round(px * (1 << SHIFT)).astype(np.int32), FLOOR_GREY,
                               cv2.LINE_AA, SHIFT)
        return image

    def render(self, camera: int, poses: np.ndarray) -> np.ndarray:
        canvas, cam = self.canvases[camera], self.setup.true_cameras[camera]
        image = self._backgrounds[camera].copy()
        h_chassis = canvas.homography(self._chassis_z)
        h_plate = canvas.homography(self.setup.marker.height)
        size = self.setup.marker.plate_size
        for i, (x, y, theta) in enumerate(np.asarray(poses, dtype=float)):
            c, s = np.cos(theta), np.sin(theta)
            body = np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])
            top = _apply(h_chassis @ body, self._chassis)
            plate = _apply(h_plate @ body, size / 2 * np.array([[1, 1], [1, -1], [-1, -1],
                                                                [-1, 1]]))
            if top is None or plate is None or not _overlaps(plate, canvas.size):
                continue
            cv2.fillConvexPoly(image, np.round(top * (1 << SHIFT)).astype(np.int32),
                               CHASSIS_GREY, cv2.LINE_AA, SHIFT)
            self._warp_plate(image, h_plate @ body, plate, i)
        return self.noise(canvas.finish(image), cam.noise, cam.gain)

    def _warp_plate(self, image: np.ndarray, to_image: np.ndarray, plate: np.ndarray,
                    robot: int) -> None:
        span = np.linalg.norm(plate[1] - plate[0])
        levels = self.pyramids[robot]
        texture = next((t for t in reversed(levels) if t.shape[0] >= span), levels[0])
        p = texture.shape[0]
        size = self.setup.marker.plate_size
        # texture pixel (column, row) -> body (x, y): row 0 faces +x, column 0 faces +y
        step = size / p
        from_texture = np.array([[0.0, -step, size / 2 - step / 2],
                                 [-step, 0.0, size / 2 - step / 2], [0.0, 0.0, 1.0]])
        h, w = image.shape
        x0, y0 = np.maximum(np.floor(plate.min(axis=0)).astype(int) - 1, 0)
        x1 = min(int(np.ceil(plate[:, 0].max())) + 2, w)
        y1 = min(int(np.ceil(plate[:, 1].max())) + 2, h)
        shift = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])
        roi = image[y0:y1, x0:x1]
        cv2.warpPerspective(texture, shift @ to_image @ from_texture, (x1 - x0, y1 - y0),
                            dst=roi, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_TRANSPARENT)


def _apply(h: np.ndarray, xy: np.ndarray) -> np.ndarray | None:
    """Points (K, 2) through homography ``h``; None if any lies behind the camera."""
    q = np.column_stack([xy, np.ones(len(xy))]) @ h.T
    if np.any(q[:, 2] <= 1e-9):
        return None
    return q[:, :2] / q[:, 2:3]


def _overlaps(px: np.ndarray, size: tuple[int, int]) -> bool:
    return bool(px[:, 0].max() >= 0 and px[:, 1].max() >= 0 and px[:, 0].min() < size[0]
                and px[:, 1].min() < size[1])

