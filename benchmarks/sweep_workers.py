"""Two Dask workers against one: ``testbed sweep SPEC --workers 1`` and ``--workers 2``, the
whole command, on two sweeps:

- the shipped ``compiled`` sweep: 32 points of the 120 s ``star`` with every noise on (4
  measurement noises x 8 seeds), in the compiled batch's case, so that each Dask task's batch
  runs on the compiled batch period (``testbed.run.compiled_batch``; the script checks a
  point's world is in it);
- ``scaling``: the shipped sweep of ``benchmarks/sweep_scaling.py`` (48 short runs behind a
  lossy radio), outside the case: its batches run in lockstep on the stepper.

Each is run ``REPEATS`` times a worker count, interleaved, best wall time kept. Printed: wall
and CPU seconds (the command's processes, its Dask workers included), runs per second, the
speed-up of 2 workers over 1 by the wall clock (the goal, docs/performance.md "The
benchmarks": at least 1.8x) and the CPU seconds per run of each, which say whether the work grew
with the second worker or only the wall clock moved: on a machine others load, the wall
speed-up shows the cores that were free, not the sweep's scaling. ``--workers 1`` runs the
sweep in the command's own process and ``--workers 2`` starts a Dask cluster, whose workers each
import the testbed and load its compiled kernels: on a short sweep that start-up, not the runs,
decides (``benchmarks/sweep_scaling.py`` times the sweeps on warm workers).

    .venv/bin/python benchmarks/sweep_workers.py
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from testbed.run.compiled_batch import not_compiled_because
from testbed.run.world import build_world
from testbed.studies.sweep_spec import load_spec, validate_point

GOAL = 1.8
REPEATS = 2


def sweep(spec: str, workers: int, out: Path) -> tuple[float, float]:
    """Wall and CPU seconds (the command and every process it waited for) of one sweep."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "testbed", "sweep", spec, "--workers", str(workers),
                    "--out", str(out), "--quiet"], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores, shared); best of "
          f"{REPEATS}, interleaved")
    with tempfile.TemporaryDirectory(prefix="sweep-workers-") as scratch:
        root = Path(scratch)
        for spec in ("compiled", "scaling"):
            loaded = load_spec(spec)
            with build_world(validate_point(loaded.points[0])) as world:
                why = not_compiled_because(world)
            n = len(loaded.points)
            print(f"{loaded.name}: {n} points, "
                  f"{'compiled batch' if why is None else 'stepper in lockstep: ' + why}")
            best: dict[int, tuple[float, float]] = {}
            for k in range(REPEATS):
                for workers in (1, 2):
                    wall, cpu = sweep(spec, workers, root / f"{loaded.name}-{workers}-{k}")
                    if workers not in best or wall < best[workers][0]:
                        best[workers] = (wall, cpu)
            for workers, (wall, cpu) in best.items():
                print(f"  {workers} worker(s): {wall:6.1f} s wall, {cpu:6.1f} s CPU, "
                      f"{n / wall:5.2f} runs/s, {cpu / n * 1e3:4.0f} ms CPU a run")
            speedup = best[1][0] / best[2][0]
            print(f"  2 workers against 1: {speedup:.2f}x by the wall clock (goal {GOAL}x: "
                  f"{'met' if speedup >= GOAL else 'not shown'}); CPU a run "
                  f"{best[2][1] / best[1][1]:.2f}x")


if __name__ == "__main__":
    main()
