"""Compiled loops over particles for flows that have a numba kernel, by the fixed steps of
``testbed.flows.steppers``.

``kernel(t, x, y, p) -> (u, v)`` is a flow's ``CompiledFlow`` kernel; numba
specializes each loop on it. The escape loop is built per kernel and cached on disk
(``testbed.flows.compiled.cached_jit``), and so are the RK4 and the lock-step DOP853 flow
maps (``dop853_step`` inlines: a compiled function that ``wall_step`` calls without inlining is
a dynamic address, and numba caches no code that holds one).
``box`` is (xmin, xmax, ymin, ymax), walls numbered 0 xmin, 1 xmax, 2 ymin,
3 ymax. A step that leaves is detected by its end point (``exit_wall``)
and the crossing itself is solved on the step length (``wall_step``).
A step whose velocity has no value (NaN: a gridded flow's land or masked
cells) leaves the domain there, wall ``NO_GO``: the particle is held at the
step's start.
"""

from __future__ import annotations

import functools

import numba
import numpy as np

from testbed.flows.compiled import cached_jit
from testbed.flows.steppers import (
    DOP853_A,
    DOP853_B,
    DOP853_C,
    DOP853_STAGES,
    dop853_step,
    rk4_step,
)

NO_GO = 4
"""The wall code of a particle that reached a no-go (NaN) cell."""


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
def wall_step(step, kernel, p, t, x, y, h, box, wall):
    """(f, x, y): the fraction f of the step h after which the step (``rk4_step`` or
    ``dop853_step``) from (x, y) ends on ``wall`` of ``box``, and that end point (on the wall).

    Regula falsi (Illinois variant) on the step length, so the crossing is as
    accurate as the integration; a start already beyond the wall gives f = 0.
    """
    bound = box[wall]
    axis = wall // 2
    g_lo = (x if axis == 0 else y) - bound
    xe, ye = step(kernel, p, t, x, y, h)
    g_hi = (xe if axis == 0 else ye) - bound
    if g_lo == 0.0 or g_lo * g_hi > 0.0:
        return 0.0, x, y
    lo, hi, f, xf, yf = 0.0, 1.0, 1.0, xe, ye
    side = 0
    scale = abs(bound) + abs(g_hi - g_lo)
    for _ in range(30):
        f = hi - g_hi * (hi - lo) / (g_hi - g_lo)
        xf, yf = step(kernel, p, t, x, y, f * h)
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


@functools.cache
def flow_map(kernel):
    """``run(p, x, y, t0, h, n, box, margin, chunks)``: positions after ``n`` RK4 steps of
    ``h`` from ``t0``, compiled per ``kernel`` and cached on disk (``cached_jit``); a particle
    that leaves ``box`` (grown by ``margin``) is held where it crossed the edge, one that
    starts outside never moves.

    One parallel region over ``chunks`` blocks of particles, each block
    advanced step by step. Measured on the benchmark (96 steps): as fast as a
    parallel region per time step on a quiet machine (0.16 s) and 2.2x faster
    when other processes held the cores (a region per step waits for the
    slowest thread at every step); particle by particle was 6 % slower.
    """

    def run(p, x, y, t0, h, n, box, margin, chunks):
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
                            _, xn, yn = wall_step(rk4_step, kernel, p, t, X[i], Y[i], h, box,
                                                  wall)
                            alive[i - lo] = False
                        if xn != xn or yn != yn:  # a no-go cell: held at the step's start
                            alive[i - lo] = False
                        else:
                            X[i] = xn
                            Y[i] = yn
        return X, Y

    return cached_jit(run, parallel=True, error_model="numpy")


