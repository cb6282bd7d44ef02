"""Full 3-D frames from PyBullet's ``getCameraImage`` (docs/cameras.md "Rendering").

The renderer owns a DIRECT client of its own holding a copy of the arena
(floor, walls) and of every robot (the simulator's URDF) with its marker quad and
texture (``marker_files``: the shipped ones for the default marker, assets/README.md),
and poses them for each frame. Rendering never touches the physics client, so a
run's motion is the same whatever its cameras do, frames can be drawn at camera
times between control periods, and the kinematic backend can be filmed too. The
robots stand level at their poses (wheel angles and tilt are not mirrored: the
wheels are cylinders and the robots stay level on the flat floor).

Frames come from TinyRenderer, PyBullet's CPU rasterizer. Its EGL plugin
loads here (Mesa llvmpipe, no GPU) but draws neither the plates nor the
marker quads and is no faster (53 ms a frame), so it is not offered.
"""

from __future__ import annotations

import weakref
from pathlib import Path

import numpy as np

from robots.drive.msrv1 import MSRV1
from testbed.arena.assets import ScratchDir, robot_urdf_file, shipped_assets
from testbed.arena.quiet_import import pybullet as p
from testbed.arena.world import ArenaSpec, build_arena
from testbed.cameras.layout import ARENA, ROBOT, CameraSetup
from testbed.cameras.markers import (
    MAX_MARKERS,
    QUAD_FILE,
    MarkerSpec,
    texture_file,
    write_marker_assets,
)
from testbed.cameras.render import Canvas, Renderer, SensorNoise
from testbed.cameras.settings import CameraSettings

__all__ = ["PyBulletRenderer", "gl_matrices", "SHIPPED_MARKER", "marker_files",
           "write_shipped_markers"]

NEAR, FAR = 0.05, 20.0
LIGHT_DIRECTION = (0.3, 0.2, 1.0)
TEXTURE_PIXELS = 50
"""Side of the marker textures handed to PyBullet. TinyRenderer samples textures
without filtering; a texture pre-filtered to about twice the plate's size in the
default frames (18 px) keeps the marker's edges smooth: at 400 px, 16% of markers
seen near 45 deg were missed, at 50 px none of 120 (many random poses)."""
SHIPPED_MARKER = MarkerSpec.on(MSRV1(), CameraSettings().marker_size)
"""The marker of the shipped quad and textures: the default ``cameras.marker_size`` (0.085 m)
on the plate of the ``MSRV1`` defaults. Another size still renders, from textures written for
it (``marker_files``)."""


def write_shipped_markers(directory: str | Path) -> list[Path]:
    """Write the marker files that assets/ ships: the quad and the textures of every id of
    the dictionary for ``SHIPPED_MARKER``, at ``TEXTURE_PIXELS``."""
    quad, textures = write_marker_assets(directory, MAX_MARKERS, SHIPPED_MARKER, TEXTURE_PIXELS)
    return [quad, *textures]


def marker_files(marker: MarkerSpec, n_robots: int,
                 scratch: ScratchDir) -> tuple[Path, list[Path]]:
    """The quad and the textures of ids 0..n_robots - 1 to load for ``marker``: the shipped ones
    when they were written for it, else ones written into ``scratch``."""
    if marker.same_assets(SHIPPED_MARKER) and n_robots <= MAX_MARKERS:
        folder = shipped_assets()
        return folder / QUAD_FILE, [folder / texture_file(i) for i in range(n_robots)]
    return write_marker_assets(scratch.path, n_robots, marker, TEXTURE_PIXELS)


