"""The lab-side nodes on a replay of footage (docs/hardware.md "Measured"): the publisher's rate,
pose -> flow and pose -> team input latency, the base station's jitter and CPU, the driver's CPU.

Records ``--duration`` seconds (10 by default) of ``arena-star-planar`` with ``--footage`` and
calibrates its cameras (12 rendered views each), then, in one DDS domain, starts three
``testbed node``s, the driver of robot 0 and the base station, each its own process, and replays
the footage through ``testbed localize --publish`` in real time; prints what the publisher and
the base station print when they end, the driver's CPU seconds (its whole life) and what it
prints when it ends (its CPU time a wheel command), and the load average before and after.
``--lockstep`` also replays it once with ``--clock lockstep`` to the base station alone.
Run: PYTHONPATH=. python benchmarks/lab_nodes.py [--duration S] [--lockstep]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

from testbed.cameras.calibrate import calibrate_setup
from testbed.cameras.layout import camera_setup
from testbed.cli import main as testbed
from testbed.errors import placed
from testbed.settings.scenario import load_scenario

SCENARIO = "arena-star-planar"
DOMAIN = 90 + os.getpid() % 10


def _start(argv: list, log: Path) -> subprocess.Popen:
    with open(log, "w") as fh:
        return subprocess.Popen([sys.executable, "-m", "testbed", *map(str, argv)],
                                stdin=subprocess.DEVNULL, stdout=fh, stderr=subprocess.STDOUT,
                                start_new_session=True)


def _stop(processes: list[subprocess.Popen]) -> None:
    for p in processes:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in processes:
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _cpu(process: subprocess.Popen) -> str:
    try:
        times = psutil.Process(process.pid).cpu_times()
    except psutil.NoSuchProcess:
        return "exited before it was measured"
    return f"{times.user + times.system:.2f} s CPU so far"


def replay(tmp: Path, footage: Path, calibration: Path, duration: float) -> list[str]:
    """The real-time replay (module docstring): the lines the publisher and the station print."""
    sets = ["--set", f"duration={duration}", "--domain", DOMAIN]
    started = [_start(["node", i, SCENARIO, *sets], tmp / f"node{i}.log") for i in range(3)]
    try:
        driver = _start(["driver", 0, SCENARIO, "--domain", DOMAIN, "--idle-timeout", 2],
                        tmp / "driver.log")
        started.append(driver)
        station = _start(["base-station", SCENARIO, *sets], tmp / "station.log")
        started.append(station)
        time.sleep(15)  # the nodes' start on a loaded machine: period 0 waits for them anyway
        camera = _start(["localize", footage, "--calibration", calibration, "--publish",
                         "--domain", DOMAIN, "--quiet"], tmp / "camera.log")
        started.append(camera)
        camera.wait(duration + 120)
        station.wait(60)
        driver_cpu = _cpu(driver)
        lines = [(tmp / "camera.log").read_text().strip(), (tmp / "station.log").read_text()
                 .strip(), f"driver of robot 0: {driver_cpu}"]
        driver.wait(60)
        return [*lines, (tmp / "driver.log").read_text().strip()]
    finally:
        _stop(started)


def lockstep(tmp: Path, footage: Path, calibration: Path) -> str:
    """The footage published in lockstep to the base station alone: the publisher's line."""
    station = _start(["base-station", SCENARIO, "--domain", DOMAIN], tmp / "alone.log")
    try:
        time.sleep(5)
        camera = _start(["localize", footage, "--calibration", calibration, "--publish",
                         "--clock", "lockstep", "--domain", DOMAIN, "--quiet"],
                        tmp / "lockstep.log")
        camera.wait(300)
        return (tmp / "lockstep.log").read_text().strip()
    finally:
        _stop([station])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--lockstep", action="store_true", help="also replay it in lockstep")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        assert testbed(["run", SCENARIO, "--set", f"duration={args.duration}", "--footage",
                        "--out", str(tmp / "run"), "--quiet", "--no-report"]) == 0
        scn = load_scenario(SCENARIO, [])
        with placed(scn.origin):
            calibration, _ = calibrate_setup(camera_setup(scn.cameras), 12, seed=0)
        (tmp / "calibration.json").write_text(json.dumps(calibration))
        load = os.getloadavg()[0]
        lines = replay(tmp, tmp / "run", tmp / "calibration.json", args.duration)
        if args.lockstep:
            lines.append(lockstep(tmp, tmp / "run", tmp / "calibration.json"))
        print("\n".join(lines))
        print(f"load {load:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
