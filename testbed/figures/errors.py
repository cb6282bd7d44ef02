"""The error over time of a run: each tracker's distance to the truth, each team's estimate's,
and the periods in which a team lost its straddle (docs/design.md "Ground truth and scores").

Drawn from the ``run.npz`` arrays ``t``, ``c_error`` (T, trackers), ``estimate_error``
(T, teams) and ``straddle_ok`` (T, teams); a run directory written before they were recorded
has none, and the panel says so.
"""

from __future__ import annotations

import numpy as np

from testbed.figures.style import ESTIMATE_COLOUR, ROLE_COLOURS, Units

__all__ = ["ERROR_ARRAYS", "draw_errors", "draw_seed_errors", "has_errors"]

ERROR_ARRAYS = ("c_error", "estimate_error", "straddle_ok")
D_MIN_SHOWN = 0.1
"""d_min is drawn when C's largest error reaches this fraction of it (else it would flatten
the curves)."""
LOST_COLOUR = "0.85"
"""The shading of the periods in which some team's straddle was lost."""


def has_errors(series: dict) -> bool:
    """Whether ``series`` records the error over time (``c_error``)."""
    return "c_error" in series and len(series["t"]) > 0


def _spans(t: np.ndarray, lost: np.ndarray) -> list[tuple[float, float]]:
    """The [start, end) times of each run of True in ``lost``, one period wide each."""
    step = float(t[1] - t[0]) if len(t) > 1 else 1.0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], lost.astype(int), [0]])))
    return [(float(t[a]), float(t[b - 1]) + step) for a, b in zip(edges[::2], edges[1::2],
                                                                   strict=True)]


def draw_errors(ax, series: dict, units: Units, d_min: float | None = None) -> None:
    """C's distance to the truth (one line per tracker, green), the estimate's (red, dashed),
    ``d_min`` (dotted, if given and C comes near it) and the straddle losses (grey bands)
    against time on ``ax``."""
    ax.set_xlabel(units.axis("time t", units.time))
    ax.set_ylabel(units.axis("distance to the truth", units.length))
    if not has_errors(series):
        ax.text(0.5, 0.5, "this run directory records no error over time", ha="center",
                va="center", transform=ax.transAxes)
        return
    t = series["t"]
    if "straddle_ok" in series:
        lost = ~np.all(series["straddle_ok"], axis=1)
        for k, (a, b) in enumerate(_spans(t, lost)):
            ax.axvspan(a, b, color=LOST_COLOUR, lw=0, label="straddle lost" if k == 0 else None)
    c_error = series["c_error"]
    for j in range(c_error.shape[1]):
        ax.plot(t, c_error[:, j], "-", color=ROLE_COLOURS["C"], lw=1.0,
                label="C (tracker)" if j == 0 else None)
    if "estimate_error" in series:
        estimate = series["estimate_error"]
        for j in range(estimate.shape[1]):
            ax.plot(t, estimate[:, j], "--", color=ESTIMATE_COLOUR, lw=1.0,
                    label="estimate" if j == 0 else None)
    if d_min is not None and np.nanmax(c_error, initial=0.0) >= D_MIN_SHOWN * d_min:
        ax.axhline(d_min, color="k", ls=":", lw=0.8, label="d_min")
    ax.set_xlim(float(t[0]), float(t[-1]) if len(t) > 1 else float(t[0]) + 1.0)
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")


def draw_seed_errors(ax, runs: list[tuple[str, dict]], units: Units) -> None:
    """C's distance to the truth over time for each run of a set of seeds (``runs``: label and
    series), the worst tracker of each run at each sample, one line per run, on ``ax``."""
    ax.set_xlabel(units.axis("time t", units.time))
    ax.set_ylabel(units.axis("C's distance to the truth", units.length))
    drawn = [(label, s) for label, s in runs if has_errors(s)]
    for label, series in drawn:
        ax.plot(series["t"], np.nanmax(series["c_error"], axis=1), lw=0.9, label=label)
    if not drawn:
        ax.text(0.5, 0.5, "no run of the set records its error over time", ha="center",
                va="center", transform=ax.transAxes)
        return
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", ncols=max(1, len(drawn) // 8))
