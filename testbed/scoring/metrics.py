"""Scores of a run against ground truth (issue: kinematic team, section 5).

Every distance is in the scenario's units; ``*_dmin`` versions divide by the
team's d_min. A straddle holds when L and R lie on opposite sides of the true
boundary (the sign of gamma, or the side of the manifold polyline).
"""

from __future__ import annotations

import numpy as np

from robots.team import ACTIVE
from testbed.scoring.truth import Truth

__all__ = ["compute_metrics", "team_indices"]


def team_indices(n_robots: int, team_size: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices of every triple's two straddlers and tracker C, as (left, centre, right).

    Teams of ``team_size`` robots sit in a row, each ordered L, C, R (three) or
    as a straddle chain S, C, S, ..., S (``robots.chain_strategy``), whose
    triples share their straddlers.
    """
    base = np.arange(0, n_robots, team_size)
    centre = (base[:, None] + np.arange(1, team_size, 2)).ravel()
    return centre - 1, centre, centre + 1


def _arc_speed(t: np.ndarray, arc: np.ndarray, period: float | None) -> float:
    """Net arc length advanced per unit time along the truth, unwrapped on closed curves."""
    if len(t) < 2 or t[-1] <= t[0]:
        return 0.0
    steps = np.diff(arc, axis=0)
    if period:
        steps = (steps + period / 2) % period - period / 2
    return float(np.mean(np.abs(steps.sum(axis=0))) / (t[-1] - t[0]))


def compute_metrics(series: dict[str, np.ndarray], truth: Truth, d_min: float,
                    team_size: int = 3) -> dict:
    """The metrics of ``summary.json`` (means over teams, or triples of a chain, where
    there are several)."""
    t, xy = series["t"], series["true_xy"]
    left, centre, right = team_indices(xy.shape[1], team_size)
    estimate = series["estimate_xy"]
    if estimate.ndim == 2:
        estimate = estimate[:, None, :]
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
        "active_fraction": float((series["mode"][:, straddlers] == ACTIVE).mean()),
        "saturation_fraction": float(series["saturated"].mean()),
        "duration": float(t[-1] - t[0]) if len(t) else 0.0,
    }
    for key in ("c_error_mean", "c_error_p95", "c_error_max", "estimate_error_mean"):
        metrics[f"{key}_dmin"] = metrics[key] / d_min
    return metrics
