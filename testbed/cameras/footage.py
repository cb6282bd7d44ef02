"""Camera footage: what the cameras recorded, with its time stamps (docs/cameras.md "Footage").

A video holds one mosaic per camera frame: every camera's grey image at full resolution in its
tile (``cameras[i].tile``, the top-left pixel), black where a camera took no picture; ``CODEC`` in
Matroska, lossless, so that the pixels are the ones the cameras gave (any video ffmpeg decodes is
read, such as the FFV1 footage of earlier versions). Its sidecar, the video's name with
``.json``, holds the time stamps: ``format``, ``cameras`` (``name``, ``width``, ``height``,
``tile``), ``robots`` (marker ids 0..robots - 1), ``marker`` (``marker_size``, ``plate_size``,
``height``, m), optionally ``start`` (the robots' start poses, placed by hand, where a marker
missed in the first frame is looked for) and ``frames``, each ``{"t": s, "cameras": [names that
took a picture]}``. A folder of images holds the same ``footage.json`` with ``"images": {name:
file}`` in place of ``"cameras"`` in each frame, the files relative to the folder. A video
without its sidecar has no time stamps: a ``FootageError``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import imageio_ffmpeg
import numpy as np

from testbed.cameras.markers import MarkerSpec
from testbed.errors import InputError

__all__ = ["FORMAT", "FootageWriter", "Footage", "FootageError", "read_footage", "FOLDER_SIDECAR"]

FORMAT = "lcs-testbed footage 1"
FOLDER_SIDECAR = "footage.json"
CODEC = "magicyuv"
"""MagicYUV: lossless and cheap to decode, 1.2 ms of CPU a noisy 1280 x 960 grey mosaic against
FFV1's 8 ms, for 1.9 times the bytes (docs/cameras.md "Footage")."""


class FootageError(InputError):
    """Footage that cannot be read: no time stamps, a missing image, a mangled sidecar."""


def sidecar_of(video: Path) -> Path:
    return video.with_suffix(".json")


