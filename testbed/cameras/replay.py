"""The marker localizer on recorded footage (docs/cameras.md "Footage"): each frame searched as
the run's camera localizer searches it (``find_markers``: the whole frame, then a missed marker
about its last fix), the markers recovered through the calibrated cameras and fused
(``locate``); a robot no frame shows keeps its last fix. OpenCV works in one thread meanwhile:
its workers cost more CPU than they saved on a frame's few small images (docs/cameras.md
"Footage")."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from tqdm import tqdm

from testbed.cameras.detect import MarkerDetector, Sightings, find_markers, locate
from testbed.cameras.footage import Footage
from testbed.cameras.model import Camera

__all__ = ["LocalizedFootage", "localize_footage"]


@dataclass(frozen=True)
class LocalizedFootage:
    """Per frame (F,) and robot (N,): ``t`` (s), ``pose`` (F, N, 3) the fix (NaN before a
    robot's first), ``fresh`` (F, N) seen in that frame, ``views`` (F, N) cameras fused."""

    t: np.ndarray
    pose: np.ndarray
    fresh: np.ndarray
    views: np.ndarray


def localize_footage(footage: Footage, cameras: tuple[Camera, ...],
                     progress: bool = False) -> LocalizedFootage:
    """``footage`` localized through ``cameras`` (one per footage camera, in its order)."""
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        return _localized(footage, cameras, progress)
    finally:
        cv2.setNumThreads(threads)


def _localized(footage: Footage, cameras: tuple[Camera, ...], progress: bool
               ) -> LocalizedFootage:
    n, marker = footage.robots, footage.marker
    detector = MarkerDetector(n)
    fix = np.full((n, 3), np.nan) if footage.start is None else footage.start.copy()
    known = np.isfinite(fix[:, 0])
    poses, fresh, views = [], [], []
    frames = tqdm(footage.frames(), total=len(footage.times), desc="localize", unit="frame",
                  disable=not progress, leave=False)
    for _, images in frames:
        prior = np.where(known[:, None], fix, 0.0)
        seen = Sightings.concat([find_markers(detector, image, k, cameras[k], known, prior,
                                              marker) for k, image in sorted(images.items())])
        found, fused, count = locate(seen, cameras, marker.height, n)
        fix[found] = fused[found]
        known |= found
        poses.append(fix.copy())
        fresh.append(found)
        views.append(count)
    return LocalizedFootage(footage.times.copy(), np.array(poses), np.array(fresh),
                            np.array(views))
