"""Videos of runs: the camera mosaic or a top-down map, with overlays
(docs/cameras.md "Frames and video").

Overlays: the true boundary (black) and the team's boundary estimate so far
(red), flow arrows (blue), the localized positions the robots were given
(magenta circles), and, in the mosaic, the markers ArUco detects in each
camera's frame (green outlines with their ids). The mosaic's frames are
redrawn from the recorded true poses by the planar renderer, whatever
localizer the run used (it is the fast one); the top-down map draws the
robots as their true footprints. One video frame per control period.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from testbed.flows.saddle import ARENA
from testbed.scoring.truth import TruthRecord
from testbed.settings.scenario import Scenario, build_flow

__all__ = ["VIEWS", "write_video"]

VIEWS = ("auto", "mosaic", "topdown")
MAP_PIXELS = 540
POLYLINE_POINTS = 1500
ARROW_SPACING = 0.45
ARROW_SECONDS = 3.0
"""Flow arrows show the displacement over this many seconds (scaled to the map for
flows in other units)."""
BOUNDARY = (0, 0, 0)
ESTIMATE = (0, 0, 230)
ARROW = (200, 120, 0)
LOCALIZED = (220, 0, 220)
DETECTED = (0, 200, 0)
ROLE_COLOURS = {"L": (200, 110, 30), "C": (40, 160, 40), "R": (20, 130, 240)}


class _Map:
    """World (x, y) to pixels of a north-up map of ``box`` at most ``MAP_PIXELS`` a side."""

    def __init__(self, box):
        self.box = box
        self.scale = MAP_PIXELS / max(box.width, box.height)
        self.size = (2 * int(math.ceil(box.width * self.scale / 2)),
                     2 * int(math.ceil(box.height * self.scale / 2)))

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=float)
        return np.stack([(xy[..., 0] - self.box.xmin) * self.scale,
                         (self.box.ymax - xy[..., 1]) * self.scale], -1)


def _poly(image, px: np.ndarray, colour, closed=False, thickness=1) -> None:
    ok = np.all(np.isfinite(px), axis=-1)
    if ok.sum() >= 2:
        cv2.polylines(image, [np.round(px[ok] * 16).astype(np.int32)], closed, colour,
                      thickness, cv2.LINE_AA, 4)


def _arrows(image, to_px, starts: np.ndarray, ends: np.ndarray) -> None:
    a, b = to_px(starts), to_px(ends)
    for p, q in zip(a, b, strict=True):
        if np.all(np.isfinite(p)) and np.all(np.isfinite(q)):
            cv2.arrowedLine(image, tuple(np.round(p).astype(int)), tuple(np.round(q).astype(int)),
                            ARROW, 1, cv2.LINE_AA, tipLength=0.3)


class _Overlay:
    """What both views draw: boundary, estimate, flow arrows, localized positions."""

    def __init__(self, series: dict, truth: TruthRecord, flow):
        self.series, self.truth, self.flow = series, truth, flow
        box = truth.window
        xs = np.arange(box.xmin + ARROW_SPACING / 2 * box.width / ARENA.width, box.xmax,
                       ARROW_SPACING * box.width / ARENA.width)
        ys = np.arange(box.ymin + ARROW_SPACING / 2 * box.width / ARENA.width, box.ymax,
                       ARROW_SPACING * box.width / ARENA.width)
        gx, gy = np.meshgrid(xs, ys)
        self.grid = np.column_stack([gx.ravel(), gy.ravel()])
        speed = np.linalg.norm(flow.velocity(0.0, self.grid), axis=-1).max()
        # arrows at most one grid spacing long
        self.arrow_time = min(ARROW_SECONDS, 0.9 * (xs[1] - xs[0] if len(xs) > 1 else 1.0)
                              / max(speed, 1e-12))
        self.estimate = series["estimate_xy"]

    def draw(self, image, to_px, k: int, lift=None) -> None:
        """Draw step ``k``'s overlays; ``lift(xy)`` gives the 3-D points to project (the
        floor by default), ``to_px`` maps them to pixels."""
        lift = lift or (lambda xy: xy)
        t = float(self.series["t"][k])
        for line in self.truth.polylines(t):
            # a few thousand vertices draw as smoothly as the truth's fine sampling
            line = line[::max(1, len(line) // POLYLINE_POINTS)]
            _poly(image, to_px(lift(line)), BOUNDARY, thickness=2)
        for j in range(self.estimate.shape[1]):
            _poly(image, to_px(lift(self.estimate[:k + 1, j])), ESTIMATE, thickness=2)
        uv = self.flow.velocity(t, self.grid)
        _arrows(image, lambda xy: to_px(lift(xy)), self.grid, self.grid + self.arrow_time * uv)
        for p in to_px(lift(self.series["measured_xy"][k])):
            if np.all(np.isfinite(p)):
                cv2.circle(image, tuple(np.round(p).astype(int)), 6, LOCALIZED, 1, cv2.LINE_AA)


def _topdown(overlay: _Overlay, k: int, to_map: _Map, robot_size, roles) -> np.ndarray:
    w, h = to_map.size
    image = np.full((h, w, 3), 235, dtype=np.uint8)
    overlay.draw(image, to_map, k)
    s = overlay.series
    length, width = robot_size
    corners = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [length / 2, width / 2]
    for i, ((x, y), theta) in enumerate(zip(s["true_xy"][k], s["true_heading"][k], strict=True)):
        c, sn = math.cos(theta), math.sin(theta)
        body = corners @ np.array([[c, sn], [-sn, c]]) + [x, y]
        px = np.round(to_map(body) * 16).astype(np.int32)
        cv2.fillConvexPoly(image, px, ROLE_COLOURS[roles[i]], cv2.LINE_AA, 4)
        nose = to_map(np.array([[x, y], [x + length * c, y + length * sn]]))
        cv2.line(image, *(tuple(np.round(q).astype(int)) for q in nose), (0, 0, 0), 1,
                 cv2.LINE_AA)
    return image


def _mosaic(overlay: _Overlay, k: int, setup, renderer, detector) -> np.ndarray:
    s = overlay.series
    poses = np.column_stack([s["true_xy"][k], s["true_heading"][k]])
    tiles = []
    for index, camera in enumerate(setup.cameras):
        frame = renderer.render(index, poses)
        found = detector.detect(frame, index)
        image = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR) if frame.ndim == 2 else frame[..., ::-1]
        image = np.ascontiguousarray(image)

        def to_px(points, camera=camera):
            px, front = camera.project(points)
            return np.where(front[..., None], px, np.nan)

        overlay.draw(image, to_px, k,
                     lift=lambda xy: np.concatenate([xy, np.zeros(xy.shape[:-1] + (1,))], -1))
        if len(found.ids):
            cv2.aruco.drawDetectedMarkers(image, list(found.corners.astype(np.float32)[:, None]),
                                          found.ids.reshape(-1, 1), DETECTED)
        cv2.putText(image, camera.name, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1,
                    cv2.LINE_AA)
        tiles.append(image)
    cols = int(math.ceil(math.sqrt(len(tiles))))
    rows = int(math.ceil(len(tiles) / cols))
    h, w = tiles[0].shape[:2]
    h2, w2 = 2 * (h // 4), 2 * (w // 4)
    sheet = np.full((rows * h2, cols * w2, 3), 255, dtype=np.uint8)
    for n, tile in enumerate(tiles):
        r, c = divmod(n, cols)
        sheet[r * h2:(r + 1) * h2, c * w2:(c + 1) * w2] = cv2.resize(
            tile, (w2, h2), interpolation=cv2.INTER_AREA)
    return sheet


def write_video(path: Path, scn: Scenario, series: dict, roles: Sequence[str],
                truth: TruthRecord, view: str = "auto", progress: bool = False) -> Path:
    """Write ``path`` (MP4, one frame per recorded control period) of the run ``series`` of
    ``scn``, whose robots have the ``roles`` (``TeamStrategy.roles``, as ``summary.json``
    lists them) that colour them, over the ``truth`` the run recorded. ``view``: "mosaic"
    (the cameras), "topdown" (a map), or "auto" (the mosaic when the run was localized by
    cameras)."""
    from testbed.cameras import CAMERA_MODES

    if view not in VIEWS:
        raise ValueError(f"view {view!r} is not one of {', '.join(map(repr, VIEWS))}")
    if view == "auto":
        view = "mosaic" if scn.localizer.mode in CAMERA_MODES else "topdown"
    overlay = _Overlay(series, truth, build_flow(scn))
    if view == "mosaic":
        from testbed.cameras import camera_setup, make_renderer
        from testbed.cameras.detect import MarkerDetector

        setup = camera_setup(scn.cameras, where=f"{scn.source}: [cameras]")
        n = series["true_xy"].shape[1]
        renderer = make_renderer("planar", setup, n, np.random.default_rng(scn.seed))
        detector = MarkerDetector(n)

        def frame(k):
            return _mosaic(overlay, k, setup, renderer, detector)
    else:
        from robots.drive.msrv1 import MSRV1

        robot = MSRV1()
        to_map = _Map(truth.window)
        # the true footprint, but never under 2% of the map, so that the robots of a flow in
        # other units than metres (the paper's gyre) can be seen; no unit needs guessing
        size = (max(robot.chassis_length, 0.02 * truth.window.width),
                max(robot.chassis_width, 0.016 * truth.window.width))

        def frame(k):
            return _topdown(overlay, k, to_map, size, roles)
    steps = range(len(series["t"]))
    first = frame(0)
    h, w = first.shape[:2]
    fps = max(1.0, 1.0 / scn.control_period)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    if not writer.isOpened():
        raise ValueError(f"OpenCV cannot write MP4 to {path} (no mp4v encoder)")
    try:
        if progress:
            steps = tqdm(steps, desc="video", unit="frame", leave=False)
        for k in steps:
            image = first if k == 0 else frame(k)
            cv2.putText(image, f"t = {series['t'][k]:.1f} s", (8, h - 10),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
            writer.write(image)
    finally:
        writer.release()
    return path
