"""Where a 30 s ``arena-star`` run's loop spends its time. First by the wall clock, without a
profiler: the run, PyBullet's ``stepSimulation`` inside it (the robots driving, so dearer than
bare physics of robots standing still), the rest of the simulator's ``step`` (drive, motors,
contacts, fault checks) and the rest of the loop (localizer, strategy, recorder); bare physics
of the same world with the robots standing and driving (the loop's ceiling), and bare physics of
the run's own wheel commands replayed (the same motion, without the Python between the physics
steps: what ``stepSimulation`` costs in the loop beyond it is the loop's doing). Then cProfile
of ``run_world`` after a warm-up run: the functions with the most own time and each part's share
(PyBullet's physics and its other calls, the onboard drive, the arena backend and its fault
checks, the team and its strategy, the runner, sensors) of the profiled loop. docs/performance.md
"Where the batch and arena goals stand".

    .venv/bin/python benchmarks/arena_profile.py [SCENARIO]
"""

from __future__ import annotations

import collections
import cProfile
import os
import pstats
import sys
import time
from pathlib import Path

import numpy as np
import pybullet as p

from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario
from testbed.sim.pybullet_sim import PyBulletSimulator

PARTS = {
    "the onboard drive (robots/drive/)": "robots/drive/",
    "the rest of robots/ (team, strategy)": "robots/",
    "arena backend and faults (testbed/sim/)": "testbed/sim/",
    "runner (testbed/run/)": "testbed/run/",
    "sensors and localizers (testbed/sensors/)": "testbed/sensors/",
}
PHYSICS = "stepSimulation"
ROOT = str(Path(__file__).resolve().parents[1]) + os.sep


def one_run(name: str, seconds: float = 30.0) -> tuple[float, np.ndarray]:
    """A run of scenario ``name``; its loop's wall-clock seconds and the robots' end poses."""
    with build_world(load_scenario(name, [f"duration={seconds}"], seed=0)) as world:
        return run_world(world).wall_seconds, world.simulator.poses()


def split(name: str, seconds: float = 30.0) -> tuple[dict, list]:
    """Wall-clock seconds of a run, of ``stepSimulation`` and of ``PyBulletSimulator.step``, and
    its robots' end poses (``end``); the wheel commands the run gave its motors, in order."""
    spent, commands = {"physics": 0.0, "step": 0.0}, []

    def timed(f, key):
        def call(*args, **kwargs):
            started = time.perf_counter()
            try:
                return f(*args, **kwargs)
            finally:
                spent[key] += time.perf_counter() - started
        return call

    def kept(self, wheels):
        commands.append(np.array(wheels, dtype=float))
        return apply(self, wheels)

    physics, step, apply = p.stepSimulation, PyBulletSimulator.step, PyBulletSimulator._apply
    p.stepSimulation = timed(physics, "physics")
    PyBulletSimulator.step = timed(step, "step")
    PyBulletSimulator._apply = kept
    try:
        spent["run"], spent["end"] = one_run(name, seconds)
    finally:
        p.stepSimulation, PyBulletSimulator.step, PyBulletSimulator._apply = physics, step, apply
    return spent, commands


def replayed_physics(name: str, commands: list, seconds: float = 30.0
                     ) -> tuple[float, np.ndarray]:
    """Wall-clock seconds of bare ``stepSimulation`` driving a fresh world of ``name`` with a
    run's own wheel commands (the first is the build's standstill), and the robots' end poses
    (those the run left them at if the replay is faithful): the loop's motion without the
    Python between the physics steps."""
    with build_world(load_scenario(name, [f"duration={seconds}"], seed=0)) as world:
        sim = world.simulator
        sim.reset(world.initial_poses, 0.0)
        spent = 0.0
        for wheels in commands[1:]:
            sim._apply(wheels)
            started = time.perf_counter()
            for _ in range(sim._substeps):
                p.stepSimulation(physicsClientId=sim.client)
            spent += time.perf_counter() - started
        sim._read_states()
        return spent, sim.poses()


def part_of(path: str, name: str) -> str:
    """PyBullet's physics, its other calls, or the first of ``PARTS`` whose path is in ``path``."""
    if PHYSICS in name:
        return "PyBullet physics (stepSimulation)"
    if "pybullet" in name:
        return "other PyBullet calls"
    return next((label for label, part in PARTS.items() if part in path),
                "numpy, numba and the rest")


def bare_physics(name: str, steps: int = 2400) -> tuple[float, float]:
    """Real-time factors of bare ``stepSimulation`` in the world of ``name``: the robots standing
    at their start, then driving with their wheels held at 8 and 9 rad/s (a curve)."""
    with build_world(load_scenario(name, ["duration=30"], seed=0)) as world:
        sim = world.simulator
        sim.reset(world.initial_poses, 0.0)

        def rtf() -> float:
            started = time.perf_counter()
            for _ in range(steps):
                p.stepSimulation(physicsClientId=sim.client)
            return steps / sim.settings.physics_rate / (time.perf_counter() - started)

        standing = rtf()
        sim._apply(np.tile([8.0, 9.0], (sim.n_robots, 1)))
        for _ in range(int(sim.settings.physics_rate)):  # up to speed
            p.stepSimulation(physicsClientId=sim.client)
        return standing, rtf()


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "arena-star"
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared); {name}, 30 s")
    one_run(name)
    spent, commands = split(name)
    run, physics, step = spent["run"], spent["physics"], spent["step"]
    print(f"wall clock: run {run * 1e3:.0f} ms ({30 / run:.1f}x real time); stepSimulation "
          f"{physics * 1e3:.0f} ms ({30 / physics:.1f}x), the rest of the simulator's step "
          f"{(step - physics) * 1e3:.0f} ms, the rest of the loop {(run - step) * 1e3:.0f} ms")
    standing, driving = bare_physics(name)
    print(f"bare stepSimulation, same world: robots standing {standing:.1f}x, driving (wheels "
          f"held at 8, 9 rad/s) {driving:.1f}x")
    replay, poses = replayed_physics(name, commands)
    same = "the same" if np.array_equal(poses, spent["end"]) else "NOT the same"
    print(f"bare stepSimulation of the run's own wheel commands replayed: {30 / replay:.1f}x "
          f"(end poses {same} as the run's): the loop's motion without the Python between")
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
