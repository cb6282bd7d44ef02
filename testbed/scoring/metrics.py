"""Scores of a run against ground truth (docs/design.md
"Ground truth and scores").

Every distance is in the scenario's units; ``*_dmin`` versions divide by the
team's d_min. A straddle holds when L and R lie on opposite sides of the true
boundary (the sign of gamma, or the side of the manifold polyline).
"""

from __future__ import annotations

import numpy as np

from robots.team import Mode
from testbed.scoring.truth import Truth

__all__ = ["compute_metrics"]


def _arc_speed(t: np.ndarray, arc: np.ndarray, period: float | None) -> float:
    """Net arc length advanced per unit time along the truth, unwrapped on closed curves."""
    if len(t) < 2 or t[-1] <= t[0]:
        return 0.0
    steps = np.diff(arc, axis=0)
    if period:
        steps = (steps + period / 2) % period - period / 2
    return float(np.mean(np.abs(steps.sum(axis=0))) / (t[-1] - t[0]))


def compute_metrics(series: dict[str, np.ndarray], truth: Truth, d_min: float,
                    triples: np.ndarray) -> dict:
    """The metrics of ``summary.json``: means over every triple (left, tracker, right) of
    ``triples`` (K, 3), rows of the series' robots (``TeamStrategy.triples`` of each team),
    and over the teams' estimates."""
    t, xy = series["t"], series["true_xy"]
    left, centre, right = np.asarray(triples).T
    estimate = series["estimate_xy"]
    c_error = truth.distance(t, xy[:, centre])
    estimate_error = truth.distance(t, estimate)
    straddle = truth.side(t, xy[:, left]) * truth.side(t, xy[:, right]) < 0
    lost = np.flatnonzero(~straddle.all(axis=1))
    straddlers = np.unique(np.concatenate([left, right]))
    metrics = {
        "d_min": d_min,
        "c_error_mean": float(c_error.mean()),
        "c_error_p95": float(np.percentile(c_error, 95)),
        "c_error_max": float(c_error.max()),
        "estimate_error_mean": float(estimate_error.mean()),
        "straddle_fraction": float(straddle.mean()),
        "first_straddle_loss_t": float(t[lost[0]]) if len(lost) else None,
        "arc_speed": _arc_speed(t, truth.arc_position(t, xy[:, centre]), truth.period),
        "active_fraction": float((series["mode"][:, straddlers] == Mode.ACTIVE).mean()),
        "saturation_fraction": float(series["saturated"].mean()),
        "duration": float(t[-1] - t[0]) if len(t) else 0.0,
    }
    for key in ("c_error_mean", "c_error_p95", "c_error_max", "estimate_error_mean"):
        metrics[f"{key}_dmin"] = metrics[key] / d_min
    return metrics
