"""Scores of a team as a mapper of the boundary: how much of it, how fast, how well.

The team's map is every position at which its trackers were localized
(``measured_xy``), each at its own time. A map point is good when it lies
within d_min of the true boundary at that time. ``map_length`` is the arc
length of the boundary covered by good points, counted in bins of
``MAP_BIN`` d_min along the boundary's arc (on a closed boundary at most its
perimeter); ``map_rate`` is that length per unit time. ``map_span_mean`` is
the arc the trackers of a team cover at once, summed between neighbours.
"""

from __future__ import annotations

import numpy as np

from testbed.groundtruth.truth import Truth

__all__ = ["MAP_BIN", "map_metrics"]

MAP_BIN = 0.25
"""Arc bin of the mapped length, in units of d_min: fine against the spacing
of a formation (several d_min), coarse against one control period's advance."""

def map_metrics(series: dict[str, np.ndarray], truth: Truth, d_min: float,
                trackers: np.ndarray) -> dict:
    """The map scores of a run whose teams' trackers are the rows ``trackers`` (teams, k) of
    its robots, each team's in chain order (``TeamStrategy.trackers``)."""
    t, xy = series["t"], series["measured_xy"]
    trackers = np.asarray(trackers)
    points = xy[:, trackers.ravel()]
    error = truth.distance(t, points)
    arc = truth.arc_position(t, points)
    width = MAP_BIN * d_min
    good = error <= d_min
    covered = arc[good] % truth.period if truth.period else arc[good]
    length = len(np.unique(np.floor(covered / width))) * width
    if truth.period:
        length = min(length, truth.period)
    per_team = arc.reshape(len(t), *trackers.shape)
    gaps = np.diff(per_team, axis=2)
    if truth.period:
        gaps = (gaps + truth.period / 2) % truth.period - truth.period / 2
    duration = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    return {
        "map_length": float(length),
        "map_rate": float(length / duration) if duration else 0.0,
        "map_error_mean": float(error.mean()),
        "map_error_p95": float(np.percentile(error, 95)),
        "map_error_mean_dmin": float(error.mean() / d_min),
        "map_good_fraction": float(good.mean()),
        "map_span_mean": float(np.abs(gaps).sum(axis=2).mean()),
    }
