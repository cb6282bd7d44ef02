"""Marker error against calibration quality (docs/cameras.md "Calibration").

A lab network (the default 2 x 2 grid with a nominal lens and stated tolerances, as
tests/testbed/cameras/test_calibration.py's) is calibrated from rendered ChArUco boards with 8,
12, 20 and 30 views per camera; planar frames of random poses are rendered through the true
cameras and the markers recovered through: the true cameras, each calibration, the 30-view
calibration with its distortion left uncorrected, with its mounting left uncalibrated (the
nominal pose), and the nominal cameras. Prints one table row each: the calibration's worst
reprojection RMS, focal and position error, and the markers' mean and p95 position and heading
error. Run: PYTHONPATH=. python benchmarks/calibration_quality.py
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np

from testbed.cameras.calibrate import calibrate_setup
from testbed.cameras.calibration_file import read_calibration
from testbed.cameras.calibration_quality import (
    LAB_LENS,
    LAB_TOLERANCE,
    marker_errors,
    with_pose_of,
    without_lens,
)
from testbed.cameras.layout import camera_setup
from testbed.cameras.settings import CameraSettings

LAB = CameraSettings(distortion=LAB_LENS, tolerance=LAB_TOLERANCE)
VIEWS = (8, 12, 20, 30)


def _row(label: str, errors, calibration: dict | None = None) -> str:
    pos, head = errors
    cal = ("{reprojection_rms_px:.3f} | {focal:.3f} | {position:.1f}".format(
        reprojection_rms_px=calibration["reprojection_rms_px"],
        focal=100 * calibration["focal_error_rel"],
        position=1e3 * calibration["position_error_m"]) if calibration else "- | - | -")
    return (f"| {label} | {cal} | {1e3 * pos.mean():.2f} / {1e3 * np.percentile(pos, 95):.2f} | "
            f"{head.mean():.2f} / {np.percentile(head, 95):.2f} | {len(pos)} |")


def main() -> None:
    setup = camera_setup(LAB)
    print("| parameters | RMS (px) | focal error (%) | position error (mm) | "
          "marker position mean / p95 (mm) | heading mean / p95 (deg) | markers |")
    print("|" + "---|" * 7)
    print(_row("true cameras", marker_errors(setup, setup.true_cameras)))
    with tempfile.TemporaryDirectory() as tmp:
        fitted = {}
        for views in VIEWS:
            start = time.perf_counter()
            calibration, summary = calibrate_setup(setup, views, seed=0)
            seconds = time.perf_counter() - start
            path = Path(tmp) / f"calibration-{views}.json"
            path.write_text(json.dumps(calibration))
            fitted[views] = (read_calibration(path), summary)
            print(_row(f"calibrated, {views} views ({seconds:.1f} s)",
                       marker_errors(setup, fitted[views][0]), summary))
    cameras, summary = fitted[VIEWS[-1]]
    print(_row(f"{VIEWS[-1]} views, distortion uncorrected",
               marker_errors(setup, without_lens(cameras)), summary))
    print(_row(f"{VIEWS[-1]} views, mounting uncalibrated",
               marker_errors(setup, with_pose_of(cameras, setup.cameras)), summary))
    print(_row("nominal (no calibration)", marker_errors(setup, setup.cameras)))


if __name__ == "__main__":
    main()