@functools.cache
def lockstep_flow_map(kernel):
    """``flow_map`` by fixed DOP853 steps, specialized on (and inlining) ``kernel``.

    Each thread advances blocks of ``LOCKSTEP_BLOCK`` particles stage by stage, in
    ``dop853_step``'s order of operations: every stage is one loop over the block with no
    branch, which LLVM vectorizes (4 lanes with AVX2) when the kernel inlines without calls
    (``KernelFlow.compiled(inline=True)``);
    the time-only terms of the velocity are then computed once per stage, hoisted out of
    the loop. Steps that leave ``box`` or reach NaN are handled after each step, one
    particle at a time, as in ``flow_map``. The block is a function of its own: numba's
    parallel passes over the whole loop took 20 s to compile. Both are cached on disk
    (``cached_jit``): a field's first call in a later process loads them (0.4 s for eight
    fields of four flows, against 8.7 s compiled in each process).
    """
    S, A, B, C = DOP853_STAGES, DOP853_A, DOP853_B, DOP853_C

    def block(p, xs, ys, t0, h, n, box, margin):
        m = xs.size
        kx, ky = np.empty((S, m)), np.empty((S, m))
        ax, ay = np.empty(m), np.empty(m)
        alive = np.empty(m, dtype=np.bool_)
        for i in range(m):
            alive[i] = box[0] <= xs[i] <= box[1] and box[2] <= ys[i] <= box[3]
        for k in range(n):
            t = t0 + k * h
            for s in range(S + 1):  # the stages, then the step's end (s == S)
                for i in range(m):
                    ax[i] = xs[i]
                    ay[i] = ys[i]
                for j in range(s):
                    w = h * (A[s, j] if s < S else B[j])
                    if w != 0.0:
                        kxj, kyj = kx[j], ky[j]
                        for i in range(m):
                            ax[i] += w * kxj[i]
                            ay[i] += w * kyj[i]
                if s < S:
                    ts = t + C[s] * h
                    kxs, kys = kx[s], ky[s]
                    for i in range(m):
                        kxs[i], kys[i] = kernel(ts, ax[i], ay[i], p)
            for i in range(m):
                if alive[i]:
                    xn, yn = ax[i], ay[i]
                    wall = exit_wall(xs[i], ys[i], xn, yn, box, margin)
                    if wall >= 0:
                        _, xn, yn = wall_step(dop853_step, kernel, p, t, xs[i], ys[i], h, box,
                                              wall)
                        alive[i] = False
                    if xn != xn or yn != yn:  # a no-go cell: held at the step's start
                        alive[i] = False
                    else:
                        xs[i] = xn
                        ys[i] = yn

    block = cached_jit(block, error_model="numpy")

    def run(p, x, y, t0, h, n, box, margin):
        X = x.copy()
        Y = y.copy()
        blocks = (X.size + LOCKSTEP_BLOCK - 1) // LOCKSTEP_BLOCK
        for b in numba.prange(blocks):
            lo = b * LOCKSTEP_BLOCK
            hi = min(X.size, lo + LOCKSTEP_BLOCK)
            block(p, X[lo:hi], Y[lo:hi], t0, h, n, box, margin)
        return X, Y

    return cached_jit(run, parallel=True, error_model="numpy")


LOCKSTEP_BLOCK = 256
"""Particles per block of ``lockstep_flow_map``: its 12 stages of 2 x 256 float64 stay in
the core's L2 cache."""


@functools.cache
def escape(kernel, parallel: bool):
    """``run(p, x, y, t0, h, n, box)``: the escape time from ``box`` (capped at n |h|) and the
    exit wall per particle, compiled per ``kernel`` and cached on disk (``cached_jit``).

    Wall -1 marks a particle still inside after ``n`` steps, ``NO_GO`` one that reached a
    no-go cell (escape time: the start of that step). Compiled twice per kernel:
    ``parallel`` for many particles, serial for the few of a PIM round, where waking a
    second thread cost more than the work (2 ms a call on a busy machine).
    """

    def run(p, x, y, t0, h, n, box):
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
                    f, xn, yn = wall_step(rk4_step, kernel, p, t0 + k * h, xi, yi, h, box,
                                          wall)
                    times[i] = (k + f) * abs(h)
                    walls[i] = wall
                    break
                xi, yi = xn, yn
        return times, walls

    return cached_jit(run, parallel=parallel, error_model="numpy")
