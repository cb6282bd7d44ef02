"""The ros2 transport's speed and timing (docs/hardware.md "Lockstep and real time, measured"):
one node process per robot over Cyclone DDS on the loopback interface.

Prints, each with the load average (the machine is shared):
- lockstep, kinematic ``star`` (3 robots): the real-time factor of the run loop over the bus,
  beside in process (goal: at least 100x real time);
- lockstep, PyBullet ``arena-star``: its speed over the bus as a fraction of in process
  (goal: at least 0.8);
- lockstep, a 9-robot chain on ``star``: whether its metrics over the bus are the in-process
  ones (goal: the same; they are bit for bit);
- real time at 10 Hz, ``star``: the command latency (period published to command received)
  p50 / p99 / max, the jitter p99 and the deadlines missed (goal: p99 under 5 ms, none missed
  in 120 s).

The nodes' start (a Python process each, importing the testbed) is not in the timed loop.

    .venv/bin/python benchmarks/ros2_transport.py [--lockstep-seconds 120] [--arena-seconds 20]
        [--realtime-seconds 120]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from testbed.run.rundir import summarize
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario
from testbed.transport.bus import Bus
from testbed.transport.settings import Ros2Settings

DOMAIN = 200 + os.getpid() % 30
"""A DDS domain of this benchmark alone."""


def in_process(name: str, overrides: list[str]) -> tuple[float, dict]:
    """(wall seconds of the run loop, summary) of the run in process."""
    with build_world(load_scenario(name, overrides)) as world:
        record = run_world(world)
        return record.wall_seconds, summarize(world, record)


def over_bus(name: str, overrides: list[str], clock: str = "lockstep"
             ) -> tuple[float, dict, dict]:
    """(wall seconds of the run loop, summary, series) of the run over the bus, the nodes
    started first."""
    launch = (name, *(f"--set={o}" for o in overrides))
    with build_world(load_scenario(name, overrides)) as world:
        with Bus(world, Ros2Settings(domain=DOMAIN, clock=clock, launch=launch)) as bus:
            record = run_world(world, False, bus.decide)
        summary = summarize(world, record)
        series = dict(record.series)
        bus.annotate(series, summary)
        return record.wall_seconds, summary, series


def load() -> str:
    return f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores"


def lockstep_star(seconds: float) -> float:
    overrides = [f"duration={seconds:g}"]
    in_process("star", ["duration=1"])  # compile first
    local, _ = in_process("star", overrides)
    wall, _, _ = over_bus("star", overrides)
    rtf = seconds / wall
    print(f"lockstep star, 3 robots, {seconds:g} s: {rtf:.0f}x real time over the bus "
          f"({wall:.2f} s), {seconds / local:.0f}x in process; goal >= 100x  [{load()}]")
    return rtf


def lockstep_arena(seconds: float) -> float:
    overrides = [f"duration={seconds:g}"]
    local, _ = in_process("arena-star", overrides)
    wall, _, _ = over_bus("arena-star", overrides)
    print(f"lockstep arena-star, 3 robots, {seconds:g} s: {seconds / wall:.1f}x real time over "
          f"the bus, {seconds / local:.1f}x in process: {local / wall:.2f} of in-process speed; "
          f"goal >= 0.8  [{load()}]")
    return local / wall


def chain_of_nine(seconds: float) -> bool:
    overrides = [f"duration={seconds:g}", "strategy.robots=9"]
    _, local = in_process("star", overrides)
    _, bus, _ = over_bus("star", overrides)
    keys = ("straddle_fraction", "c_error_mean", "c_error_p95", "first_straddle_loss_t")
    same = all(local["metrics"][k] == bus["metrics"][k] for k in keys)
    print(f"lockstep star, 9-robot chain, {seconds:g} s: metrics over the bus "
          f"{'the same as' if same else 'DIFFERENT from'} in process: "
          + ", ".join(f"{k} {bus['metrics'][k]}" for k in keys) + f"  [{load()}]")
    return same


def realtime_star(seconds: float) -> dict:
    wall, summary, series = over_bus("star", [f"duration={seconds:g}"], clock="realtime")
    tr = summary["transport"]
    latency = series["command_latency"]
    print(f"realtime star, 10 Hz, {seconds:g} s ({wall:.1f} s wall): command latency p50 "
          f"{1e3 * tr['latency_p50']:.2f} ms, p99 {1e3 * tr['latency_p99']:.2f} ms, max "
          f"{1e3 * tr['latency_max']:.2f} ms over {np.isfinite(latency).sum()} commands; jitter "
          f"p99 {1e3 * tr['jitter_p99']:.2f} ms; {tr['deadline_misses']} deadline(s) missed; "
          f"goal p99 < 5 ms, none missed  [{load()}]")
    return tr


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lockstep-seconds", type=float, default=120.0)
    parser.add_argument("--arena-seconds", type=float, default=20.0)
    parser.add_argument("--realtime-seconds", type=float, default=120.0)
    args = parser.parse_args()
    started = time.perf_counter()
    lockstep_star(args.lockstep_seconds)
    lockstep_arena(args.arena_seconds)
    chain_of_nine(min(args.lockstep_seconds, 30.0))
    realtime_star(args.realtime_seconds)
    print(f"total {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
