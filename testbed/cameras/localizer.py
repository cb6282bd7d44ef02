"""The camera localizer: frames, detections, fusion, latency, drops and loss (docs/cameras.md).

The network is triggered at ``rate`` Hz from the first call; frame k is
captured at t0 + k / rate and reaches the robots ``latency`` seconds later,
unless a camera drops it (probability ``dropout`` per camera and frame). At
each call the newest sighting of each robot among the frames that arrived is
its fix (fused over the cameras of that frame); a robot that no arrived frame
shows keeps its last fix and its age, and is lost once that age exceeds
``lost_after``. Before any frame has arrived the robots' start poses, placed
by hand as in the lab, are the fix.

The world is sampled once per control period; a frame between two samples
sees the robots linearly interpolated between them (exact for straight
motion, ~ a dt^2 / 8 off for an acceleration a). Frames that cannot change
the reading (older than a newer sighting of every robot) are not drawn.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable

import numpy as np

from testbed.cameras.detect import MarkerDetector, Sightings, find_markers, locate
from testbed.cameras.layout import CameraSetup
from testbed.cameras.markers import marker_corners
from testbed.cameras.render import Renderer
from testbed.sensors.localizer import CameraLocalizerSettings, Localizer, LocalizerReading

__all__ = ["CameraLocalizer", "FrameSource", "AnalyticSource", "RenderedSource"]

BORDER_PX = 1.0


class FrameSource(ABC):
    """Markers seen by some cameras of a network at one instant."""

    setup: CameraSetup

    @abstractmethod
    def sightings(self, poses: np.ndarray, cameras: list[int], prior: np.ndarray,
                  wanted: np.ndarray) -> Sightings:
        """What ``cameras`` see with the robots at true ``poses`` (N, 3); ``prior`` (N, 3)
        are the localizer's own last fixes (where to look again for a missed marker) and
        ``wanted`` (N,) the robots whose sightings the localizer still needs."""

    def close(self) -> None:  # noqa: B027 - sources without a renderer hold nothing
        """Release what the source holds."""


class AnalyticSource(FrameSource):
    """No image: the marker corners projected through the true cameras, N(0, pixel_noise^2)
    (``[cameras]``) added to each coordinate; a marker counts as seen when its corners are in
    the image."""

    def __init__(self, setup: CameraSetup, rng: np.random.Generator):
        self.setup, self.rng = setup, rng

    def sightings(self, poses, cameras, prior, wanted):
        world = marker_corners(poses, self.setup.marker)
        noise, parts = self.setup.settings.pixel_noise, []
        for k in cameras:
            camera = self.setup.true_cameras[k]
            px, front = camera.project(world)
            if noise > 0:
                px = px + noise * self.rng.standard_normal(px.shape)
            seen = np.flatnonzero(np.all(front & camera.inside(px, BORDER_PX), axis=1))
            parts.append(Sightings(seen, px[seen], np.full(len(seen), k)))
        return Sightings.concat(parts)


class RenderedSource(FrameSource):
    """Frames drawn by ``renderer`` and searched by a ``MarkerDetector``; a wanted marker
    the whole frame misses is searched for again, magnified, about the localizer's last
    fix. Cameras that see no wanted marker's centre are not drawn (a marker is only found
    whole). ``frames`` holds the last call's images by camera."""

    def __init__(self, setup: CameraSetup, renderer: Renderer, n_robots: int):
        self.setup, self.renderer = setup, renderer
        self.detector = MarkerDetector(n_robots)
        self.frames: dict[int, np.ndarray] = {}

    def sightings(self, poses, cameras, prior, wanted):
        # a marker is found only whole, so only cameras that see a wanted marker's centre can
        centres = np.column_stack([poses[wanted, :2],
                                   np.full(int(np.sum(wanted)), self.setup.marker.height)])
        parts, self.frames = [], {}
        for k in cameras:
            if not np.any(self.setup.true_cameras[k].sees(centres)):
                continue
            image = self.renderer.render(k, poses)
            self.frames[k] = image
            parts.append(find_markers(self.detector, image, k, self.setup.cameras[k], wanted,
                                      prior, self.setup.marker))
        return Sightings.concat(parts)

    def close(self) -> None:
        self.renderer.close()


