"""What the two renderers share: the frame contract, the lens and the sensor noise.

A renderer draws the undistorted pinhole image on a ``Canvas`` padded so that
it holds everything the distorted image shows, and the lens (``Canvas.finish``)
remaps it into the camera's own image; without distortion the canvas is the
image. The sensor scales grey levels by the camera's exposure ``gain`` and adds
Gaussian noise in grey levels, drawn from a seeded bank of noise fields at a
random offset per frame (a fresh 640 x 480 normal field per frame would cost more
than rendering it).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import cv2
import numpy as np

from testbed.cameras.model import Camera

__all__ = ["Renderer", "Canvas", "SensorNoise"]

NOISE_FIELDS = 8
NOISE_PAD = 32


class Canvas:
    """The undistorted image plane of ``camera``: ``intrinsics`` (3, 3), ``size`` (w, h)."""

    def __init__(self, camera: Camera):
        self.camera = camera
        if not camera.distorted:
            self.intrinsics, self.size, self._maps = camera.intrinsics, (camera.width,
                                                                         camera.height), None
            return
        u, v = np.meshgrid(np.arange(camera.width, dtype=float),
                           np.arange(camera.height, dtype=float))
        n = camera.normalized(np.stack([u, v], -1))
        px = np.stack([camera.fx * n[..., 0] + camera.cx, camera.fy * n[..., 1] + camera.cy], -1)
        low = np.floor(px.reshape(-1, 2).min(axis=0)) - 1
        high = np.ceil(px.reshape(-1, 2).max(axis=0)) + 1
        self.intrinsics = camera.intrinsics.copy()
        self.intrinsics[:2, 2] -= low
        self.size = (int(high[0] - low[0]) + 1, int(high[1] - low[1]) + 1)
        self._maps = ((px[..., 0] - low[0]).astype(np.float32),
                      (px[..., 1] - low[1]).astype(np.float32))

    def homography(self, z: float) -> np.ndarray:
        """(3, 3) from world (x, y, 1) at height ``z`` to canvas pixels."""
        return self.intrinsics @ self.camera.plane_homography(z)

    def finish(self, image: np.ndarray) -> np.ndarray:
        """The camera's image from the canvas image (through the lens)."""
        if self._maps is None:
            return image
        return cv2.remap(image, *self._maps, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


class SensorNoise:
    """Scales uint8 frames of up to ``width`` x ``height`` by an exposure gain and adds
    N(0, sigma^2) grey levels."""

    def __init__(self, width: int, height: int, rng: np.random.Generator):
        self.rng = rng
        self.bank = rng.standard_normal(
            (NOISE_FIELDS, height + NOISE_PAD, width + NOISE_PAD)).astype(np.float32)

    def __call__(self, image: np.ndarray, sigma: float, gain: float = 1.0) -> np.ndarray:
        if gain != 1:
            image = cv2.convertScaleAbs(image, alpha=gain)
        if sigma == 0:
            return image
        h, w = image.shape[:2]
        k, dy, dx = (int(v) for v in self.rng.integers(0, (NOISE_FIELDS, NOISE_PAD, NOISE_PAD)))
        field = self.bank[k, dy:dy + h, dx:dx + w]
        if image.ndim == 3:
            field = field[..., None]
        noisy = image.astype(np.float32) + np.float32(sigma) * field
        return np.clip(noisy, 0, 255, out=noisy).astype(np.uint8)


class Renderer(ABC):
    """Frames of a camera network: uint8 images of each camera's size."""

    @abstractmethod
    def render(self, camera: int, poses: np.ndarray) -> np.ndarray:
        """The frame of camera number ``camera`` with the robots at ``poses`` (N, 3):
        (height, width) grey or (height, width, 3) RGB, uint8."""

    def close(self) -> None:  # noqa: B027 - only renderers holding a client release one
        """Release what the renderer holds."""
