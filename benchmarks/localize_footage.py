"""``testbed localize`` on a 120 s mosaic video (docs/cameras.md "Footage"); goal 25x real time.

Runs ``arena-star-planar`` for 120 s with ``--footage`` (the frames its localizer searched, one
2 x 2 mosaic of 640 x 480 cameras per 0.1 s control period) and a calibration of its cameras,
then runs ``testbed localize`` on the footage and prints what its ``summary.json`` says: the
footage's seconds over the command's wall seconds (reading the footage to writing the poses),
and over its CPU seconds (its own and ffmpeg's, what one free core would give), beside the
goal, with the load average, and the largest difference from the poses the run measured.
``--ffv1`` also localizes the footage transcoded to FFV1 (the codec of earlier versions);
``--repeats N`` localizes it N times (on a shared machine one figure moves with the load);
``--stages`` also localizes it in this process with a timer about each stage and prints the CPU
a mosaic of each (docs/cameras.md "Footage": where the time goes).
Run: PYTHONPATH=. python benchmarks/localize_footage.py [--duration S] [--ffv1] [--repeats N]
[--stages]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import imageio_ffmpeg
import numpy as np

from testbed.cameras import detect, footage, replay
from testbed.cameras.calibrate import calibrate_setup
from testbed.cameras.calibration_file import read_calibration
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


STAGES = {"decoding": (footage, "_sheets"),
          "whole-frame search, each marker again magnified": (detect.MarkerDetector, "detect"),
          "search about missed markers": (detect.MarkerDetector, "detect_near"),
          "recovery and fusion (locate)": (replay, "locate")}


@contextmanager
def _timed(spent: dict[str, float]):
    """Each of ``STAGES`` wrapped in a timer of this thread's CPU (a generator's: each item)."""

    def timer(name, function):
        def timed(*args, **kwargs):
            start = time.thread_time()
            try:
                return function(*args, **kwargs)
            finally:
                spent[name] += time.thread_time() - start
        return timed

    def timed_items(name, generator):
        def items(*args):
            it, step = generator(*args), timer(name, next)
            while True:
                try:
                    yield step(it)
                except StopIteration:
                    return
        return items

    saved = {name: getattr(owner, attr) for name, (owner, attr) in STAGES.items()}
    try:
        for name, (owner, attr) in STAGES.items():
            spent[name] = 0.0
            wrap = timed_items if attr == "_sheets" else timer
            setattr(owner, attr, wrap(name, saved[name]))
        yield
    finally:
        for name, (owner, attr) in STAGES.items():
            setattr(owner, attr, saved[name])


def stages(video: Path, calibration: Path) -> dict[str, float]:
    """The CPU (ms) a mosaic of each stage of localizing ``video`` in this process."""
    shot = footage.read_footage(video)
    have = {c.name: c for c in read_calibration(calibration)}
    spent: dict[str, float] = {}
    with _timed(spent):
        start, own = time.process_time(), time.thread_time()
        replay.localize_footage(shot, tuple(have[name] for name in shot.names))
        total, own = time.process_time() - start, time.thread_time() - own
    spent["the rest of the loop"] = own - sum(spent.values())
    spent["other threads (FFmpeg's decoding, OpenCV's workers)"] = total - own
    spent["all"] = total
    return {name: 1e3 * seconds / len(shot.times) for name, seconds in spent.items()}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=120.0)
    parser.add_argument("--ffv1", action="store_true", help="also localize it as FFV1")
    parser.add_argument("--repeats", type=int, default=1, help="localize it this many times")
    parser.add_argument("--stages", action="store_true", help="also time each stage")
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
        if args.stages:
            spent = stages(video, tmp / "calibration.json")
            print("stages:", "; ".join(f"{name} {ms:.2f}" for name, ms in spent.items()),
                  f"ms of CPU a mosaic (load {os.getloadavg()[0]:.1f})")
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
