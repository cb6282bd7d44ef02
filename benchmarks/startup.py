"""Start-up of one short run: ``testbed run star --set duration=1``, wall time of the
whole process (and its CPU time, steadier on a shared machine), median of 5, in three states of
numba's on-disk cache (a fresh NUMBA_CACHE_DIR each):

- nothing cached (the first run after installing),
- before (the state every run was in until the per-kernel loops were cached: the flow formulas
  cached, the kinematic integrator and the probe's sampler compiled in every process),
- warm (everything cached: every run after the first),

and ``testbed --help`` (the interpreter, the imports and the command line, no run) as the floor.
docs/performance.md "The benchmarks' history".

    .venv/bin/python benchmarks/startup.py
"""

from __future__ import annotations

import itertools
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPEATS = 5
RUN = ["run", "star", "--set", "duration=1", "--quiet", "--no-report"]
_RUNS = itertools.count()


def _wall(args: list[str], cache: Path) -> tuple[float, float]:
    """Wall and CPU seconds of ``testbed ARGS`` with numba's cache in ``cache``; a run writes
    its directory beside it."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    out = ["--out", str(cache.parent / f"run{next(_RUNS)}")] if args[0] == "run" else []
    command = [sys.executable, "-m", "testbed", *args, *out]
    cpu = _children_cpu()
    started = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - started, _children_cpu() - cpu


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _per_kernel_loops(cache: Path) -> list[Path]:
    """The cache files of the loops built per flow kernel (closures: ``<locals>`` names)."""
    return [path for path in cache.rglob("*") if ".locals." in path.name]


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared); median of {REPEATS}")
    with tempfile.TemporaryDirectory(prefix="startup-") as scratch:
        root = Path(scratch)
        figures = {"nothing cached": [_wall(RUN, root / f"cold{i}") for i in range(REPEATS)]}
        primed = root / "primed"
        _wall(RUN, primed)
        loops = sorted(path.name for path in _per_kernel_loops(primed))
        before = []
        for _ in range(REPEATS):
            for path in _per_kernel_loops(primed):
                path.unlink()
            before.append(_wall(RUN, primed))
        figures["before (per-kernel loops compiled)"] = before
        _wall(RUN, primed)
        figures["warm (all cached)"] = [_wall(RUN, primed) for _ in range(REPEATS)]
        figures["testbed --help (no run)"] = [_wall(["--help"], primed) for _ in range(REPEATS)]
    print(f"per-kernel loop cache files: {', '.join(loops)}")
    for label, times in figures.items():
        walls, cpus = zip(*times, strict=True)
        print(f"{label:36s} wall median {statistics.median(walls):.2f} s "
              f"(min {min(walls):.2f}, max {max(walls):.2f}), CPU median "
              f"{statistics.median(cpus):.2f} s")


if __name__ == "__main__":
    main()
