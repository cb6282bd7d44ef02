"""``testbed localize`` on a 120 s mosaic video (docs/cameras.md "Footage"); goal 25x real time.

Runs ``arena-star-planar`` for 120 s with ``--footage`` (the frames its localizer searched, one
2 x 2 mosaic per control period, FFV1) and a calibration of its cameras, then localizes the
footage and prints the frames, the wall time, the real-time factor and the largest difference
from the poses the run measured. Run: PYTHONPATH=. python benchmarks/localize_footage.py
[--duration S]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from testbed.cameras.calibrate import calibrate_setup
from testbed.cameras.calibration_file import read_calibration
from testbed.cameras.footage import read_footage
from testbed.cameras.layout import camera_setup
from testbed.cameras.replay import localize_footage
from testbed.run.rundir import execute
from testbed.settings.scenario import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=120.0)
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
        run_seconds = time.perf_counter() - start
        video = tmp / "run" / "footage.mkv"
        cameras = read_calibration(tmp / "calibration.json")
        start = time.perf_counter()
        footage = read_footage(video)
        result = localize_footage(footage, cameras)
        seconds = time.perf_counter() - start
        run = np.load(tmp / "run" / "run.npz")
        diff = np.abs(run["measured_xy"] - result.pose[..., :2]).max()
        span = len(result.t) * scn.control_period
        print(f"run with footage: {run_seconds:.1f} s for {args.duration:g} s "
              f"({video.stat().st_size / 1e6:.0f} MB of footage)")
        print(f"localize: {len(result.t)} mosaic frames ({len(footage.names)} cameras) in "
              f"{seconds:.2f} s: {span / seconds:.1f}x real time (goal 25x); largest "
              f"difference from the run's measured positions {diff:.3g} m")


if __name__ == "__main__":
    main()
