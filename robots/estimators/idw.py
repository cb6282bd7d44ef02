"""Inverse-distance-weighted interpolation of the team's velocity samples (docs/paper-readings.md
P5).

u(q_k) = sum_ij w_ij u_i(j) / sum_ij w_ij with w_ij = ||x_i(j) - q_k||^-2 (the
paper's ``q_i`` read as ``q_k``); the sums run over whatever samples the caller
passes (the current ones and, optionally, a history).
"""

from __future__ import annotations

import numpy as np

__all__ = ["COINCIDENT", "idw_interpolate"]

COINCIDENT = 1e-12
"""Distance (in the samples' length unit) below which a query point is taken to
sit on a sample; there the sample itself is returned, since 1/d^2 would
overflow or divide by zero."""

_COINCIDENT2 = COINCIDENT * COINCIDENT


def idw_interpolate(
    points: np.ndarray, sample_position: np.ndarray, sample_flow: np.ndarray
) -> np.ndarray:
    """(..., M, 2) flow at ``points`` (..., M, 2) from samples at ``sample_position`` (..., S, 2).

    P5 weights. At a query point that coincides with samples (closer than
    ``COINCIDENT``) the result is exactly that sample (the mean of them when
    several coincide), so the interpolant reproduces every measurement;
    elsewhere it is a convex combination of the samples. A sample with an
    infinite position gets weight 0, which lets callers keep unfilled slots
    in a fixed-size buffer; its flow must be finite (zero, say). Leading axes
    are independent problems (many trackers at once, docs/trackers.md "Batches"),
    each answered bit for bit as alone.
    """
    # per axis, (..., M, S) each: the same differences and squares as over an (M, S, 2) array
    dx = points[..., 0, None] - sample_position[..., None, :, 0]
    dy = points[..., 1, None] - sample_position[..., None, :, 1]
    dx *= dx
    dy *= dy
    dx += dy
    d2 = dx
    if d2.min() <= _COINCIDENT2:
        near = d2 <= _COINCIDENT2
        np.maximum(d2, _COINCIDENT2, out=d2)
        weight = np.divide(1.0, d2, out=d2)
        np.copyto(weight, near, where=near.any(axis=-1, keepdims=True))
    else:
        weight = np.divide(1.0, d2, out=d2)
    flow = weight @ sample_flow
    flow /= weight.sum(axis=-1)[..., None]
    return flow
