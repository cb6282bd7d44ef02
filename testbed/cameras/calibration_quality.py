"""How well markers are located through what the localizer knows of the cameras
(docs/cameras.md "Calibration"): planar frames rendered through the true cameras, markers found
by ArUco and recovered through other parameters (true, calibrated, nominal, or a calibration with
a part left out)."""

from __future__ import annotations

import dataclasses

import numpy as np

from testbed.cameras.detect import MarkerDetector, fuse, recover
from testbed.cameras.layout import CameraSetup
from testbed.cameras.localizer_modes import make_renderer
from testbed.cameras.model import Camera
from testbed.cameras.settings import CameraTolerances

__all__ = ["marker_errors", "random_poses", "without_lens", "with_pose_of", "LAB_LENS",
           "LAB_TOLERANCE", "lab_overrides"]

ROBOTS = 10
LAB_LENS = (-0.12, 0.03, 0.001, -0.0008, -0.004)
"""The nominal lens of the lab network the calibration studies use (a mild barrel lens)."""
LAB_TOLERANCE = CameraTolerances(focal=0.02, principal=4.0,
                                 distortion=(0.02, 0.005, 5e-4, 5e-4, 0.0), position=0.02,
                                 angle=1.0, gain=0.1, seed=3)
"""Its stated tolerances: 2% focal, 4 px principal point, the lens, 2 cm, 1 deg, 10% gain."""


def lab_overrides() -> list[str]:
    """``--set`` arguments that give a scenario's default grid the lab's lens and tolerances."""
    out = [f"cameras.distortion=[{','.join(map(repr, LAB_LENS))}]"]
    for f in dataclasses.fields(LAB_TOLERANCE):
        value = getattr(LAB_TOLERANCE, f.name)
        text = f"[{','.join(map(repr, value))}]" if isinstance(value, tuple) else repr(value)
        out.append(f"cameras.tolerance.{f.name}={text}")
    return out


def random_poses(rng: np.random.Generator, n: int, box: tuple[float, float, float, float],
                 gap: float = 0.17) -> np.ndarray:
    """``n`` poses in ``box`` (xmin, xmax, ymin, ymax), centres at least ``gap`` apart."""
    out: list[np.ndarray] = []
    while len(out) < n:
        p = np.array([rng.uniform(box[0], box[1]), rng.uniform(box[2], box[3])])
        if all(np.linalg.norm(p - q) > gap for q in out):
            out.append(p)
    return np.column_stack([out, rng.uniform(-np.pi, np.pi, n)])


def marker_errors(setup: CameraSetup, cameras: tuple[Camera, ...], frames: int = 12,
                  seed: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and heading (deg) errors of the markers of ``frames`` x ``ROBOTS`` random
    poses, rendered through ``setup``'s true cameras and recovered through ``cameras``."""
    rng = np.random.default_rng(seed)
    renderer = make_renderer("planar", setup, ROBOTS, rng)
    detector = MarkerDetector(ROBOTS)
    position, heading = [], []
    try:
        for _ in range(frames):
            poses = random_poses(rng, ROBOTS, (0.3, 4.5, 0.3, 5.1))
            ids, estimates, weights = [], [], []
            for k, camera in enumerate(cameras):
                found = detector.detect(renderer.render(k, poses), k)
                pose, weight = recover(camera, found.corners, setup.marker.height)
                ids.append(found.ids)
                estimates.append(pose)
                weights.append(weight)
            fused, views = fuse(ROBOTS, np.concatenate(ids), np.concatenate(estimates),
                                np.concatenate(weights))
            seen = views > 0
            position.append(np.linalg.norm(fused[seen, :2] - poses[seen, :2], axis=1))
            turn = (fused[seen, 2] - poses[seen, 2] + np.pi) % (2 * np.pi) - np.pi
            heading.append(np.degrees(np.abs(turn)))
    finally:
        renderer.close()
    return np.concatenate(position), np.concatenate(heading)


def without_lens(cameras: tuple[Camera, ...]) -> tuple[Camera, ...]:
    """``cameras`` with their distortion left uncorrected (all coefficients 0)."""
    return tuple(dataclasses.replace(c, k1=0.0, k2=0.0, p1=0.0, p2=0.0, k3=0.0) for c in cameras)


def with_pose_of(cameras: tuple[Camera, ...], nominal: tuple[Camera, ...]) -> tuple[Camera, ...]:
    """``cameras``' intrinsics and lens with ``nominal``'s mounting (the mounting error left
    uncalibrated)."""
    return tuple(dataclasses.replace(c, position=n.position, yaw=n.yaw, tilt=n.tilt, lean=n.lean)
                 for c, n in zip(cameras, nominal, strict=True))
