"""Whole manifolds inside D from one straddling segment, by PIM continuation.

Starting from the manifold point on the user's segment, the curve is followed
both ways at the fixed time t: a short segment J is laid across the predicted
continuation (the last secant extended by ``spacing``), and its PIM triple
(``pim.refine_triple``) gives the next point. Working at one time makes the
result the manifold at time t also for unsteady flows (the LCS the scoring
compares with); ``pim.propagate_triple`` is the paper's propagation in time.
"""

from __future__ import annotations

import math

import numpy as np

from testbed.flows.base import Box, Flow
from testbed.groundtruth.pim import PimError, as_segment, manifold_point

__all__ = ["manifold"]

_HALVINGS = 4
"""How often a failed continuation step is retried at half the spacing."""


def _branch(flow, start, tangent, t, region, spacing, half, max_points, origin, options):
    """Points (k, 2) following the manifold from ``start`` along ``tangent``; True if it closed."""
    points, prev = [], start
    for _ in range(max_points):
        step, found = spacing, None
        for _ in range(_HALVINGS + 1):
            centre = prev + step * tangent
            if not region.contains(centre):
                return np.array(points).reshape(-1, 2), False
            normal = np.array([-tangent[1], tangent[0]])
            across = np.stack([centre - half * normal, centre + half * normal])
            try:
                p = manifold_point(flow, across, t, region, **options)
            except PimError:
                step *= 0.5
                continue
            if np.dot(p - prev, tangent) > 0.1 * step:
                found = p
                break
            step *= 0.5
        if found is None:
            break
        tangent = (found - prev) / np.linalg.norm(found - prev)
        points.append(found)
        prev = found
        if len(points) > 4 and np.linalg.norm(found - origin) < spacing:
            points.append(origin.copy())
            return np.array(points), True
    return np.array(points).reshape(-1, 2), False


def manifold(
    flow: Flow,
    segment,
    region: Box | None = None,
    t: float = 0.0,
    *,
    backward: bool = False,
    spacing: float | None = None,
    max_points: int = 1000,
    **options,
) -> list[np.ndarray]:
    """The stable manifold B_S at time ``t`` inside ``region`` D through the straddling
    ``segment`` (2, 2), as a list of (n, 2) polylines; ``backward=True`` gives B_U.

    ``spacing`` is the distance between points (default 1 % of D's diagonal);
    the crossing segments are as long as the user's, at most 10 ``spacing``.
    ``options`` go to ``pim.refine_triple`` (``tol``, ``m``, ``t_max``, ...).
    Raises PimError when ``segment`` does not straddle.
    """
    seg = as_segment(segment)
    region = flow.domain if region is None else region
    diag = math.hypot(region.width, region.height)
    spacing = 0.01 * diag if spacing is None else float(spacing)
    if not spacing > 0:
        raise PimError(f"spacing must be > 0, got {spacing!r}")
    options = dict(options, backward=backward)
    origin = manifold_point(flow, seg, t, region, **options)
    along = (seg[1] - seg[0]) / np.linalg.norm(seg[1] - seg[0])
    tangent = np.array([along[1], -along[0]])
    half = min(0.5 * float(np.linalg.norm(seg[1] - seg[0])), 10.0 * spacing)
    ahead, closed = _branch(flow, origin, tangent, t, region, spacing, half, max_points, origin,
                            options)
    if closed:
        return [np.vstack([origin, ahead])]
    behind, _ = _branch(flow, origin, -tangent, t, region, spacing, half, max_points, origin,
                        options)
    return [np.vstack([behind[::-1], origin, ahead])]
