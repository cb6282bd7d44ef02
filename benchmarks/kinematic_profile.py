"""Where one 120 s `star` run's loop spends its time: cProfile of ``run_world`` after a warm-up
run, the functions with the most own time, and each part's share (the team engine, the paper
strategy, the testbed's Stepper, sensors and kinematic step) of the profiled loop.
docs/performance.md "The benchmarks' history".

    .venv/bin/python benchmarks/kinematic_profile.py
"""

from __future__ import annotations

import collections
import cProfile
import os
import pstats
from pathlib import Path

from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario

PARTS = {
    "team engine (robots/team/engine.py)": "robots/team/engine.py",
    "the rest of robots/": "robots/",
    "Stepper and decide (testbed/run/runner.py)": "testbed/run/runner.py",
    "sensors (testbed/sensors/)": "testbed/sensors/",
    "kinematic step and checks (testbed/sim/)": "testbed/sim/",
}


ROOT = str(Path(__file__).resolve().parents[1]) + os.sep


def one_run() -> None:
    with build_world(load_scenario("star", seed=0)) as world:
        run_world(world)


def part_of(path: str) -> str:
    """The first of ``PARTS`` whose path is in ``path``."""
    return next((label for label, part in PARTS.items() if part in path),
                "numpy, numba and the rest")


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared)")
    one_run()
    profile = cProfile.Profile()
    profile.runcall(one_run)
    stats = pstats.Stats(profile)
    own = {where: entry[2] for where, entry in stats.stats.items()}
    total = sum(own.values())
    print(f"profiled run: {total * 1e3:.0f} ms (cProfile inflates Python calls)")
    shares = collections.Counter()
    for (path, _, _), seconds in own.items():
        shares[part_of(path)] += seconds
    for label, seconds in shares.most_common():
        print(f"  {label:44s} {seconds / total:6.1%} own time")
    print("most own time:")
    for (path, line, name), seconds in sorted(own.items(), key=lambda kv: -kv[1])[:12]:
        print(f"  {seconds * 1e3:7.1f} ms  {path.removeprefix(ROOT)}:{line}({name})")


if __name__ == "__main__":
    main()
