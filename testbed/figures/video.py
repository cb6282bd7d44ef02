"""Videos of runs: the camera mosaic or a top-down map, with overlays
(docs/cameras.md "Frames and video").

Overlays: the true boundary (black) and the team's boundary estimate so far
(red), flow arrows (grey), the localized positions the robots were given
(magenta circles), and, in the mosaic, the markers ArUco detects in each
camera's frame (green outlines with their ids). The mosaic's frames are
redrawn from the recorded true poses by the planar renderer, whatever
localizer the run used (it is the fast one); the top-down map draws the
robots as their true footprints, each with its trail. Every frame carries a legend
(L, C, R, the truth, the estimate), a scale bar on the floor and the time. One video
frame per control period, encoded as H.264 in MP4 (yuv420p, the format every browser
plays) by the ffmpeg that imageio-ffmpeg bundles; the callers write it under a temporary
name and rename it (``testbed.run.recorder.atomic_file`` / ``atomic_directory``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import cv2
import imageio_ffmpeg
import numpy as np
from tqdm import tqdm

from testbed.cameras.settings import CameraSettings
from testbed.figures.style import Units
from testbed.flows.base import Flow
from testbed.flows.saddle import ARENA
from testbed.groundtruth.truth import TruthRecord

__all__ = ["CODEC", "PIXEL_FORMAT", "VIEWS", "write_video"]

VIEWS = ("auto", "mosaic", "topdown")
MAP_PIXELS = 540
POLYLINE_POINTS = 1500
ARROW_SPACING = 0.45
ARROW_SECONDS = 3.0
"""Flow arrows show the displacement over this many seconds (scaled to the map for
flows in other units)."""
BOUNDARY = (0, 0, 0)
ESTIMATE = (0, 0, 230)
ARROW = (150, 150, 150)
LOCALIZED = (220, 0, 220)
DETECTED = (0, 200, 0)
ROLE_COLOURS = {"L": (200, 110, 30), "C": (40, 160, 40), "R": (20, 130, 240)}
"""BGR colours of the roles (the figures' tab:blue, tab:green, tab:orange)."""
CODEC = "libx264"
PIXEL_FORMAT = "yuv420p"
CRF = 23
"""x264's constant rate factor: its default quality."""
FONT = cv2.FONT_HERSHEY_SIMPLEX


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


def _scale_length(width: float) -> float:
    """The round length (1, 2 or 5 times a power of ten) nearest a fifth of ``width``."""
    target = width / 5
    power = 10.0 ** math.floor(math.log10(target))
    return min((m * power for m in (1, 2, 5, 10)), key=lambda v: abs(math.log(v / target)))


class _Overlay:
    """What both views draw: boundary, estimate, flow arrows, localized positions, the
    robots' trails and a scale bar on the floor."""

    def __init__(self, series: dict, truth: TruthRecord, flow, roles: Sequence[str],
                 length_unit: str):
        self.series, self.truth, self.flow = series, truth, flow
        self.roles, self.length_unit = roles, length_unit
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
        self.bar = _scale_length(box.width)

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
        for i, role in enumerate(self.roles):
            _poly(image, to_px(lift(self.series["true_xy"][:k + 1, i])), ROLE_COLOURS[role])
        self._scale_bar(image, lambda xy: to_px(lift(xy)))
        for p in to_px(lift(self.series["measured_xy"][k])):
            if np.all(np.isfinite(p)):
                cv2.circle(image, tuple(np.round(p).astype(int)), 6, LOCALIZED, 1, cv2.LINE_AA)


    def _scale_bar(self, image, to_px) -> None:
        """A bar ``self.bar`` long on the floor, near the window's lower left corner."""
        box = self.truth.window
        x0, y0 = box.xmin + 0.05 * box.width, box.ymin + 0.1 * box.height
        ends = to_px(np.array([[x0, y0], [x0 + self.bar, y0]]))
        if not np.all(np.isfinite(ends)):
            return
        a, b = (tuple(np.round(p).astype(int)) for p in ends)
        cv2.line(image, a, b, (0, 0, 0), 3, cv2.LINE_AA)
        for p in (a, b):
            cv2.line(image, (p[0], p[1] - 5), (p[0], p[1] + 5), (0, 0, 0), 2, cv2.LINE_AA)
        label = f"{self.bar:g} {self.length_unit}".strip()
        cv2.putText(image, label, (a[0], a[1] - 9), FONT, 0.45, (0, 0, 0), 1, cv2.LINE_AA)


def _legend(image, roles: Sequence[str]) -> None:
    """The key in the upper right corner: each role present, the truth and the estimate."""
    entries = [(role, ROLE_COLOURS[role], "box") for role in ("L", "C", "R") if role in roles]
    entries += [("truth", BOUNDARY, "line"), ("estimate", ESTIMATE, "line"),
                ("localized", LOCALIZED, "circle")]
    row, width = 16, 96
    h, w = image.shape[:2]
    x0, y0 = w - width - 6, 6
    cv2.rectangle(image, (x0, y0), (w - 6, y0 + row * len(entries) + 6), (255, 255, 255), -1)
    cv2.rectangle(image, (x0, y0), (w - 6, y0 + row * len(entries) + 6), (120, 120, 120), 1)
    for n, (label, colour, mark) in enumerate(entries):
        y = y0 + 6 + row * n + row // 2
        if mark == "box":
            cv2.rectangle(image, (x0 + 6, y - 5), (x0 + 20, y + 5), colour, -1)
        elif mark == "line":
            cv2.line(image, (x0 + 4, y), (x0 + 22, y), colour, 2, cv2.LINE_AA)
        else:
            cv2.circle(image, (x0 + 13, y), 5, colour, 1, cv2.LINE_AA)
        cv2.putText(image, label, (x0 + 28, y + 4), FONT, 0.42, (0, 0, 0), 1, cv2.LINE_AA)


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
    for index, camera in enumerate(setup.true_cameras):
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
        cv2.putText(image, camera.name, (8, 22), FONT, 0.6, (0, 0, 0), 1,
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


def write_video(path: Path, series: dict, roles: Sequence[str], truth: TruthRecord, *,
                flow: Flow, units: Units, control_period: float, cameras: CameraSettings | None,
                seed: int, view: str = "auto", progress: bool = False) -> Path:
    """Write ``path`` (H.264 MP4, one frame per recorded ``control_period``) of the run
    ``series`` in ``flow`` (its axes in ``units``), whose robots have the ``roles``
    (``TeamStrategy.roles``, as ``summary.json`` lists them) that colour them, over the
    ``truth`` the run recorded. ``cameras``: the run's ``[cameras]`` settings, None where its
    localizer read none; the mosaic draws their network (the default grid when None) with
    sensor noise of ``seed`` (a bad network is a CameraError of its ``cameras`` key, which the
    caller places, docs/design.md "Errors"). ``view``: "mosaic" (the
    cameras), "topdown" (a map), or "auto" (the mosaic when the run was localized by
    cameras)."""
    if view not in VIEWS:
        raise ValueError(f"view {view!r} is not one of {', '.join(map(repr, VIEWS))}")
    if view == "auto":
        view = "mosaic" if cameras is not None else "topdown"
    overlay = _Overlay(series, truth, flow, roles, units.length)
    if view == "mosaic":
        from testbed.cameras import camera_setup, make_renderer
        from testbed.cameras.detect import MarkerDetector

        setup = camera_setup(cameras)
        n = series["true_xy"].shape[1]
        renderer = make_renderer("planar", setup, n, np.random.default_rng(seed))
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
    fps = max(1.0, 1.0 / control_period)
    writer = imageio_ffmpeg.write_frames(
        str(path), (w, h), fps=fps, codec=CODEC, pix_fmt_out=PIXEL_FORMAT, quality=None,
        macro_block_size=2, output_params=["-crf", str(CRF), "-movflags", "+faststart"],
        ffmpeg_log_level="fatal")  # an interrupted video's cut-off last frame is not an error
    writer.send(None)  # start ffmpeg
    try:
        if progress:
            steps = tqdm(steps, desc="video", unit="frame", leave=False)
        for k in steps:
            image = first if k == 0 else frame(k)
            _legend(image, roles)
            cv2.putText(image, f"t = {series['t'][k]:.2f} {units.time}".strip(), (8, h - 10),
                        FONT, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
            writer.send(np.ascontiguousarray(image[..., ::-1]))  # BGR to RGB
    finally:
        writer.close()  # waits for ffmpeg to finish the file, or stops it on an error
    return path
