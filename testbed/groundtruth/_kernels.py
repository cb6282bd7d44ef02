"""Compiled RK4 loops over particles for flows that have a numba kernel.

``kernel(t, x, y, p) -> (u, v)`` is a flow's ``CompiledFlow`` kernel; numba
specializes each loop on it (per process: loops specialized on a function
argument are not cached on disk, each process would add a cache entry).
``box`` is (xmin, xmax, ymin, ymax), walls numbered 0 xmin, 1 xmax, 2 ymin,
3 ymax. A step that leaves is detected by its end point (``exit_wall``)
and the crossing itself is solved on the RK4 step length (``wall_step``).
A step whose velocity has no value (NaN: a gridded flow's land or masked
cells) leaves the domain there, wall ``NO_GO``: the particle is held at the
step's start.
"""

from __future__ import annotations

import numba
import numpy as np

NO_GO = 4
"""The wall code of a particle that reached a no-go (NaN) cell."""


@numba.njit(inline="always", error_model="numpy")
def rk4_step(kernel, p, t, x, y, h):
    """One classical fourth-order Runge-Kutta step of length ``h`` (signed)."""
    u1, v1 = kernel(t, x, y, p)
    u2, v2 = kernel(t + 0.5 * h, x + 0.5 * h * u1, y + 0.5 * h * v1, p)
    u3, v3 = kernel(t + 0.5 * h, x + 0.5 * h * u2, y + 0.5 * h * v2, p)
    u4, v4 = kernel(t + h, x + h * u3, y + h * v3, p)
    return (
        x + h / 6.0 * (u1 + 2.0 * u2 + 2.0 * u3 + u4),
        y + h / 6.0 * (v1 + 2.0 * v2 + 2.0 * v3 + v4),
    )


@numba.njit(inline="always", error_model="numpy")
def exit_wall(x, y, xn, yn, box, margin):
    """The wall through which the straight step x -> xn leaves ``box`` grown by
    ``margin`` (the first crossed, at a corner), or -1 when it ends inside."""
    best, wall = 2.0, -1
    bounds = (box[0] - margin, box[1] + margin, box[2] - margin, box[3] + margin)
    ends = (xn, xn, yn, yn)
    starts = (x, x, y, y)
    for w in range(4):
        outside = ends[w] < bounds[w] if w % 2 == 0 else ends[w] > bounds[w]
        if outside:
            f = (bounds[w] - starts[w]) / (ends[w] - starts[w])
            if f < best:
                best, wall = f, w
    return wall


@numba.njit(inline="always", error_model="numpy")
def wall_step(kernel, p, t, x, y, h, box, wall):
    """(f, x, y): the fraction f of the step h after which the RK4 step from (x, y)
    ends on ``wall`` of ``box``, and that end point (on the wall).

    Regula falsi (Illinois variant) on the step length, so the crossing is as
    accurate as the integration; a start already beyond the wall gives f = 0.
    """
    bound = box[wall]
    axis = wall // 2
    g_lo = (x if axis == 0 else y) - bound
    xe, ye = rk4_step(kernel, p, t, x, y, h)
    g_hi = (xe if axis == 0 else ye) - bound
    if g_lo == 0.0 or g_lo * g_hi > 0.0:
        return 0.0, x, y
    lo, hi, f, xf, yf = 0.0, 1.0, 1.0, xe, ye
    side = 0
    scale = abs(bound) + abs(g_hi - g_lo)
    for _ in range(30):
        f = hi - g_hi * (hi - lo) / (g_hi - g_lo)
        xf, yf = rk4_step(kernel, p, t, x, y, f * h)
        g = (xf if axis == 0 else yf) - bound
        if abs(g) <= 1e-14 * scale:
            break
        if g * g_lo > 0.0:
            lo, g_lo = f, g
            if side == -1:
                g_hi *= 0.5
            side = -1
        else:
            hi, g_hi = f, g
            if side == 1:
                g_lo *= 0.5
            side = 1
    if axis == 0:
        xf = bound
    else:
        yf = bound
    return f, xf, yf


@numba.njit(parallel=True, error_model="numpy")
def flow_map(kernel, p, x, y, t0, h, n, box, margin, chunks):
    """Positions after ``n`` steps of ``h`` from ``t0``; a particle that leaves ``box``
    (grown by ``margin``) is held where it crossed the edge, one that starts
    outside never moves.

    One parallel region over ``chunks`` blocks of particles, each block
    advanced step by step. Measured on the benchmark (96 steps): as fast as a
    parallel region per time step on a quiet machine (0.16 s) and 2.2x faster
    when other processes held the cores (a region per step waits for the
    slowest thread at every step); particle by particle was 6 % slower.
    """
    X = x.copy()
    Y = y.copy()
    size = X.size
    for c in numba.prange(chunks):
        lo = c * size // chunks
        hi = (c + 1) * size // chunks
        alive = np.empty(hi - lo, dtype=np.bool_)
        for i in range(lo, hi):
            alive[i - lo] = box[0] <= X[i] <= box[1] and box[2] <= Y[i] <= box[3]
        for k in range(n):
            t = t0 + k * h
            for i in range(lo, hi):
                if alive[i - lo]:
                    xn, yn = rk4_step(kernel, p, t, X[i], Y[i], h)
                    wall = exit_wall(X[i], Y[i], xn, yn, box, margin)
                    if wall >= 0:
                        _, xn, yn = wall_step(kernel, p, t, X[i], Y[i], h, box, wall)
                        alive[i - lo] = False
                    if xn != xn or yn != yn:  # a no-go cell: held at the step's start
                        alive[i - lo] = False
                    else:
                        X[i] = xn
                        Y[i] = yn
    return X, Y


def _escape(kernel, p, x, y, t0, h, n, box):
    """Escape time from ``box`` (capped at n |h|) and exit wall per particle.

    Wall -1 marks a particle still inside after ``n`` steps, ``NO_GO`` one that reached a
    no-go cell (escape time: the start of that step). Compiled twice:
    ``escape`` in parallel for many particles, ``escape_serial`` for the few
    of a PIM round, where waking a second thread cost more than the work
    (2 ms a call on a busy machine).
    """
    times = np.empty(x.size)
    walls = np.empty(x.size, dtype=np.int64)
    for i in numba.prange(x.size):
        xi, yi = x[i], y[i]
        times[i] = n * abs(h)
        walls[i] = -1
        centre_x, centre_y = 0.5 * (box[0] + box[1]), 0.5 * (box[2] + box[3])
        wall = exit_wall(centre_x, centre_y, xi, yi, box, 0.0)
        if wall >= 0:
            times[i] = 0.0
            walls[i] = wall
            continue
        for k in range(n):
            xn, yn = rk4_step(kernel, p, t0 + k * h, xi, yi, h)
            if xn != xn or yn != yn:  # a no-go cell, reached during this step
                times[i] = k * abs(h)
                walls[i] = NO_GO
                break
            wall = exit_wall(xi, yi, xn, yn, box, 0.0)
            if wall >= 0:
                f, xn, yn = wall_step(kernel, p, t0 + k * h, xi, yi, h, box, wall)
                times[i] = (k + f) * abs(h)
                walls[i] = wall
                break
            xi, yi = xn, yn
    return times, walls


escape = numba.njit(parallel=True, error_model="numpy")(_escape)
escape_serial = numba.njit(error_model="numpy")(_escape)
