"""Seconds per FTLE field of the standard double gyre, its error on every node, numbacs beside.

Case (docs/performance.md "The benchmarks' history"): A = 0.1, eps = 0.25, omega = pi / 5, grid 201
x 101 on [0, 2] x [0, 1], t0 = 0, T = 16, forward. The reference is one full-field flow map by scipy
DOP853 at rtol = atol = 1e-12 (all nodes as one system), turned into FTLE by the same grid
differences (``ftle_from_flow_map``), so the errors printed are integration errors only. Errors are
over the interior (every node but the outermost ring, where numbacs leaves 0): the max and the 99th
percentile. numbacs (the ``bench`` extra, ``pip install -e '.[bench]'``) runs in this process at its
default settings when it is importable. Goal: testbed time <= 0.5 x numbacs' time at an interior max
error <= numbacs'. Times are after warm-up, the fastest and the median of RUNS (the machine is
shared: the median next to other jobs can be several times the quiet figure; the load is printed).
The larger grids (801 x 401, 2001 x 1001) each run in a fresh process that warms up on the small
grid; its peak resident memory is then reset (Linux ``/proc/self/clear_refs``), so the peak printed
is the field's, not the compiler's (numba's arrays are not seen by tracemalloc).
"""

from __future__ import annotations

import json
import math
import os
import statistics
import subprocess
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from testbed.flows import make_flow
from testbed.groundtruth import Grid, ftle, ftle_from_flow_map

T, T0, RUNS = 16.0, 0.0, 7
SIZES = ((801, 401), (2001, 1001))
INTERIOR = (slice(1, -1), slice(1, -1))


def gyre():
    return make_flow("double-gyre", A=0.1, eps=0.25, omega=math.pi / 5)


def timed(fn, runs=RUNS):
    """(fastest seconds, median seconds, last result) of ``runs`` calls."""
    times, result = [], None
    for _ in range(runs):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return min(times), statistics.median(times), result


def reference(flow, grid: Grid) -> np.ndarray:
    """The FTLE field from one DOP853 flow map of every node at rtol = atol = 1e-12."""
    start = grid.points().reshape(-1, 2)

    def rhs(t, z):
        return flow.velocity(t, z.reshape(-1, 2)).ravel()

    sol = solve_ivp(rhs, (T0, T0 + T), start.ravel(), method="DOP853", rtol=1e-12, atol=1e-12)
    return ftle_from_flow_map(sol.y[:, -1].reshape(grid.ny, grid.nx, 2), grid.x, grid.y, T)


def numbacs_field():
    """A function (nx, ny) -> numbacs' FTLE field (ny, nx) at its defaults, or None."""
    try:
        from numbacs.diagnostics import ftle_grid_2D
        from numbacs.flows import get_predefined_flow
        from numbacs.integration import flowmap_grid_2D
    except ImportError:
        return None
    funcptr, params, _ = get_predefined_flow("double_gyre", int_direction=1.0)

    def field(grid: Grid) -> np.ndarray:
        dx, dy = grid.x[1] - grid.x[0], grid.y[1] - grid.y[0]
        flowmap = flowmap_grid_2D(funcptr, T0, T, grid.x, grid.y, params)
        return np.asarray(ftle_grid_2D(flowmap, T, dx, dy)).T

    return field


def errors(field: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """(max, 99th percentile) of |field - ref| over the interior nodes."""
    diff = np.abs(field - ref)[INTERIOR]
    return float(np.max(diff)), float(np.percentile(diff, 99))


def load() -> str:
    return "load average " + ", ".join(f"{v:.2f}" for v in os.getloadavg())


def _memory_mb(key: str) -> float:
    """``VmRSS`` (resident now) or ``VmHWM`` (peak resident) of this process, in MB."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024
    raise RuntimeError(f"no {key} in /proc/self/status")


def large(tool: str, nx: int, ny: int) -> dict:
    """Child process: warm up on 201 x 101, reset the peak RSS, time one field on nx x ny."""
    flow = gyre()
    if tool == "testbed":
        def field(grid):
            return ftle(flow, grid, T0, T)
    else:
        field = numbacs_field()
    field(Grid(flow.domain, 201, 101))
    with open("/proc/self/clear_refs", "w") as refs:
        refs.write("5")  # resets VmHWM to the present VmRSS
    base = _memory_mb("VmRSS")
    start = time.perf_counter()
    field(Grid(flow.domain, nx, ny))
    seconds = time.perf_counter() - start
    peak = _memory_mb("VmHWM")
    return {"seconds": seconds, "peak_mb": peak, "added_mb": peak - base}


def run_large(tool: str, nx: int, ny: int) -> dict:
    out = subprocess.run([sys.executable, __file__, "--large", tool, str(nx), str(ny)],
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.splitlines()[-1])


def main() -> None:
    flow = gyre()
    grid = Grid(flow.domain, 201, 101)
    print(f"double gyre FTLE: {grid.nx} x {grid.ny} grid, t0 = {T0:g}, T = {T:g}; {load()}")
    start = time.perf_counter()
    ref = reference(flow, grid)
    print(f"reference: scipy DOP853 rtol = atol = 1e-12, every node, "
          f"{time.perf_counter() - start:.1f} s")

    start = time.perf_counter()
    ftle(flow, grid, T0, T)
    print(f"testbed: compile + first field {time.perf_counter() - start:.2f} s")
    ours_best, ours_median, field = timed(lambda: ftle(flow, grid, T0, T))
    ours_max, ours_p99 = errors(field, ref)
    print(f"testbed: {ours_best:.3f} s per field (median {ours_median:.3f} s of {RUNS}), "
          f"interior max |error| {ours_max:.2e}, p99 {ours_p99:.1e}")

    theirs = numbacs_field()
    if theirs is None:
        print("numbacs: not installed (pip install -e '.[bench]'); no ratio")
    else:
        start = time.perf_counter()
        theirs(grid)
        print(f"numbacs: compile + first field {time.perf_counter() - start:.2f} s")
        nb_best, nb_median, nb = timed(lambda: theirs(grid))
        nb_max, nb_p99 = errors(nb, ref)
        print(f"numbacs: {nb_best:.3f} s per field (median {nb_median:.3f} s of {RUNS}), "
              f"interior max |error| {nb_max:.2e}, p99 {nb_p99:.1e}")
        ratio = ours_best / nb_best
        met = ratio <= 0.5 and ours_max <= nb_max
        print(f"figure: testbed / numbacs time = {ratio:.2f} (fastest runs; medians "
              f"{ours_median / nb_median:.2f}), error {ours_max:.2e} vs {nb_max:.2e}; "
              f"goal: time <= 0.50 at error <= numbacs' -> {'met' if met else 'NOT met'}")

    for nx, ny in SIZES:
        for tool in ("testbed", "numbacs") if theirs is not None else ("testbed",):
            r = run_large(tool, nx, ny)
            print(f"{tool:8s} {nx} x {ny}: {r['seconds']:.2f} s, peak RSS {r['peak_mb']:.0f} MB "
                  f"({r['added_mb']:+.0f} MB for the field)")
    print(f"done; {load()}")


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "--large":
        print(json.dumps(large(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))))
    else:
        main()
