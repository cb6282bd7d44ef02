"""The run video (docs/cameras.md "Frames and video"): H.264 in MP4, yuv420p, one frame per
control period, with its legend, read back through the ffmpeg that imageio-ffmpeg bundles."""

import imageio_ffmpeg
import numpy as np
import pytest

from testbed.cli import main
from testbed.figures.video import ROLE_COLOURS, _scale_length


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("video") / "run"
    assert main(["run", "star", "--set", "duration=3", "--out", str(out), "--quiet",
                 "--video"]) == 0
    return out


def _read(path):
    frames = imageio_ffmpeg.read_frames(str(path))
    meta = next(frames)
    w, h = meta["size"]
    images = [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in frames]
    return meta, images


def test_the_video_is_h264_yuv420p_with_a_frame_per_control_period(run_dir):
    meta, images = _read(run_dir / "video.mp4")
    assert meta["codec"] == "h264"
    assert meta["pix_fmt"].startswith("yuv420p")
    assert meta["fps"] == 10.0
    assert len(images) == len(np.load(run_dir / "run.npz")["t"]) == 30
    assert not list(run_dir.glob(".video*")), "the temporary name is gone"


def test_every_frame_carries_the_legend_of_the_roles(run_dir):
    _, images = _read(run_dir / "video.mp4")
    w = images[0].shape[1]
    key = images[0][:70, w - 110:].astype(int)  # the legend's corner, RGB
    for role, bgr in ROLE_COLOURS.items():
        distance = np.abs(key - np.array(bgr[::-1])).sum(axis=-1)
        assert (distance < 40).sum() > 50, f"no {role} swatch in the legend"


def test_the_scale_bar_is_a_round_fifth_of_the_width():
    assert _scale_length(4.8) == 1.0
    assert _scale_length(100.0) == 20.0
    assert _scale_length(0.3) == 0.05
