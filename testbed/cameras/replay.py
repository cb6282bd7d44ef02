"""The marker localizer on recorded footage (docs/cameras.md "Footage"): each frame searched as
the run's camera localizer searches it (``find_markers``: the whole frame, then a missed marker
about its last fix), the markers recovered through the calibrated cameras and fused
(``locate``); a robot no frame shows keeps its last fix. OpenCV works in one thread meanwhile:
its workers cost more CPU than they saved on a frame's few small images (docs/cameras.md
"Footage")."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import cv2
import numpy as np
from tqdm import tqdm

from testbed.cameras.detect import MarkerDetector, Sightings, find_markers, locate
from testbed.cameras.footage import Footage
from testbed.cameras.model import Camera

__all__ = ["LocalizedFootage", "LocalizedFrame", "localize_footage", "localized_frames"]


@dataclass(frozen=True)
class LocalizedFootage:
    """Per frame (F,) and robot (N,): ``t`` (s), ``pose`` (F, N, 3) the fix (NaN before a
    robot's first), ``fresh`` (F, N) seen in that frame, ``views`` (F, N) cameras fused."""

    t: np.ndarray
    pose: np.ndarray
    fresh: np.ndarray
    views: np.ndarray

    @classmethod
    def of(cls, frames: Iterable[LocalizedFrame]) -> LocalizedFootage:
        """The frames of ``localized_frames``, stacked."""
        frames = list(frames)
        return cls(np.array([f.t for f in frames]), np.array([f.pose for f in frames]),
                   np.array([f.fresh for f in frames]), np.array([f.views for f in frames]))


@dataclass(frozen=True)
class LocalizedFrame:
    """One frame's fixes: ``t`` (s), ``pose`` (N, 3) (NaN before a robot's first fix),
    ``fresh`` (N,) seen in this frame, ``views`` (N,) cameras fused."""

    t: float
    pose: np.ndarray
    fresh: np.ndarray
    views: np.ndarray


def localized_frames(footage: Footage, cameras: tuple[Camera, ...],
                     progress: bool = False) -> Iterator[LocalizedFrame]:
    """``footage`` localized through ``cameras`` (one per footage camera, in its order), one
    frame at a time, as it is read (the pose publisher's pace: docs/hardware.md "The camera
    network from footage")."""
    n, marker = footage.robots, footage.marker
    detector = MarkerDetector(n)
    fix = np.full((n, 3), np.nan) if footage.start is None else footage.start.copy()
    known = np.isfinite(fix[:, 0])
    frames = tqdm(footage.frames(), total=len(footage.times), desc="localize", unit="frame",
                  disable=not progress, leave=False)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        for t, images in frames:
            prior = np.where(known[:, None], fix, 0.0)
            seen = Sightings.concat([find_markers(detector, image, k, cameras[k], known,
                                                  prior, marker)
                                     for k, image in sorted(images.items())])
            found, fused, count = locate(seen, cameras, marker.height, n)
            fix[found] = fused[found]
            known |= found
            yield LocalizedFrame(float(t), fix.copy(), found, count)
    finally:  # also when a reader stops early (the pose publisher interrupted)
        frames.close()
        cv2.setNumThreads(threads)


def localize_footage(footage: Footage, cameras: tuple[Camera, ...],
                     progress: bool = False) -> LocalizedFootage:
    """``footage`` localized through ``cameras`` (one per footage camera, in its order)."""
    return LocalizedFootage.of(localized_frames(footage, cameras, progress))