class FootageWriter:
    """Writes ``video`` and its sidecar from the frames of ``cameras`` (``Camera`` tuple) that
    ``add`` receives, in time order."""

    def __init__(self, video: Path, cameras, marker: MarkerSpec, start: np.ndarray, fps: float):
        self.video, self.fps = Path(video), fps
        cols = int(math.ceil(math.sqrt(len(cameras))))
        w, h = max(c.width for c in cameras), max(c.height for c in cameras)
        self.tiles = [((k % cols) * w, (k // cols) * h) for k in range(len(cameras))]
        self.size = (cols * w, int(math.ceil(len(cameras) / cols)) * h)
        self.meta = {"format": FORMAT, "video": self.video.name,
                     "cameras": [{"name": c.name, "width": c.width, "height": c.height,
                                  "tile": list(tile)} for c, tile in zip(cameras, self.tiles,
                                                                          strict=True)],
                     "robots": len(start), "marker": dataclasses.asdict(marker),
                     "start": np.asarray(start, dtype=float).tolist(), "frames": []}
        self._writer = None

    def add(self, t: float, frames: dict[int, np.ndarray]) -> None:
        if self._writer is None:
            self._writer = imageio_ffmpeg.write_frames(
                str(self.video), self.size, fps=self.fps, codec=CODEC, pix_fmt_in="gray",
                pix_fmt_out="gray", macro_block_size=1, quality=None, ffmpeg_log_level="error")
            self._writer.send(None)
        sheet = np.zeros(self.size[::-1], dtype=np.uint8)
        names = []
        for k, image in sorted(frames.items()):
            grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
            (x, y), (h, w) = self.tiles[k], grey.shape
            sheet[y:y + h, x:x + w] = grey
            names.append(self.meta["cameras"][k]["name"])
        self._writer.send(sheet)
        self.meta["frames"].append({"t": float(t), "cameras": names})

    def close(self) -> None:
        """Finish the video and write the sidecar."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        sidecar_of(self.video).write_text(json.dumps(self.meta) + "\n")


@dataclass(frozen=True)
class Footage:
    """Readable footage: ``names`` of its cameras, ``sizes`` (w, h) of their images, ``robots``,
    their ``marker``, ``start`` poses (None if not recorded) and ``times`` (F,) of its frames;
    ``frames()`` yields (t, {camera index: grey image})."""

    source: Path
    names: list[str]
    sizes: list[tuple[int, int]]
    robots: int
    marker: MarkerSpec
    start: np.ndarray | None
    times: np.ndarray
    _meta: dict

    def frames(self) -> Iterator[tuple[float, dict[int, np.ndarray]]]:
        index = {name: k for k, name in enumerate(self.names)}
        if self._meta.get("video") is None:
            for frame in self._meta["frames"]:
                images = {}
                for name, file in frame["images"].items():
                    image = cv2.imread(str(self.source / file), cv2.IMREAD_GRAYSCALE)
                    if image is None:
                        raise FootageError(f"{self.source / file}: not an image OpenCV can read")
                    images[index[name]] = image
                yield frame["t"], images
            return
        tiles = [c["tile"] for c in self._meta["cameras"]]
        count = 0
        for frame, sheet in zip(self._meta["frames"], _sheets(self.source), strict=False):
            images = {}
            for name in frame["cameras"]:
                k = index[name]
                (x, y), (cw, ch) = tiles[k], self.sizes[k]
                images[k] = sheet[y:y + ch, x:x + cw]
            count += 1
            yield frame["t"], images
        if count < len(self._meta["frames"]):
            raise FootageError(f"{self.source}: {count} frames, but its sidecar stamps "
                               f"{len(self._meta['frames'])}")


GREY = "Y800"
"""The four-character code of 8-bit grey frames (``cv2.CAP_PROP_CODEC_PIXEL_FORMAT``)."""


def _sheets(video: Path) -> Iterator[np.ndarray]:
    """The grey mosaics of ``video``: a video stored grey decoded here by OpenCV, its frames as
    they are (no pipe: localizing the 1200 mosaics of benchmarks/localize_footage.py took 6-7 s
    of CPU against 7.6 s through a pipe from ffmpeg) in one thread (less CPU than FFmpeg's frame
    threads, docs/cameras.md "Footage"), any other converted to grey by ffmpeg
    (``imageio_ffmpeg``)."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)  # "BGR conversion off"
    try:
        capture = cv2.VideoCapture(str(video), cv2.CAP_FFMPEG,
                                   [cv2.CAP_PROP_CONVERT_RGB, 0, cv2.CAP_PROP_N_THREADS, 1])
    finally:
        cv2.utils.logging.setLogLevel(level)
    code = int(capture.get(cv2.CAP_PROP_CODEC_PIXEL_FORMAT)) if capture.isOpened() else 0
    if code == int.from_bytes(GREY.encode(), "little"):
        try:
            while True:
                ok, sheet = capture.read()
                if not ok:
                    return
                yield sheet
        finally:
            capture.release()
    capture.release()
    reader = imageio_ffmpeg.read_frames(str(video), pix_fmt="gray", bpp=1)
    w, h = next(reader)["size"]
    for raw in reader:
        yield np.frombuffer(raw, dtype=np.uint8).reshape(h, w)


def read_footage(path: str | Path) -> Footage:
    """The footage of a video (with its sidecar), a folder of images with ``footage.json``, or
    a folder whose ``footage.json`` names its video (a run directory)."""
    path = Path(path)
    if path.is_dir():
        sidecar = path / FOLDER_SIDECAR
        if not sidecar.is_file():
            raise FootageError(f"{path}: a folder of footage needs {FOLDER_SIDECAR} (the images "
                               "and their time stamps)")
    elif path.is_file():
        sidecar = sidecar_of(path)
        if not sidecar.is_file():
            raise FootageError(f"{path}: a video without time stamps (its sidecar {sidecar.name}, "
                               "as 'testbed run --footage' writes, is missing)")
    else:
        raise FootageError(f"{path}: no such video or folder")
    try:
        meta = json.loads(sidecar.read_text())
        if meta["format"] != FORMAT:
            raise ValueError(f"format {meta['format']!r}")
        names = [str(c["name"]) for c in meta["cameras"]]
        sizes = [(int(c["width"]), int(c["height"])) for c in meta["cameras"]]
        times = np.array([float(f["t"]) for f in meta["frames"]])
        if path.is_dir() and meta.get("video") is not None:  # a run directory: its video
            path = path / str(meta["video"])
            if not path.is_file():
                raise FootageError(f"{sidecar}: its video {path} is missing")
        robots = int(meta["robots"])
        marker = MarkerSpec(**{k: float(v) for k, v in meta["marker"].items()})
        start = None if meta.get("start") is None else np.asarray(meta["start"], dtype=float)
        if start is not None and start.shape != (robots, 3):
            raise ValueError(f"start must be {robots} poses [x, y, heading]")
        key = "images" if meta.get("video") is None else "cameras"
        for frame in meta["frames"]:
            if set(frame[key]) - set(names):
                raise FootageError(f"{sidecar}: a frame at t = {frame['t']} names a camera "
                                   f"that is not one of {', '.join(names)}")
    except FootageError:
        raise
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise FootageError(f"{sidecar}: not a footage sidecar of format {FORMAT!r} "
                           f"({type(err).__name__}: {err})") from None
    if len(times) == 0 or np.any(np.diff(times) <= 0):
        raise FootageError(f"{sidecar}: its frames' times must be given and increase")
    return Footage(path, names, sizes, robots, marker, start, times, meta)
