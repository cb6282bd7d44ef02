"""Whole manifolds inside D from one straddling segment, by PIM continuation.

Starting from the manifold point on the user's segment, the curve is followed
both ways at the fixed time t: a short segment J is laid across the predicted
continuation (the last secant extended by ``spacing``), and its PIM triple
(``pim.refine_triple``) gives the next point. Working at one time makes the
result the manifold at time t also for unsteady flows (the LCS the scoring
compares with); ``pim.propagate_triple`` is the paper's propagation in time.
A step that would leave D is shortened to end just inside D's edge, so the
curve reaches the edge that cuts it. Ordered along the curve, the points
represent closed loops and manifolds that fold back across a height alike.
"""

from __future__ import annotations

import math

import numpy as np

from testbed.flows.base import Box, Flow
from testbed.groundtruth.pim import PimError, as_segment, manifold_point

__all__ = ["manifold"]

_HALVINGS = 4
"""How often a failed continuation step is retried at half the spacing."""


_EDGE_MARGIN = 1e-3
"""How far inside D's edge (a fraction of D's smaller side) a step that would leave D ends."""


def _to_edge(prev: np.ndarray, tangent: np.ndarray, region: Box) -> float:
    """The distance from ``prev`` along ``tangent`` to D's edge less the margin."""
    margin = _EDGE_MARGIN * min(region.width, region.height)
    reach = math.inf
    for axis, (lo, hi) in enumerate(((region.xmin, region.xmax), (region.ymin, region.ymax))):
        if tangent[axis] > 0:
            reach = min(reach, (hi - margin - prev[axis]) / tangent[axis])
        elif tangent[axis] < 0:
            reach = min(reach, (lo + margin - prev[axis]) / tangent[axis])
    return reach


def _bend(tangent: np.ndarray, step: np.ndarray, before: float) -> float:
    """The curvature of the manifold between the secant ``tangent`` (unit) of length
    ``before`` and the next secant ``step``: the turning angle over the mean chord length."""
    length = float(np.linalg.norm(step))
    cosine = float(np.clip(np.dot(tangent, step) / length, -1.0, 1.0))
    return 2.0 * math.acos(cosine) / (before + length)


def _branch(flow, start, tangent, t, region, spacing, chord, half, max_points, origin, options):
    """Points (k, 2) following the manifold from ``start`` along ``tangent``; True if it closed.

    With a ``chord`` tolerance, the steps shrink where the manifold bends so that each chord
    stays within ``chord`` of its arc (sagitta kappa h^2 / 8), down to ``spacing`` / 2^4; the
    first step, before any bend is known, is that shortest one, and a step whose chord would
    bend more is retried at the step the new bend allows. The crossing segments reach at most 3
    steps to either side (the secant's prediction is off by about kappa step^2): a short step
    near a bend or near D's edge then crosses the manifold once and stays inside D."""
    points, prev, before, kappa, travelled = [], start, None, 0.0, 0.0
    floor = spacing / 2**_HALVINGS
    for _ in range(max_points):
        edge = _to_edge(prev, tangent, region)
        if edge < 0.01 * spacing:
            return np.array(points).reshape(-1, 2), False
        if chord is None:
            step = spacing
        elif before is None:
            step = floor
        else:
            step = spacing if kappa == 0 else max(floor, min(spacing,
                                                             math.sqrt(8.0 * chord / kappa)))
        step, found = min(step, edge), None
        for _ in range(_HALVINGS + 2):
            centre = prev + step * tangent
            normal = np.array([-tangent[1], tangent[0]])
            reach = min(half, 3.0 * step)
            across = np.stack([centre - reach * normal, centre + reach * normal])
            try:
                p = manifold_point(flow, across, t, region, **options)
            except PimError:
                step *= 0.5
                continue
            if np.dot(p - prev, tangent) > 0.1 * step:
                if chord is not None and before is not None:
                    bend = _bend(tangent, p - prev, before)
                    allowed = max(floor, math.sqrt(8.0 * chord / bend)) if bend > 0 else step
                    if allowed < 0.5 * step:  # this chord cuts the bend by more than ``chord``
                        kappa, step = bend, allowed
                        continue
                    kappa = bend
                found = p
                break
            step *= 0.5
        if found is None:
            break
        before = float(np.linalg.norm(found - prev))
        tangent = (found - prev) / before
        travelled += before
        points.append(found)
        prev = found
        # a loop closes within one step of its origin (with ``chord``, the last step taken, so
        # that the closing chord bends no more than the others)
        if travelled > 4 * spacing and \
                np.linalg.norm(found - origin) < (spacing if chord is None else before):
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
    chord: float | None = None,
    max_points: int = 1000,
    **options,
) -> list[np.ndarray]:
    """The stable manifold B_S at time ``t`` inside ``region`` D through the straddling
    ``segment`` (2, 2), as a list of (n, 2) polylines; ``backward=True`` gives B_U.

    ``spacing`` is the distance between points (default 1 % of D's diagonal), or with a
    ``chord`` tolerance the largest one, shorter where the manifold bends (``_branch``);
    the crossing segments are as long as the user's, at most 3 steps to either side.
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
    ahead, closed = _branch(flow, origin, tangent, t, region, spacing, chord, half, max_points,
                            origin, options)
    if closed:
        return [np.vstack([origin, ahead])]
    behind, _ = _branch(flow, origin, -tangent, t, region, spacing, chord, half, max_points,
                        origin, options)
    return [np.vstack([behind[::-1], origin, ahead])]
