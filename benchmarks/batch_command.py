"""What a user sees of the batch engine: ``testbed run star --seeds 0:65``, the whole command,
against the engine's own throughput on the same 65 runs measured in this process.

The figure is robot control steps per second (65 x 3 x 1200 over the wall time), for the
command as shipped (the run directories, ``results.csv``, each run's page and the set's page,
written after the batch on a process pool over the cores: docs/design.md "The run directory"),
with ``--no-report`` (the run directories and ``results.csv``), and with ``--figures`` (each
seed's map as well). Beside each: the command's CPU time (its processes and their workers),
and the same after its start-up (``testbed --help``: the interpreter, the imports, the parser).
The goal (docs/performance.md "The benchmarks' history") is the command within 2x of the engine's
throughput, that is at half its rate or more. The engine's figure is ``run_batch`` alone
(``benchmarks/batch_engine.py`` gives it for 1 to 128 runs), on worlds built beforehand.

    .venv/bin/python benchmarks/batch_command.py
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import testbed.run.batch as batch
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario

SEEDS = 65
GOAL = 0.5
"""Of the engine's rate: within 2x of its throughput."""
COMMANDS = {"as shipped": [], "--no-report": ["--no-report"], "--figures": ["--figures"]}


def engine_rate(seeds: int = SEEDS) -> tuple[float, float]:
    """Robot control steps per second of ``run_batch`` on ``seeds`` star worlds: wall, CPU."""
    scns = [load_scenario("star", seed=seed) for seed in range(seeds)]
    for _ in range(2):  # the first loads the compiled kernels from the cache
        worlds = [build_world(scn) for scn in scns]
        try:
            started, cpu = time.perf_counter(), time.process_time()
            records = batch.run_batch(worlds)
            wall, cpu = time.perf_counter() - started, time.process_time() - cpu
        finally:
            for world in worlds:
                world.close()
    steps = sum(len(r.series["t"]) * r.series["true_xy"].shape[1] for r in records)
    return steps / wall, steps / cpu


def command(args: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds (the process and its children) of ``testbed ARGS``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "testbed", *args], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores, shared)")
    steps = SEEDS * 3 * 1200
    rate, cpu_rate = engine_rate()
    print(f"engine: run_batch of {SEEDS} star seeds, {rate:.3g} robot control steps/s wall "
          f"({cpu_rate:.3g} CPU), {steps / rate:.2f} s; goal: the command at "
          f"{GOAL:.0%} of it or more, {GOAL * rate:.3g} steps/s")
    floor, floor_cpu = min(command(["--help"]) for _ in range(3))
    print(f"start-up (testbed --help, best of 3): {floor:.2f} s wall, {floor_cpu:.2f} s CPU")
    print(f"{'testbed run star --seeds 0:65':32s} {'wall':>7} {'CPU':>7} {'steps/s':>8} "
          f"{'of engine':>9} {'after start-up':>14} {'of engine':>9}")
    with tempfile.TemporaryDirectory(prefix="batch-command-") as scratch:
        for k, (label, extra) in enumerate(COMMANDS.items()):
            out = Path(scratch) / f"out{k}"
            wall, cpu = command(["run", "star", "--seeds", f"0:{SEEDS}", "--quiet",
                                 "--out", str(out), *extra])
            seen, after = steps / wall, steps / max(wall - floor, 1e-9)
            print(f"{label:32s} {wall:>6.1f}s {cpu:>6.1f}s {seen:>8.3g} {seen / rate:>9.1%} "
                  f"{after:>14.3g} {after / rate:>9.1%}")


if __name__ == "__main__":
    main()
