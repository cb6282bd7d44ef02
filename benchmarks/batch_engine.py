"""The batch engine (testbed.run.batch) on `star`: throughput and memory against batch size.

A batch of B seeds of the 120 s star (3 robots, 1200 control periods each) runs in lockstep;
the figure is robot control steps per second (B x 3 x 1200 / wall), beside the same B runs
one after another (``run_world``), the goal (3e6, about 100x the 3.1e4 of one run alone) and
the arithmetic limit: the flow evaluations of one robot control step (4 per RK4 substep,
1 for the probe) times the cost of one evaluation of the compiled kernel. Where the time
goes is printed too: the teams' strategies (``runner.decide``), the one compiled
integration of the batch (``advance_together``) and the rest of each run's ``Stepper``
(sensing, recording, domain checks). Memory: the recorded series per run and the process's
peak resident set so far.

    .venv/bin/python benchmarks/batch_engine.py
"""

from __future__ import annotations

import os
import resource
import time

import numba
import numpy as np

import testbed.run.batch as batch
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import build_flow, load_scenario
from testbed.sim.settings import substeps

GOAL = 3e6
ANCHOR = 3.1e4
SIZES = (1, 8, 32)


def evaluation_cost(scenario: str = "star", n: int = 200_000) -> float:
    """Seconds per evaluation of the scenario's compiled flow kernel, in a compiled loop."""
    compiled = build_flow(load_scenario(scenario)).compiled()
    kernel = compiled.kernel

    @numba.njit
    def sweep(p, xy):
        total = 0.0
        for i in range(xy.shape[0]):
            u, v = kernel(0.1 * i, xy[i, 0], xy[i, 1], p)
            total += u + v
        return total

    xy = np.random.default_rng(0).uniform([1.0, 1.0], [4.0, 4.5], size=(n, 2))
    sweep(compiled.params, xy)
    started = time.perf_counter()
    sweep(compiled.params, xy)
    return (time.perf_counter() - started) / n


class Timers:
    """Wall seconds spent in ``decide`` and ``advance_together`` inside the batch engine."""

    def __init__(self) -> None:
        self.decide = self.advance = 0.0
        self._decide, self._advance = batch.decide, batch.advance_together

    def __enter__(self) -> Timers:
        def decide(*args):
            started = time.perf_counter()
            try:
                return self._decide(*args)
            finally:
                self.decide += time.perf_counter() - started

        def advance(*args):
            started = time.perf_counter()
            try:
                return self._advance(*args)
            finally:
                self.advance += time.perf_counter() - started

        batch.decide, batch.advance_together = decide, advance
        return self

    def __exit__(self, *exc) -> None:
        batch.decide, batch.advance_together = self._decide, self._advance


def measure(size: int) -> dict:
    scns = [load_scenario("star", seed=seed) for seed in range(size)]
    worlds = [build_world(scn) for scn in scns]
    try:
        with Timers() as timers:
            started = time.perf_counter()
            records = batch.run_batch(worlds)
            wall = time.perf_counter() - started
    finally:
        for world in worlds:
            world.close()
    started = time.perf_counter()
    for scn in scns:
        with build_world(scn) as world:
            run_world(world)
    alone = time.perf_counter() - started
    steps = sum(len(r.series["t"]) * r.series["true_xy"].shape[1] for r in records)
    return {"size": size, "steps": steps, "wall": wall, "alone": alone,
            "decide": timers.decide, "advance": timers.advance,
            "series_mb": sum(v.nbytes for v in records[0].series.values()) / 1e6,
            "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3}


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared)")
    scn = load_scenario("star")
    evaluations = 4 * substeps(scn.control_period, scn.kinematic.rk4_step) + 1
    cost = evaluation_cost()
    limit = 1.0 / (evaluations * cost)
    print(f"arithmetic limit: {evaluations} flow evaluations per robot control step x "
          f"{cost * 1e9:.0f} ns = {limit:.3g} robot control steps/s")
    measure(1)  # compile
    print(f"{'batch':>5} {'steps/s':>9} {'alone':>9} {'speedup':>7} {'goal':>7} "
          f"{'of limit':>8} {'strategy':>8} {'physics':>7} {'stepper':>7} "
          f"{'series/run':>10} {'peak RSS':>8}")
    for size in SIZES:
        m = measure(size)
        rate, alone = m["steps"] / m["wall"], m["steps"] / m["alone"]
        rest = m["wall"] - m["decide"] - m["advance"]
        print(f"{size:>5} {rate:>9.3g} {alone:>9.3g} {rate / alone:>6.2f}x {GOAL:>7.0e} "
              f"{rate / limit:>7.1%} {m['decide'] / m['wall']:>8.0%} "
              f"{m['advance'] / m['wall']:>7.0%} {rest / m['wall']:>7.0%} "
              f"{m['series_mb']:>8.2f}MB {m['rss_mb']:>6.0f}MB")
    print(f"anchor: one run alone {ANCHOR:.2g} robot control steps/s on a quiet machine "
          '(docs/design.md "Performance")')


if __name__ == "__main__":
    main()
