"""Fixed steps of RK4 and DOP853 over a velocity function, compiled and in numpy: the one
integrator of the kinematic simulator and of the ground truth (docs/design.md "One integrator").

Each scheme is an explicit Runge-Kutta tableau (A, B, C), as in scipy's ``integrate/_ivp/rk.py``.
DOP853's step is the loop over its tableau (scipy's coefficients); RK4's four stages are written
out once (``rk4_sums``, ``rk4_sum_numpy``): the loop over RK4's tableau would add the slopes in
another order, and every recorded number would move in its last bits.

A compiled step takes ``velocity(t, x, y, p) -> (u, v)`` (a flow's ``CompiledFlow`` kernel with
its parameters ``p``) and inlines into the loops built per kernel
(``testbed.flows.compiled.cached_jit``), so numba specializes each loop on its kernel. A numpy
step takes ``velocity(t, xy) -> uv`` for points (N, 2), and ``h`` a scalar or one step per
point (N,). ``h`` is signed: a negative step integrates backward.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.integrate import DOP853

__all__ = [
    "DOP853_A", "DOP853_B", "DOP853_C", "DOP853_STAGES", "STILL", "dop853_step",
    "dop853_step_numpy", "rk4_held_step", "rk4_step", "rk4_step_numpy", "rk4_sum_numpy",
    "rk4_sums",
]

DOP853_STAGES = DOP853.n_stages
DOP853_A = np.ascontiguousarray(DOP853.A)
DOP853_B = np.ascontiguousarray(DOP853.B)
DOP853_C = np.ascontiguousarray(DOP853.C)
"""The eighth-order step of Dormand and Prince's DOP853 (Hairer, Norsett, Wanner, Solving
ODEs I, Sec. II.10; scipy's coefficients), used here with a fixed step: 12 stages."""

STILL = -0.0
"""The through-water velocity of a particle that only drifts: adding -0.0 leaves every number
as it was (IEEE 754), where +0.0 would turn -0.0 into +0.0."""


@numba.njit(inline="always", error_model="numpy")
def rk4_sums(velocity, p, t, x, y, h, vx, vy):
    """(Su, Sv): RK4's weighted sums u1 + 2 u2 + 2 u3 + u4 of the flow velocity over a step of
    ``h``, each stage moving with the flow plus the held through-water velocity (vx, vy)."""
    u1, v1 = velocity(t, x, y, p)
    u2, v2 = velocity(t + 0.5 * h, x + 0.5 * h * (u1 + vx), y + 0.5 * h * (v1 + vy), p)
    u3, v3 = velocity(t + 0.5 * h, x + 0.5 * h * (u2 + vx), y + 0.5 * h * (v2 + vy), p)
    u4, v4 = velocity(t + h, x + h * (u3 + vx), y + h * (v3 + vy), p)
    return u1 + 2.0 * u2 + 2.0 * u3 + u4, v1 + 2.0 * v2 + 2.0 * v3 + v4


@numba.njit(inline="always", error_model="numpy")
def rk4_step(velocity, p, t, x, y, h):
    """One classical RK4 step of length ``h`` of a particle drifting with the flow."""
    su, sv = rk4_sums(velocity, p, t, x, y, h, STILL, STILL)
    return x + h / 6.0 * su, y + h / 6.0 * sv


@numba.njit(inline="always", error_model="numpy")
def rk4_held_step(velocity, p, t, x, y, h, vx, vy):
    """One RK4 step of length ``h`` of a robot moving through the water at (vx, vy), held over
    the step: its own displacement h (vx, vy) is added whole, beside the flow's weighted sum."""
    su, sv = rk4_sums(velocity, p, t, x, y, h, vx, vy)
    return x + h * (vx + su / 6.0), y + h * (vy + sv / 6.0)


@numba.njit(inline="always", error_model="numpy")
def dop853_step(velocity, p, t, x, y, h):
    """One fixed DOP853 step of length ``h``, in the order of operations of the ground truth's
    lock-step vector loops, so both give the same bits."""
    kx = np.empty(DOP853_STAGES)
    ky = np.empty(DOP853_STAGES)
    for s in range(DOP853_STAGES):
        ax, ay = x, y
        for j in range(s):
            w = h * DOP853_A[s, j]
            if w != 0.0:
                ax += w * kx[j]
                ay += w * ky[j]
        kx[s], ky[s] = velocity(t + DOP853_C[s] * h, ax, ay, p)
    for j in range(DOP853_STAGES):
        w = h * DOP853_B[j]
        if w != 0.0:
            x += w * kx[j]
            y += w * ky[j]
    return x, y


def _per_point(h) -> tuple[np.ndarray, np.ndarray]:
    """(h, h as a factor of points (N, 2)): a scalar step, or one step per point (N,)."""
    h = np.asarray(h, dtype=float)
    return h, (h[:, None] if h.ndim else h)


def rk4_sum_numpy(velocity, t: float, xy: np.ndarray, h) -> np.ndarray:
    """RK4's weighted sum k1 + 2 k2 + 2 k3 + k4 of ``velocity`` over a step of points (N, 2)."""
    h, hx = _per_point(h)
    k1 = velocity(t, xy)
    k2 = velocity(t + 0.5 * h, xy + 0.5 * hx * k1)
    k3 = velocity(t + 0.5 * h, xy + 0.5 * hx * k2)
    k4 = velocity(t + h, xy + hx * k3)
    return k1 + 2.0 * k2 + 2.0 * k3 + k4


def rk4_step_numpy(velocity, t: float, xy: np.ndarray, h) -> np.ndarray:
    """One classical RK4 step of points (N, 2) (``rk4_step``'s order of operations)."""
    h, hx = _per_point(h)
    return xy + hx / 6.0 * rk4_sum_numpy(velocity, t, xy, h)


def dop853_step_numpy(velocity, t: float, xy: np.ndarray, h) -> np.ndarray:
    """One fixed DOP853 step of points (N, 2) (``dop853_step``'s order of operations)."""
    h, hx = _per_point(h)
    a, b, c = DOP853_A, DOP853_B, DOP853_C
    k = []
    for s in range(DOP853_STAGES):
        at = xy.copy()
        for j in range(s):
            if a[s, j] != 0.0:
                at += (hx * a[s, j]) * k[j]
        k.append(velocity(t + c[s] * h, at))
    out = xy.copy()
    for j in range(DOP853_STAGES):
        if b[j] != 0.0:
            out += (hx * b[j]) * k[j]
    return out
