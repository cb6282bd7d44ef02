"""Scores of a run against ground truth (docs/design.md
"Ground truth and scores").

Every distance is in the scenario's units; ``*_dmin`` versions divide by the
team's d_min. A straddle holds when L and R lie on opposite sides of the true
boundary (the sign of gamma, or the side of the manifold polyline).

Only valid samples are scored: those at which every robot is inside the flow's
domain, where the truth is defined (``valid_samples``). ``valid_fraction`` is
their share of the samples the scenario's duration asks for, so that a run
that ended early never counts as holding the straddle over time it did not
run; with no valid sample every score is None.

The scores are computed from the run's error series (``error_series``), which
``run.npz`` also holds: ``c_error`` (T, trackers), ``side`` (T, N),
``straddle_ok`` (T, teams) and ``estimate_error`` (T, teams) (docs/design.md
"The run directory").

The triples scored may change during a run: a chain that loses a robot re-forms
(docs/trackers.md "A chain that loses a robot"), and from then on its re-formed
triples are scored, not the ones it started with. ``triples`` is then (T, K, 3),
each sample's triples in K slots, a slot the chain no longer fills -1 (its
``c_error`` NaN, left out of every score).
"""

from __future__ import annotations

import numpy as np

from robots.team import Mode
from testbed.flows.base import Box
from testbed.groundtruth.truth import Truth

__all__ = ["ERROR_SERIES", "compute_metrics", "error_series", "valid_samples"]


def _arc_speed(t: np.ndarray, arc: np.ndarray, period: float | None,
               kept: np.ndarray) -> float:
    """Net arc length advanced per unit time along the truth, unwrapped on closed curves, by
    each slot's tracker over the steps ``kept`` (T - 1, K) in which it stays the slot's."""
    if len(t) < 2 or t[-1] <= t[0]:
        return 0.0
    steps = np.diff(arc, axis=0)
    if period:
        steps = (steps + period / 2) % period - period / 2
    if not kept.all():
        steps = np.where(kept, steps, 0.0)
    return float(np.mean(np.abs(steps.sum(axis=0))) / (t[-1] - t[0]))


def _over(values: np.ndarray, present: np.ndarray) -> np.ndarray:
    """``values`` where ``present``: the array itself where every slot is (the same float
    sums as before triples could change), else its present entries."""
    return values if present.all() else values[present]


def _slots(triples: np.ndarray, samples: int) -> np.ndarray:
    """(T, K, 3) ``triples`` given as (K, 3) or (T, K, 3) (module docstring)."""
    triples = np.asarray(triples, dtype=int)
    if triples.ndim == 3:
        return triples
    return np.broadcast_to(triples.reshape(-1, 3), (samples, len(triples.reshape(-1, 3)), 3))


