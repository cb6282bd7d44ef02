"""Seconds per FTLE field of the standard double gyre, and its error.

Case: A = 0.1, eps = 0.25, omega = pi / 5, grid 201 x 101 on [0, 2] x [0, 1],
t0 = 0, T = 16 (forward). Prints the compile/warm-up time apart from the
median of several runs, at the default accuracy (tol = 1e-4), at tol = 1e-3
and at tol = 5e-3 (the error model is about 8x conservative, so this one still
meets the 1e-3 error bound of docs/design.md "Performance"), and the largest
FTLE difference from a reference: scipy solve_ivp DOP853 at rtol = atol =
1e-12 of the nodes that the grid differences of every 10th node (both axes,
edges included) use, with the same difference formula. If numbacs is
importable its time on the same case is printed beside ours (anchor: 0.21 s
per field on this 2-core machine). The machine is shared: the fastest run is
printed beside the median, as the median of a run next to other jobs can be
2-4x the quiet figure.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp

from testbed.flows import make_flow
from testbed.groundtruth import Grid, ftle, ftle_from_flow_map, rk4_steps

T, T0, RUNS, EVERY = 16.0, 0.0, 7, 10
NUMBACS_ANCHOR = 0.21


def timed(fn, runs=RUNS):
    """(median seconds, fastest seconds, last result) of ``runs`` calls."""
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times), result


def reference(flow, grid: Grid):
    """FTLE at every EVERY-th node from DOP853 flow maps of the nodes its stencil uses."""
    rows = np.arange(0, grid.ny, EVERY)
    cols = np.arange(0, grid.nx, EVERY)
    need = np.zeros((grid.ny, grid.nx), dtype=bool)
    for j in rows:
        for i in cols:
            for jj in (j - 1, j, j + 1, 2 if j == 0 else j, grid.ny - 3 if j == grid.ny - 1 else j):
                if 0 <= jj < grid.ny:
                    need[jj, i] = True
            for ii in (i - 1, i, i + 1, 2 if i == 0 else i, grid.nx - 3 if i == grid.nx - 1 else i):
                if 0 <= ii < grid.nx:
                    need[j, ii] = True
    start = grid.points()[need]

    def rhs(t, z):
        return flow.velocity(t, z.reshape(-1, 2)).ravel()

    sol = solve_ivp(rhs, (T0, T0 + T), start.ravel(), method="DOP853", rtol=1e-12, atol=1e-12)
    phi = np.full((grid.ny, grid.nx, 2), np.nan)
    phi[need] = sol.y[:, -1].reshape(-1, 2)
    field = ftle_from_flow_map(phi, grid.x, grid.y, T)
    return rows, cols, field[np.ix_(rows, cols)], int(need.sum()), sol.nfev


def numbacs_case(grid: Grid):
    """numbacs' time and field (ny, nx) on the same case, or None if it is not installed."""
    try:
        from numbacs.diagnostics import ftle_grid_2D
        from numbacs.flows import get_predefined_flow
        from numbacs.integration import flowmap_grid_2D
    except ImportError:
        return None
    funcptr, params, _ = get_predefined_flow("double_gyre", int_direction=1.0)
    dx, dy = grid.x[1] - grid.x[0], grid.y[1] - grid.y[0]

    def field():
        return ftle_grid_2D(flowmap_grid_2D(funcptr, T0, T, grid.x, grid.y, params), T, dx, dy)

    warm = time.perf_counter()
    field()
    warm = time.perf_counter() - warm
    seconds, _, values = timed(field)
    return warm, seconds, np.asarray(values).T


def main() -> None:
    flow = make_flow("double-gyre", A=0.1, eps=0.25, omega=math.pi / 5)
    grid = Grid(flow.domain, 201, 101)
    print(f"double gyre FTLE: {grid.nx} x {grid.ny} grid, t0 = {T0:g}, T = {T:g}")
    start = time.perf_counter()
    ref_rows, ref_cols, ref, nodes, nfev = reference(flow, grid)
    print(f"reference: DOP853 rtol = atol = 1e-12 on {nodes} nodes ({len(ref_rows)} x "
          f"{len(ref_cols)} samples), {nfev} evaluations, {time.perf_counter() - start:.1f} s")
    warm = time.perf_counter()
    ftle(flow, grid, T0, T)
    print(f"compile + first field: {time.perf_counter() - warm:.2f} s")
    for tol in (1e-4, 1e-3, 5e-3):
        n, h = rk4_steps(flow, T0, T, tol)
        seconds, fastest, field = timed(lambda tol=tol: ftle(flow, grid, T0, T, tol=tol))
        error = np.max(np.abs(field[np.ix_(ref_rows, ref_cols)] - ref))
        print(f"testbed  tol = {tol:g}: RK4 {n} steps of {h:.4f}, {seconds:.3f} s per field "
              f"(median of {RUNS}, fastest {fastest:.3f} s), max |FTLE error| = {error:.2e}, "
              f"anchor / median = {NUMBACS_ANCHOR / seconds:.2f}")
    theirs = numbacs_case(grid)
    if theirs is None:
        print("numbacs: not installed (anchor 0.21 s per field on this machine)")
        return
    warm, seconds, field = theirs
    inner = (slice(1, -1), slice(1, -1))
    error = np.max(np.abs(field[np.ix_(ref_rows, ref_cols)][inner] - ref[inner]))
    ours, _, _ = timed(lambda: ftle(flow, grid, T0, T))
    print(f"numbacs: warm-up {warm:.2f} s, {seconds:.3f} s per field, max |FTLE error| "
          f"(interior samples) = {error:.2e}; testbed / numbacs time = {ours / seconds:.2f}")


if __name__ == "__main__":
    main()