def gl_matrices(canvas: Canvas) -> tuple[list[float], list[float]]:
    """PyBullet's (column-major) view and projection matrices of ``canvas``: OpenGL's eye
    looks along -z with y up, OpenCV's camera along +z with y down. TinyRenderer puts
    OpenCV's pixel centre (u, v) at NDC (2 u / w - 1, 1 - 2 (v + 1) / h) (measured: the
    textbook (u + 1/2, v + 1/2) shifts its markers by half a pixel, ~3 mm on the floor)."""
    cam = canvas.camera
    eye = cam.rotation @ np.diag([1.0, -1.0, -1.0])
    view = np.eye(4)
    view[:3, :3] = eye.T
    view[:3, 3] = -eye.T @ np.asarray(cam.position)
    (fx, _, cx), (_, fy, cy), _ = canvas.intrinsics
    w, h = canvas.size
    proj = np.zeros((4, 4))
    proj[0, 0], proj[0, 2] = 2 * fx / w, 1 - 2 * cx / w
    proj[1, 1], proj[1, 2] = 2 * fy / h, 2 * (cy + 1) / h - 1
    proj[2, 2], proj[2, 3] = -(FAR + NEAR) / (FAR - NEAR), -2 * FAR * NEAR / (FAR - NEAR)
    proj[3, 2] = -1.0
    return view.T.ravel().tolist(), proj.T.ravel().tolist()


def _release(client: int, scratch: ScratchDir) -> None:
    if p.isConnected(physicsClientId=client):
        p.disconnect(physicsClientId=client)
    scratch.close()


class PyBulletRenderer(Renderer):
    """RGB frames of ``setup``'s cameras with ``n_robots`` robots in a mirrored arena."""

    def __init__(self, setup: CameraSetup, n_robots: int, rng: np.random.Generator,
                 robot: MSRV1 = ROBOT, arena: ArenaSpec = ARENA):
        self.setup, self.robot = setup, robot
        self.canvases = [Canvas(c) for c in setup.true_cameras]
        self.matrices = [gl_matrices(c) for c in self.canvases]
        self.noise = SensorNoise(max(c.width for c in setup.true_cameras),
                                 max(c.height for c in setup.true_cameras), rng)
        self.client = cid = p.connect(p.DIRECT)
        scratch = ScratchDir(prefix="lcs-cameras-")
        self._finalizer = weakref.finalize(self, _release, cid, scratch)
        build_arena(arena, cid)
        urdf = str(robot_urdf_file(robot, scratch))
        quad, textures = marker_files(setup.marker, n_robots, scratch)
        look = p.createVisualShape(p.GEOM_MESH, fileName=str(quad), physicsClientId=cid)
        self.bodies, self.markers = [], []
        for texture in textures:
            self.bodies.append(p.loadURDF(urdf, [0, 0, -1], physicsClientId=cid))
            marker = p.createMultiBody(0, -1, look, [0, 0, -1], physicsClientId=cid)
            p.changeVisualShape(marker, -1, textureUniqueId=p.loadTexture(
                str(texture), physicsClientId=cid), rgbaColor=[1, 1, 1, 1],
                physicsClientId=cid)
            self.markers.append(marker)
        self._placed: np.ndarray | None = None

    def _place(self, poses: np.ndarray) -> None:
        if self._placed is not None and np.array_equal(self._placed, poses):
            return
        cid, z = self.client, self.setup.marker.height
        for body, marker, (x, y, theta) in zip(self.bodies, self.markers, poses.tolist(),
                                               strict=True):
            q = p.getQuaternionFromEuler([0, 0, theta])
            p.resetBasePositionAndOrientation(body, [x, y, self.robot.axle_height], q,
                                              physicsClientId=cid)
            p.resetBasePositionAndOrientation(marker, [x, y, z], q, physicsClientId=cid)
        self._placed = poses.copy()

    def render(self, camera: int, poses: np.ndarray) -> np.ndarray:
        self._place(np.asarray(poses, dtype=float))
        canvas, cam = self.canvases[camera], self.setup.true_cameras[camera]
        view, proj = self.matrices[camera]
        w, h = canvas.size
        _, _, rgba, _, _ = p.getCameraImage(
            w, h, view, proj, shadow=0, lightDirection=LIGHT_DIRECTION,
            renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client)
        rgb = np.ascontiguousarray(np.reshape(rgba, (h, w, 4))[..., :3], dtype=np.uint8)
        return self.noise(canvas.finish(rgb), cam.noise, cam.gain)

    def close(self) -> None:
        self._finalizer()