def _gather(values: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(T, K, ...) ``values`` (T, N, ...) at the robots ``rows`` (T, K) of each sample (row 0
    where a slot is -1)."""
    index = np.maximum(rows, 0).reshape(*rows.shape, *([1] * (values.ndim - 2)))
    return np.take_along_axis(values, index, axis=1)


SCORES = ("c_error_mean", "c_error_p95", "c_error_max", "estimate_error_mean",
          "straddle_fraction", "first_straddle_loss_t", "arc_speed", "active_fraction",
          "saturation_fraction", "duration")
"""The metrics of ``compute_metrics`` besides ``d_min``, ``valid_fraction`` and ``*_dmin``."""


ERROR_SERIES = ("c_error", "side", "straddle_ok", "estimate_error")
"""The arrays of ``error_series``, written to ``run.npz`` beside the recorded series."""


def error_series(series: dict[str, np.ndarray], truth: Truth, triples: np.ndarray,
                 teams: list[slice]) -> dict[str, np.ndarray]:
    """The run's errors against ``truth`` at every recorded sample, from ``true_xy`` and
    ``estimate_xy``: ``c_error`` (T, trackers) each triple's tracker's distance to the truth, in
    the order of ``triples`` (K, 3) or (T, K, 3) (rows of the robots, ``World.triples``; module
    docstring), NaN in an empty slot; ``side`` (T, N) int8, the sign of each robot's signed
    distance, 0 where the truth is not defined (outside its window); ``straddle_ok`` (T, teams)
    bool, every triple of the team (its rows ``teams``) with its two straddlers on opposite
    sides; ``estimate_error`` (T, teams)."""
    t, xy = series["t"], series["true_xy"]
    triples = _slots(triples, len(t))
    present = triples[..., 1] >= 0
    side = np.asarray(truth.side(t, xy)).astype(np.int8)
    side[~truth.window.contains(xy)] = 0
    held = _gather(side, triples[..., 0]).astype(int) * _gather(side, triples[..., 2]) < 0
    held |= ~present
    first = triples[np.argmax(present, axis=0), np.arange(triples.shape[1]), 1]
    team_of = np.array([next((k for k, rows in enumerate(teams) if rows.start <= c < rows.stop),
                             -1) for c in first], dtype=int)
    straddle_ok = np.stack([held[:, team_of == k].all(axis=1) for k in range(len(teams))],
                           axis=1).reshape(len(t), len(teams))
    c_error = np.asarray(truth.distance(t, _gather(xy, triples[..., 1])), dtype=float)
    c_error[~present] = np.nan
    return {
        "c_error": c_error,
        "side": side,
        "straddle_ok": straddle_ok,
        "estimate_error": np.asarray(truth.distance(t, series["estimate_xy"]), dtype=float),
    }


def valid_samples(series: dict[str, np.ndarray], domain: Box,
                  disabled_at: np.ndarray | None = None) -> np.ndarray:
    """(T,) True where every robot of ``series["true_xy"]`` is inside the flow's ``domain``,
    but for those disabled by then (``disabled_at`` (N,) times, inf for the others)."""
    inside = domain.contains(series["true_xy"])
    if disabled_at is not None:
        inside |= series["t"][:, None] >= disabled_at[None, :]
    return inside.all(axis=1)


def compute_metrics(series: dict[str, np.ndarray], truth: Truth, d_min: float,
                    triples: np.ndarray, planned: int | None = None) -> dict:
    """The metrics of ``summary.json``: means over every triple (left, tracker, right) of
    ``triples`` (K, 3), rows of the series' robots (``TeamStrategy.triples`` of each team), or
    (T, K, 3) per sample (module docstring), and over the teams' estimates, of the samples of
    ``series`` (the valid ones, module docstring), computed from its error series
    (``ERROR_SERIES``, by ``error_series`` with the same ``triples``); ``valid_fraction`` is
    their number over ``planned`` (default: their number)."""
    t, xy = series["t"], series["true_xy"]
    valid_fraction = len(t) / planned if planned else float(len(t) > 0)
    if not len(t):
        return {"d_min": d_min, "valid_fraction": 0.0, **dict.fromkeys(SCORES),
                **{f"{key}_dmin": None for key in SCORES[:4]}}
    triples = _slots(triples, len(t))
    left, centre, right = triples[..., 0], triples[..., 1], triples[..., 2]
    present = centre >= 0
    estimate_error, side = series["estimate_error"], series["side"]
    c_error = _over(series["c_error"], present)
    straddle = _gather(side, left).astype(int) * _gather(side, right) < 0
    lost = np.flatnonzero(~(straddle | ~present).all(axis=1))
    straddlers = np.unique(np.concatenate([left[present], right[present]]))
    # per sample, which of those robots are a straddler of a triple scored then
    serving = np.zeros((len(t), len(straddlers)), dtype=bool)
    for ends in (left, right):
        hit = (ends[..., None] == straddlers) & present[..., None]
        serving |= hit.any(axis=1)
    active = series["mode"][:, straddlers] == Mode.ACTIVE
    metrics = {
        "d_min": d_min,
        "valid_fraction": valid_fraction,
        "c_error_mean": float(c_error.mean()),
        "c_error_p95": float(np.percentile(c_error, 95)),
        "c_error_max": float(c_error.max()),
        "estimate_error_mean": float(estimate_error.mean()),
        "straddle_fraction": float(_over(straddle, present).mean()),
        "first_straddle_loss_t": float(t[lost[0]]) if len(lost) else None,
        "arc_speed": _arc_speed(t, truth.arc_position(t, _gather(xy, centre)), truth.period,
                                present[1:] & (centre[1:] == centre[:-1])),
        "active_fraction": float(_over(active, serving).mean()),
        "saturation_fraction": float(series["saturated"].mean()),
        "duration": float(t[-1] - t[0]),
    }
    for key in SCORES[:4]:
        metrics[f"{key}_dmin"] = metrics[key] / d_min
    return metrics
