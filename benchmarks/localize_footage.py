"""``testbed localize`` on a 120 s mosaic video (docs/cameras.md "Footage"); goal 25x real time.

Runs ``arena-star-planar`` for 120 s with ``--footage`` (the frames its localizer searched, one
2 x 2 mosaic of 640 x 480 cameras per 0.1 s control period) and a calibration of its cameras,
then runs ``testbed localize`` on the footage and prints what its ``summary.json`` says: the
footage's seconds over the command's wall seconds (reading the footage to writing the poses),
and over its CPU seconds (its own and ffmpeg's, what one free core would give), beside the
goal, with the load average, and the largest difference from the poses the run measured.
``--ffv1`` also localizes the footage transcoded to FFV1 (the codec of earlier versions);
``--repeats N`` localizes it N times (on a shared machine one figure moves with the load).
Run: PYTHONPATH=. python benchmarks/localize_footage.py [--duration S] [--ffv1] [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import imageio_ffmpeg
import numpy as np

from testbed.cameras.calibrate import calibrate_setup
from testbed.cameras.layout import camera_setup
from testbed.cli import main as testbed
from testbed.run.rundir import execute
from testbed.settings.scenario import load_scenario

GOAL = 25.0


def localize(video: Path, calibration: Path, out: Path, measured: np.ndarray) -> str:
    """``testbed localize`` on ``video``: its real-time factors and the largest difference."""
    load = os.getloadavg()[0]
    assert testbed(["localize", str(video), "--calibration", str(calibration), "--out",
                    str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    diff = np.abs(measured - np.load(out / "poses.npz")["xy"]).max()
    return (f"{summary['frames']} mosaics ({video.stat().st_size / 1e6:.0f} MB) in "
            f"{summary['wall_seconds']:.1f} s wall, {summary['cpu_seconds']:.1f} s CPU: "
            f"{summary['realtime_factor']:.1f}x real time by the wall clock, "
            f"{summary['cpu_realtime_factor']:.1f}x per CPU second (goal {GOAL:g}x; load "
            f"{load:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores); largest "
            f"difference from the run's measured positions {diff:.3g} m")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=120.0)
    parser.add_argument("--ffv1", action="store_true", help="also localize it as FFV1")
    parser.add_argument("--repeats", type=int, default=1, help="localize it this many times")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        scn = load_scenario("arena-star-planar", [f"duration={args.duration}"])
        calibration, _ = calibrate_setup(camera_setup(scn.cameras), 30, seed=0)
        (tmp / "calibration.json").write_text(json.dumps(calibration))
        scn = load_scenario("arena-star-planar", [
            f"duration={args.duration}", f'cameras.calibration="{tmp / "calibration.json"}"'])
        start = time.perf_counter()
        execute(scn, tmp / "run", figures=False, footage=True)
        print(f"run with footage: {time.perf_counter() - start:.1f} s for {args.duration:g} s")
        measured = np.load(tmp / "run" / "run.npz")["measured_xy"]
        video = tmp / "run" / "footage.mkv"
        for k in range(args.repeats):
            print("localize:", localize(video, tmp / "calibration.json", tmp / f"poses-{k}",
                                        measured))
        if args.ffv1:
            (tmp / "ffv1").mkdir()
            shutil.copy(tmp / "run" / "footage.json", tmp / "ffv1" / "footage.json")
            subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(video),
                            "-c:v", "ffv1", "-pix_fmt", "gray", str(tmp / "ffv1" / video.name)],
                           check=True)
            print("as FFV1:", localize(tmp / "ffv1" / video.name, tmp / "calibration.json",
                                        tmp / "poses-ffv1", measured))


if __name__ == "__main__":
    main()
