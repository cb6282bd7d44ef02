"""Kinematic backend speed on `star`: 3 robots, 0.1 s control period, RK4 step 0.02 s, M = 41.

Prints the warm-up (numba compile) time apart, the median wall time of one
120 s run, the real-time factor, and the time of a batch of 100 seeds run one
after another, then the same 100 seeds on the batch engine (``testbed.run.batch``, bit for bit
the same runs). Goal (docs/performance.md "The benchmarks' history"): 1000x real time for one
run, numerics unchanged.

    .venv/bin/python benchmarks/kinematic_run.py
"""

from __future__ import annotations

import os
import statistics
import time

from testbed.run.batch import run_batch
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario


def one_run(seed: int) -> float:
    with build_world(load_scenario("star", seed=seed)) as world:
        return run_world(world).wall_seconds


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared)")
    started = time.perf_counter()
    one_run(0)
    print(f"warm-up (compile) run: {time.perf_counter() - started:.2f} s")
    walls = [one_run(0) for _ in range(7)]
    wall = statistics.median(walls)
    simulated = load_scenario("star").duration
    print(f"star, one run of {simulated:g} simulated s: median {wall * 1e3:.1f} ms wall "
          f"({wall / simulated * 1e3:.2f} ms per simulated s, {simulated / wall:.0f}x real time)")
    started = time.perf_counter()
    for seed in range(100):
        one_run(seed)
    batch = time.perf_counter() - started
    print(f"batch of 100 seeds (sequential, loop only, world building included): {batch:.2f} s")
    started = time.perf_counter()
    worlds = [build_world(load_scenario("star", seed=seed)) for seed in range(100)]
    try:
        run_batch(worlds)
    finally:
        for world in worlds:
            world.close()
    print(f"the same 100 seeds on the batch engine (world building included): "
          f"{time.perf_counter() - started:.2f} s")


if __name__ == "__main__":
    main()
