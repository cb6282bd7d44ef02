"""The batch engine (testbed.run.batch) on `star`: throughput and memory against batch size.

A batch of B seeds of the 120 s star (3 robots, 1200 control periods each) runs in lockstep;
the figure is robot control steps per second (B x 3 x 1200 / wall), beside the same B runs
one after another (``run_world``), the goal (3e6, about 100x the 3.1e4 of one run alone) and
the arithmetic limit: the flow evaluations of one robot control step (4 per RK4 substep,
1 for the probe) times the cost of one evaluation of the compiled kernel. Where the time
goes is printed too: the teams' strategies (``runner.decide_all``) and, within them, the
trackers' commands (batched by ``command_trackers``, docs/trackers.md "Batches"), the one compiled
integration of the batch (``advance_together``) and the rest of each run's ``Stepper``
(sensing, recording, domain checks). Memory: the recorded series per run and the process's
peak resident set so far. On a shared machine the wall-clock figures carry the others' load;
the CPU-time figures (``time.process_time``) beside them are this process's own.

Last, what a study gains from runs that share their case's traced truth (``build_truth``): the
held-out gyre case ``gyre0`` (a PIM truth) for 4 seeds, built, run and scored on the engine
against each run alone with its truth built afresh, as every run did before the truth was shared.

    .venv/bin/python benchmarks/batch_engine.py
"""

from __future__ import annotations

import os
import resource
import time

import numba
import numpy as np

import robots.team.engine as engine
import testbed.groundtruth.truths as truths
import testbed.run.batch as batch
from testbed.run.rundir import summarize
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import build_flow, load_scenario
from testbed.sim.settings import substeps
from testbed.studies.case_generator import load_suite

GOAL = 3e6
ANCHOR = 3.1e4
SIZES = (1, 8, 32, 128)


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


TIMED = {"decide": (batch, "decide_all"), "trackers": (engine, "command_trackers"),
         "advance": (batch, "advance_together")}
"""The functions timed inside the batch engine: the teams' strategies, the trackers' commands
within them (``robots.team.tracker.command_trackers``, as the chains call it) and the one
compiled integration."""


class Timers:
    """Wall seconds spent in each of ``TIMED``'s functions while the block runs."""

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(TIMED, 0.0)
        self._originals = {key: getattr(module, name) for key, (module, name) in TIMED.items()}

    def _timed(self, key: str):
        original = self._originals[key]

        def timed(*args):
            started = time.perf_counter()
            try:
                return original(*args)
            finally:
                self.seconds[key] += time.perf_counter() - started

        return timed

    def __enter__(self) -> Timers:
        for key, (module, name) in TIMED.items():
            setattr(module, name, self._timed(key))
        return self

    def __exit__(self, *exc) -> None:
        for key, (module, name) in TIMED.items():
            setattr(module, name, self._originals[key])


def measure(size: int) -> dict:
    scns = [load_scenario("star", seed=seed) for seed in range(size)]
    worlds = [build_world(scn) for scn in scns]
    try:
        with Timers() as timers:
            started, cpu = time.perf_counter(), time.process_time()
            records = batch.run_batch(worlds)
            wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    finally:
        for world in worlds:
            world.close()
    alone = alone_cpu = 0.0
    for scn in scns:
        with build_world(scn) as world:
            started, used = time.perf_counter(), time.process_time()
            run_world(world)
            alone += time.perf_counter() - started
            alone_cpu += time.process_time() - used
    steps = sum(len(r.series["t"]) * r.series["true_xy"].shape[1] for r in records)
    return {"size": size, "steps": steps, "wall": wall, "alone": alone, "cpu": cpu,
            "alone_cpu": alone_cpu,
            **timers.seconds,
            "series_mb": sum(v.nbytes for v in records[0].series.values()) / 1e6,
            "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3}


def shared_truth(seeds: int = 4) -> tuple[float, float]:
    """Seconds per run of the held-out case ``gyre0`` (build, run, score): each alone with its
    truth built afresh, and together on the engine sharing it."""
    case = next(c for c in load_suite("heldout").cases if c.label.startswith("gyre0"))
    scns = [load_scenario(case.scenario, list(case.overrides), seed) for seed in range(seeds)]
    started = time.perf_counter()
    for scn in scns:
        truths._shared.clear()
        with build_world(scn) as world:
            summarize(world, run_world(world))
    alone = (time.perf_counter() - started) / seeds
    truths._shared.clear()
    started = time.perf_counter()
    for _, worlds, records in batch.batched_runs(scns):
        for world, record in zip(worlds, records, strict=True):
            summarize(world, record)
    return alone, (time.perf_counter() - started) / seeds


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared)")
    scn = load_scenario("star")
    evaluations = 4 * substeps(scn.control_period, scn.backend_settings.rk4_step) + 1
    cost = evaluation_cost()  # CPU-bound and short: the best of a few takes the load out
    cost = min([cost] + [evaluation_cost() for _ in range(4)])
    limit = 1.0 / (evaluations * cost)
    print(f"arithmetic limit: {evaluations} flow evaluations per robot control step x "
          f"{cost * 1e9:.0f} ns = {limit:.3g} robot control steps/s")
    measure(1)  # compile
    print("steps/s: robot control steps per second, wall clock (CPU time); the shares are of the "
          "lockstep batch's wall time")
    print(f"{'batch':>5} {'steps/s':>18} {'alone':>18} {'speedup':>7} {'goal':>6} "
          f"{'of limit':>8} {'strategy':>8} {'trackers':>8} {'physics':>7} {'stepper':>7} "
          f"{'series/run':>10} {'peak RSS':>8}")
    for size in SIZES:
        m = measure(size)
        rate, alone = m["steps"] / m["wall"], m["steps"] / m["alone"]
        cpu_rate, alone_cpu = m["steps"] / m["cpu"], m["steps"] / m["alone_cpu"]
        shares = [m["decide"], m["trackers"], m["advance"],
                  m["wall"] - m["decide"] - m["advance"]]
        cells = (" ".join(f"{x / m['wall']:>{w}.0%}"
                          for x, w in zip(shares, (8, 8, 7, 7), strict=True))
                 if m["advance"] else f"{'(alone: no lockstep)':>33}")
        print(f"{size:>5} {rate:>8.3g} ({cpu_rate:>7.3g}) {alone:>8.3g} ({alone_cpu:>7.3g}) "
              f"{rate / alone:>6.2f}x {GOAL:>6.0e} {cpu_rate / limit:>7.1%} {cells} "
              f"{m['series_mb']:>8.2f}MB {m['rss_mb']:>6.0f}MB")
    print(f"anchor: one run alone {ANCHOR:.2g} robot control steps/s on a quiet machine "
          '(docs/performance.md "The benchmarks")')
    alone, shared = shared_truth()
    print(f"held-out case gyre0 (PIM truth), 4 seeds, seconds per run built, run and scored: "
          f"{alone:.2f} alone with its own truth, {shared:.2f} on the engine sharing it "
          f"({alone / shared:.1f}x)")


if __name__ == "__main__":
    main()
