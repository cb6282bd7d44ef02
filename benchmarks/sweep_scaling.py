"""Dask sweep scaling: runs per second on 1 and 2 workers, and the overhead per run.

Runs the shipped ``scaling`` sweep (identical short star runs behind a lossy,
delayed radio: its batches on the stepper in lockstep), then the shipped ``compiled`` sweep
(the 120 s star with noise, on the compiled batch period), each three ways: a plain
loop of ``run_point`` in this process, and ``run_sweep`` on an embedded LocalCluster
of 1 and of 2 worker processes. The cluster start-up and each worker's first run
(imports, numba caches) are timed apart; the sweep timings include the client, the scheduler, the
transfer of every row and its fsynced append to the table. Each timing is
the best of ``REPEATS`` (the machine's two cores are shared, so the median
is printed too). Prints runs per second, the scaling efficiency
rate(2) / (2 rate(1)) and the overhead per run of the 1-worker sweep over
the plain loop.

    .venv/bin/python benchmarks/sweep_scaling.py
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

from dask.distributed import Client, LocalCluster

from testbed.figures.quantities import read_rows
from testbed.studies.sweep import run_sweep
from testbed.studies.sweep_points import run_point
from testbed.studies.sweep_spec import load_spec

REPEATS = 3


def plain_loop(points) -> list[float]:
    """Wall seconds of each of ``REPEATS`` loops over ``points`` in this process."""
    run_point(points[0])  # warm-up: imports and numba caches
    walls = []
    for _ in range(REPEATS):
        started = time.perf_counter()
        for point in points:
            run_point(point)
        walls.append(time.perf_counter() - started)
    return walls


def on_cluster(spec, workers: int, out: Path) -> tuple[float, float, list[float], float]:
    """(start-up s, first-run warm-up s, sweep wall s of each repeat, median wall s of one
    run inside a worker) on ``workers`` processes."""
    started = time.perf_counter()
    with LocalCluster(n_workers=workers, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster:
        up = time.perf_counter() - started
        started = time.perf_counter()
        with Client(cluster) as client:  # closed before the sweep opens its own
            client.run(run_point, spec.points[0])
        warm = time.perf_counter() - started
        walls, inside = [], []
        for k in range(REPEATS):
            result = run_sweep(spec, out / str(k), scheduler=cluster.scheduler_address,
                               progress=False, figures=False)
            assert result.ran == len(spec.points) == result.statuses["completed"]
            walls.append(result.wall_seconds)
            inside += [float(row["wall_seconds"]) for row in read_rows(result.table)]
    return up, warm, walls, statistics.median(inside)


def main() -> None:
    for name in ("scaling", "compiled"):
        measure(load_spec(name))


def measure(spec) -> None:
    n = len(spec.points)
    print(f"{spec.name} sweep: {n} runs ({spec.points[0].scenario}, "
          f"{' '.join(spec.points[0].overrides[:2])}, {spec.parameters[0]} swept); best of "
          f"{REPEATS}, "
          f"load average {os.getloadavg()[0]:.2f} at start")
    loops = plain_loop(spec.points)
    loop = min(loops)
    print(f"plain loop in one process: {loop:.2f} s (median {statistics.median(loops):.2f}), "
          f"{n / loop:.2f} runs/s, {loop / n * 1e3:.0f} ms per run")
    rates = {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            up, warm, walls, inside = on_cluster(spec, workers, Path(tmp) / f"w{workers}")
            wall = min(walls)
            rates[workers] = n / wall
            print(f"{workers} worker(s): cluster start {up:.2f} s, first run per worker "
                  f"{warm:.2f} s, sweep {wall:.2f} s (median {statistics.median(walls):.2f}) "
                  f"= {rates[workers]:.2f} runs/s; one run inside a worker {inside * 1e3:.0f} ms")
            if workers == 1:
                print(f"  overhead per run against the plain loop: "
                      f"{(wall - loop) / n * 1e3:.1f} ms ({(wall / loop - 1) * 100:.0f}%)")
    print(f"scaling efficiency 2 workers vs 1: {rates[2] / (2 * rates[1]) * 100:.0f}% "
          f"(speed-up {rates[2] / rates[1]:.2f}x on this 2-core machine)")


if __name__ == "__main__":
    main()
