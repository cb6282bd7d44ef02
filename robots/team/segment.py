"""The straddle segment J_t and the projected segment J_hat (paper Sec. III-B,
docs/paper-readings.md P3, P4, P6).

J_t runs from straddler L to straddler R; the tracker samples it at M points
q_1 = x_L ... q_M = x_R. J_hat has midpoint p_C (the tracker's target) and is
orthogonal to the tracker's measured flow; the straddlers' targets are its
ends p_L, p_R = p_C -/+ d_min n.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["SEGMENT_PATHS", "segment_fractions", "discretize", "discretize_through",
           "through_fractions", "projected_normal", "lookahead_target"]

Layer = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""Lays J_t as (..., M, 2) points from x_L, x_C, x_R (each (..., 2))."""


def segment_fractions(points: int) -> np.ndarray:
    """(M, 1) fractions 0 ... 1 along J_t, for ``discretize``."""
    if points < 2:
        raise ValueError(f"a segment needs at least 2 points (got {points})")
    return np.linspace(0.0, 1.0, points)[:, None]


def discretize(x_l: np.ndarray, x_r: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """(..., M, 2) the eps_t discretization q_k = x_L + f_k (x_R - x_L) of J_t, for x_L and
    x_R (..., 2) (leading axes: many segments at once)."""
    x_l = x_l[..., None, :]
    return x_l + fractions * (x_r[..., None, :] - x_l)


def through_fractions(points: int) -> tuple[np.ndarray, np.ndarray]:
    """Fractions along L -> C and along C -> R for ``discretize_through`` (M >= 3 points)."""
    m = (points - 1) // 2
    return segment_fractions(m + 1)[:-1], segment_fractions(points - m)[1:]


def discretize_through(x_l: np.ndarray, x_c: np.ndarray, x_r: np.ndarray,
                       fractions: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(..., M, 2) J_t as the PIM triple's path x_L -> x_C -> x_R (Sec. III-A: x_C is the
    triple's interior point on J), C at node (M - 1) // 2, for x_L, x_C, x_R (..., 2)
    (leading axes: many segments at once); collinear C gives the paper's straight segment.
    ``fractions`` from ``through_fractions(M)``."""
    left, right = fractions
    x_l, x_c, x_r = x_l[..., None, :], x_c[..., None, :], x_r[..., None, :]
    # x_C itself, not x_L + 1 (x_C - x_L), so that C's own sample is met exactly
    return np.concatenate([x_l + left * (x_c - x_l), x_c, x_c + right * (x_r - x_c)], axis=-2)


def _through_tracker(points: int) -> Layer:
    fractions = through_fractions(points)
    return lambda x_l, x_c, x_r: discretize_through(x_l, x_c, x_r, fractions)


def _straddlers(points: int) -> Layer:
    fractions = segment_fractions(points)
    return lambda x_l, x_c, x_r: discretize(x_l, x_r, fractions)


SEGMENT_PATHS: dict[str, Callable[[int], Layer]] = {
    "through_tracker": _through_tracker,
    "straddlers": _straddlers,
}
"""How J_t is laid, by the paper tracker's ``segment_path``: the PIM triple's segment through
its interior point x_C (L -> C -> R, C one of the q_k), or the straight chord x_L -> x_R
(P6). Each takes M and returns the ``Layer``."""


def lookahead_target(q_b: np.ndarray, u_b: np.ndarray, lookahead: float) -> np.ndarray:
    """(2,) p_C = q_B + b u_B / ||u_B|| (P3, P4); p_C = q_B where u_B vanishes.

    b is a length ("b > r"), so u_B is normalized.
    """
    ux, uy = u_b.tolist()
    speed = math.hypot(ux, uy)
    if speed == 0.0:
        return q_b.copy()
    scale = lookahead / speed
    qx, qy = q_b.tolist()
    return np.array((qx + scale * ux, qy + scale * uy))  # q_B + scale u_B, per component


def projected_normal(u_c: np.ndarray, x_l: np.ndarray, x_r: np.ndarray) -> np.ndarray:
    """(2,) unit normal n of the boundary along J_hat, oriented from L to R (P4).

    The boundary is unknown onboard; on it the flow is tangent to it, so n is
    the tracker's measured flow direction turned by 90 degrees, with the sign
    that makes n . (x_R - x_L) >= 0 so that L's and R's sides never swap.
    Where the tracker measures no flow, n is the direction from L to R.
    """
    (lx, ly), (rx, ry), (ux, uy) = x_l.tolist(), x_r.tolist(), u_c.tolist()
    ax, ay = rx - lx, ry - ly  # x_R - x_L
    speed = math.hypot(ux, uy)
    if speed == 0.0:
        length = math.hypot(ax, ay)
        if length == 0.0:
            raise ValueError("degenerate formation: no flow at the tracker and L = R")
        return np.array((ax / length, ay / length))
    nx, ny = -uy / speed, ux / speed
    if nx * ax + ny * ay < 0.0:
        return np.array((-nx, -ny))
    return np.array((nx, ny))