class CameraLocalizer(Localizer):
    """Poses of ``n_robots`` robots from a camera network, with the timing of ``settings``
    (see the module docstring). ``footage``, when set, receives the capture time and the
    frames by camera of the newest frame each call brought (``testbed.cameras.footage``)."""

    footage: Callable[[float, dict[int, np.ndarray]], None] | None = None

    def __init__(self, source: FrameSource, n_robots: int, settings: CameraLocalizerSettings,
                 rng: np.random.Generator):
        self.source, self.setup, self.n = source, source.setup, n_robots
        self.settings, self.rng = settings, rng
        self.rate = self.setup.network.rate
        self._history: deque[tuple[float, np.ndarray]] = deque()
        self._next_frame = 0
        self._t0: float | None = None
        # each robot's current fix, the capture time of its frame, and how many cameras
        # were fused into it
        self.fix, self.stamp = np.zeros((n_robots, 3)), np.zeros(n_robots)
        self.views = np.zeros(n_robots, dtype=int)

    def _frame_time(self, k: int) -> float:
        return self._t0 + k / self.rate

    def _poses_at(self, t: float) -> np.ndarray:
        times = [h[0] for h in self._history]
        j = int(np.searchsorted(times, t, side="right")) - 1
        j = min(max(j, 0), len(times) - 1)
        t_a, a = self._history[j]
        if j + 1 >= len(times) or t <= t_a:
            return a
        t_b, b = self._history[j + 1]
        w = (t - t_a) / (t_b - t_a)
        turn = (b[:, 2] - a[:, 2] + np.pi) % (2 * np.pi) - np.pi
        return np.column_stack([a[:, :2] + w * (b[:, :2] - a[:, :2]), a[:, 2] + w * turn])

    def observe(self, t: float, true_poses: np.ndarray) -> LocalizerReading:
        true_poses = np.array(true_poses, dtype=float)
        if self._t0 is None:
            self._t0 = float(t)
            self.fix, self.stamp = true_poses.copy(), np.full(self.n, float(t))
        self._history.append((float(t), true_poses))
        arrived = []
        while self._frame_time(self._next_frame) + self.settings.latency <= t + 1e-9:
            arrived.append(self._next_frame)
            self._next_frame += 1
        drops = self.rng.random((len(arrived), len(self.setup.cameras))) < self.settings.dropout
        fresh = np.zeros(self.n, dtype=bool)
        for k, dropped in zip(reversed(arrived), reversed(drops), strict=True):
            cameras = [c for c in range(len(self.setup.cameras)) if not dropped[c]]
            found, fused, views = self._sight(self._poses_at(self._frame_time(k)), cameras,
                                              ~fresh)
            if self.footage is not None and k == arrived[-1]:
                self.footage(self._frame_time(k), getattr(self.source, "frames", {}))
            new = found & ~fresh
            self.fix[new], self.views[new] = fused[new], views[new]
            self.stamp[new] = self._frame_time(k)
            fresh |= new
            if fresh.all():
                break
        # keep the samples that frames still to arrive fall between
        oldest = self._frame_time(self._next_frame) - 1e-9
        while len(self._history) > 1 and self._history[1][0] <= oldest:
            self._history.popleft()
        return LocalizerReading(self.fix.copy(), self.stamp.copy(), fresh,
                                t - self.stamp > self.settings.lost_after)

    def _sight(self, poses: np.ndarray, cameras: list[int], wanted: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Robots seen (N,), their fused poses (N, 3) and views (N,) in one frame."""
        seen = self.source.sightings(poses, cameras, self.fix, wanted)
        return locate(seen, self.setup.cameras, self.setup.marker.height, self.n)

    def close(self) -> None:
        self.source.close()
