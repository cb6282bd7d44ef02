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

from testbed.scoring.metrics import team_indices
from testbed.scoring.truth import Truth

__all__ = ["MAP_BIN", "MAPPING_STRATEGIES", "map_metrics"]

MAP_BIN = 0.25
"""Arc bin of the mapped length, in units of d_min: fine against the spacing
of a formation (several d_min), coarse against one control period's advance."""

MAPPING_STRATEGIES = ("chain",)
"""Strategies scored by the map metrics at every N (N = 3 is the baseline of a sweep
over N); teams larger than three are always."""


def map_metrics(series: dict[str, np.ndarray], truth: Truth, d_min: float,
                team_size: int) -> dict:
    """The map scores of a run whose teams of ``team_size`` have trackers at odd indices."""
    t, xy = series["t"], series["measured_xy"]
    trackers = team_indices(xy.shape[1], team_size)[1]
    points = xy[:, trackers]
    error = truth.distance(t, points)
    arc = truth.arc_position(t, points)
    width = MAP_BIN * d_min
    good = error <= d_min
    covered = arc[good] % truth.period if truth.period else arc[good]
    length = len(np.unique(np.floor(covered / width))) * width
    if truth.period:
        length = min(length, truth.period)
    per_team = arc.reshape(len(t), -1, (team_size - 1) // 2)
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
