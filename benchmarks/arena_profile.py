"""Where a 30 s ``arena-star`` run's loop spends its time: cProfile of ``run_world`` after a
warm-up run, the functions with the most own time, and each part's share (PyBullet's physics
and its other calls, the onboard drive, the arena backend and its fault checks, the team and
its strategy, the runner, sensors and the recorder) of the profiled loop. docs/design.md
"Performance".

    .venv/bin/python benchmarks/arena_profile.py [SCENARIO]
"""

from __future__ import annotations

import collections
import cProfile
import os
import pstats
import sys
from pathlib import Path

from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario

PARTS = {
    "the onboard drive (robots/drive/)": "robots/drive/",
    "the rest of robots/ (team, strategy)": "robots/",
    "arena backend and faults (testbed/sim/)": "testbed/sim/",
    "runner (testbed/run/)": "testbed/run/",
    "sensors and localizers (testbed/sensors/)": "testbed/sensors/",
}
PHYSICS = "stepSimulation"
ROOT = str(Path(__file__).resolve().parents[1]) + os.sep


def one_run(name: str) -> None:
    with build_world(load_scenario(name, ["duration=30"], seed=0)) as world:
        run_world(world)


def part_of(path: str, name: str) -> str:
    """PyBullet's physics, its other calls, or the first of ``PARTS`` whose path is in ``path``."""
    if PHYSICS in name:
        return "PyBullet physics (stepSimulation)"
    if "pybullet" in name:
        return "other PyBullet calls"
    return next((label for label, part in PARTS.items() if part in path),
                "numpy, numba and the rest")


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "arena-star"
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared); {name}, 30 s")
    one_run(name)
    profile = cProfile.Profile()
    profile.runcall(one_run, name)
    stats = pstats.Stats(profile)
    own = {where: entry[2] for where, entry in stats.stats.items()}
    calls = {where: entry[1] for where, entry in stats.stats.items()}
    total = sum(own.values())
    print(f"profiled run: {total * 1e3:.0f} ms, {30 / total:.1f}x real time "
          "(cProfile inflates Python calls)")
    shares = collections.Counter()
    for (path, _, fname), seconds in own.items():
        shares[part_of(path, fname)] += seconds
    for label, seconds in shares.most_common():
        print(f"  {label:44s} {seconds / total:6.1%} own time")
    print("most own time:")
    for where, seconds in sorted(own.items(), key=lambda kv: -kv[1])[:16]:
        path, line, fname = where
        print(f"  {seconds * 1e3:7.1f} ms {calls[where]:>7} calls  "
              f"{path.removeprefix(ROOT)}:{line}({fname})")


if __name__ == "__main__":
    main()
