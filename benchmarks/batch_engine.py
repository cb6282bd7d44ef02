"""The batch engine (testbed.run.batch) on `star`: throughput and memory against batch size.

A batch of B seeds of the 120 s star (3 robots, 1200 control periods each) runs on the engine,
which takes it to the compiled batch period (``testbed.run.compiled_batch``); the figure is
robot control steps per second (B x 3 x 1200 / wall), beside the same B runs one after another
(``run_world``), the same B runs in lockstep on the stepper (the engine before the compiled
period, ``batch._lockstep``), the goal (half the arithmetic limit, docs/performance.md) and
the arithmetic limit: the flow evaluations of one robot control step (4 per RK4 substep, 1 for
the probe) times the cost of one evaluation of the compiled kernel. Where the compiled batch's
time goes is printed too: the ``decide`` kernel (samples, trackers, straddlers, filter), numpy's
saturation and through-water velocity, the ``advance`` kernel (integration, domain check,
sensing) and the rest (setup, the records). Memory: the recorded series per run and the
process's peak resident set so far. On a shared machine the wall-clock figures carry the
others' load; the CPU-time figures (``time.process_time``) beside them are this process's own.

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

import testbed.groundtruth.truths as truths
import testbed.run.batch as batch
import testbed.run.compiled_batch as compiled_batch
from testbed.run.rundir import summarize
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import build_flow, load_scenario
from testbed.sim.settings import substeps
from testbed.studies.case_generator import load_suite

GOAL_OF_LIMIT = 0.5
ANCHOR = 3.1e4
SIZES = (1, 8, 32, 128)


def evaluation_cost(scenario: str = "star", n: int = 200_000) -> float:
    """CPU seconds per evaluation of the scenario's compiled flow kernel, in a compiled loop."""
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
    started = time.process_time()  # CPU time, as the rates it is set against
    sweep(compiled.params, xy)
    return (time.process_time() - started) / n


class Timers:
    """Wall seconds spent in the compiled batch's ``decide`` and ``advance`` kernels and in its
    numpy saturation while the block runs."""

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(("decide", "saturate", "advance"), 0.0)
        self._kernels, self._saturate = compiled_batch.kernels, compiled_batch.saturate

    def _timed(self, key: str, original):
        def timed(*args):
            started = time.perf_counter()
            try:
                return original(*args)
            finally:
                self.seconds[key] += time.perf_counter() - started

        return timed

    def __enter__(self) -> Timers:
        def kernels(kernel):
            decide, advance = self._kernels(kernel)
            return self._timed("decide", decide), self._timed("advance", advance)

        compiled_batch.kernels = kernels
        compiled_batch.saturate = self._timed("saturate", self._saturate)
        return self

    def __exit__(self, *exc) -> None:
        compiled_batch.kernels, compiled_batch.saturate = self._kernels, self._saturate


def _timed_run(run, scns) -> tuple[float, float, list]:
    """Wall and CPU seconds of ``run(worlds)`` on fresh worlds of ``scns``, and its records."""
    worlds = [build_world(scn) for scn in scns]
    try:
        started, cpu = time.perf_counter(), time.process_time()
        records = run(worlds)
        return time.perf_counter() - started, time.process_time() - cpu, records
    finally:
        for world in worlds:
            world.close()


def measure(size: int) -> dict:
    scns = [load_scenario("star", seed=seed) for seed in range(size)]
    with Timers() as timers:
        wall, cpu, records = _timed_run(batch.run_batch, scns)
    lockstep, lockstep_cpu, _ = _timed_run(batch._lockstep, scns)
    alone = alone_cpu = 0.0
    for scn in scns:
        with build_world(scn) as world:
            started, used = time.perf_counter(), time.process_time()
            run_world(world)
            alone += time.perf_counter() - started
            alone_cpu += time.process_time() - used
    steps = sum(len(r.series["t"]) * r.series["true_xy"].shape[1] for r in records)
    return {"size": size, "steps": steps, "wall": wall, "alone": alone, "cpu": cpu,
            "alone_cpu": alone_cpu, "lockstep": lockstep, "lockstep_cpu": lockstep_cpu,
            "engines": sorted({r.engine for r in records}), **timers.seconds,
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
    measure(2)  # compile
    print(f"goal: {GOAL_OF_LIMIT:.0%} of the limit, {GOAL_OF_LIMIT * limit:.3g} robot control "
          "steps/s, at batches of 32 and more")
    print("steps/s: robot control steps per second, wall clock (CPU time); lockstep: the same "
          "runs on the stepper in lockstep; the shares are of the compiled batch's wall time")
    print(f"{'batch':>5} {'steps/s':>18} {'alone':>18} {'lockstep':>18} {'speedup':>7} "
          f"{'of limit':>8} {'decide':>6} {'numpy':>5} {'advance':>7} {'rest':>5} "
          f"{'series/run':>10} {'peak RSS':>8}  engine")
    for size in SIZES:
        m = measure(size)
        rate, alone, lock = (m["steps"] / m[key] for key in ("wall", "alone", "lockstep"))
        cpu_rate, alone_cpu, lock_cpu = (m["steps"] / m[key]
                                         for key in ("cpu", "alone_cpu", "lockstep_cpu"))
        shares = [m["decide"], m["saturate"], m["advance"],
                  m["wall"] - m["decide"] - m["saturate"] - m["advance"]]
        cells = (" ".join(f"{x / m['wall']:>{w}.0%}"
                          for x, w in zip(shares, (6, 5, 7, 5), strict=True))
                 if m["advance"] else f"{'(not compiled)':>26}")
        print(f"{size:>5} {rate:>8.3g} ({cpu_rate:>7.3g}) {alone:>8.3g} ({alone_cpu:>7.3g}) "
              f"{lock:>8.3g} ({lock_cpu:>7.3g}) {rate / alone:>6.2f}x {cpu_rate / limit:>7.1%} "
              f"{cells} {m['series_mb']:>8.2f}MB {m['rss_mb']:>6.0f}MB  "
              f"{'; '.join(m['engines'])}")
    print(f"anchor: one run alone {ANCHOR:.2g} robot control steps/s on a quiet machine "
          "(docs/performance.md \"The benchmarks' history\")")
    alone, shared = shared_truth()
    print(f"held-out case gyre0 (PIM truth), 4 seeds, seconds per run built, run and scored: "
          f"{alone:.2f} alone with its own truth, {shared:.2f} on the engine sharing it "
          f"({alone / shared:.1f}x)")


if __name__ == "__main__":
    main()
