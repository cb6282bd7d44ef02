"""The figures of two studies: the comparison's grid of trajectories (docs/trackers.md, "The
comparison protocol") and the localization study's errors and tracking (docs/cameras.md, "The
localization study")."""

from __future__ import annotations

import json
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D

from testbed.figures.plots import draw_scale, draw_tracks, markers
from testbed.figures.style import ROLE_COLOURS, TRUTH_COLOUR, flow_units, plt
from testbed.groundtruth.truth import TruthRecord

__all__ = ["compare_grid", "localization_figure"]

GRID_WIDTH = 6.4
"""The comparison grid's least width, inches, for its legend and titles: one tracker's column
is not a 416 px strip."""
PANEL = 3.0
"""A grid panel's side, inches."""


def compare_grid(rows: Sequence[Mapping[str, str]], runs: Path):
    """Seed 0 of every (case, tracker) run in ``runs`` (``TRACKER/CASE-seed0``): the truth it
    recorded at its end and the tracks, a row per case, a column per tracker, one legend, each
    panel with its axes (in the case's units) and a scale bar of d_min; the rows are those of
    the comparison's ``results.csv``. Returns the figure."""
    first = {(r["block"], r["strategy.name"]): r for r in rows if r["seed"] == "0"}
    cases = list(dict.fromkeys(k[0] for k in first))
    trackers = list(dict.fromkeys(k[1] for k in first))
    fig, axes = plt.subplots(len(cases), len(trackers), squeeze=False,
                             figsize=(max(PANEL * len(trackers), GRID_WIDTH),
                                      PANEL * len(cases) + 0.8))
    roles_seen: dict[str, None] = {}
    for i, case in enumerate(cases):
        for j, tracker in enumerate(trackers):
            ax, row = axes[i, j], first.get((case, tracker))
            ax.tick_params(labelsize=6, length=2, pad=1)
            if i == len(cases) - 1:
                ax.set_xlabel(tracker)
            if j == 0:
                ax.set_ylabel(case)
            run = runs / f"{tracker}/{case}-seed0"
            if row is None or row["status"] == "error" or not (run / "run.npz").is_file():
                ax.set_title("failed", fontsize="small")
                ax.set_xticks([])
                ax.set_yticks([])
                continue
            series = dict(np.load(run / "run.npz"))
            summary = json.loads((run / "summary.json").read_text())
            roles = summary["team"]["roles"]
            roles_seen.update(dict.fromkeys(roles))
            truth = TruthRecord.load(run / "truth.npz")
            t_end = float(series["t"][-1]) if len(series["t"]) else 0.0
            for line in truth.polylines(t_end):
                ax.plot(line[:, 0], line[:, 1], "-", color=TRUTH_COLOUR, lw=1.0)
            draw_tracks(ax, series["true_xy"], roles)
            box = truth.window
            ax.set_xlim(box.xmin, box.xmax)
            ax.set_ylim(box.ymin, box.ymax)
            ax.set_aspect("equal")
            flow = tomllib.loads((run / "scenario.toml").read_text()).get("flow", {})
            length = flow_units(flow.get("slug", ""), "transform" in flow).length
            d_min = summary["metrics"]["d_min"]
            draw_scale(ax, d_min, f"d_min = {d_min:g} {length or '(paper units)'}")
            ax.set_title(f"{100 * float(row['straddle_fraction']):.0f}% straddle, "
                         f"{float(row['c_error_mean_dmin']):.2f} d_min", fontsize="small")
    handles = [Line2D([], [], color=TRUTH_COLOUR, label="truth")]
    handles += [Line2D([], [], color=ROLE_COLOURS[r], marker="o", mec="k", label=r)
                for r in roles_seen]
    handles += markers()
    fig.legend(handles=handles, loc="outside upper center", ncols=len(handles))
    fig.supxlabel("tracker (strategy.name); seed 0 of each case, rows are cases; axes in "
                  "each case's units, the bar d_min")
    return fig


def localization_figure(rows: Sequence[Mapping], base_noise: float):
    """The localization study's rows: the localizer's position error (mm) and heading error
    (degrees) on their own axes, and the tracking (C's mean error, mm; straddle, %), against
    the corner pixel noise (left) and the latency at ``base_noise`` px (right). Returns the
    figure."""
    fig, axes = plt.subplots(3, 2, figsize=(10, 9), sharex="col")
    noise = [r for r in rows if r["sweep"] == "noise"]
    late = [r for r in rows if r["sweep"] == "latency"]
    late += [r for r in noise if r["pixel_noise"] == base_noise and r["latency"] == 0]
    sweeps = [("pixel_noise", "corner pixel noise (px)", noise), ("latency", "latency (s)", late)]
    modes = [r for r in rows if r["sweep"] == "mode"]
    for col, (key, label, sweep) in enumerate(sweeps):
        sweep = sorted(sweep, key=lambda r: r[key])
        x = [r[key] for r in sweep]
        position, heading, tracking = axes[:, col]
        position.plot(x, [1e3 * r["position_error_mean"] for r in sweep], "o-")
        position.set_ylabel("position error, mean (mm)")
        position.set_title("localizer error, analytic mode")
        heading.plot(x, [r["heading_error_mean_deg"] for r in sweep], "s-", color="tab:purple")
        heading.set_ylabel("heading error, mean (degrees)")
        tracking.plot(x, [1e3 * r["c_error_mean"] for r in sweep], "o-", label="C error mean")
        tracking.set_xlabel(label)
        tracking.set_ylabel("C error, mean (mm)")
        twin = tracking.twinx()
        twin.plot(x, [100 * r["straddle_fraction"] for r in sweep], "s--", color="tab:red",
                  label="straddle")
        twin.set_ylabel("straddle (%)", color="tab:red")
        twin.set_ylim(0, 105)
        for r in modes:
            tracking.axhline(1e3 * r["c_error_mean"], lw=0.8, ls=":", color="grey")
            tracking.text(x[-1] if x else 0, 1e3 * r["c_error_mean"], r["mode"],
                          fontsize="x-small", va="bottom", ha="right")
        tracking.set_title("tracking (dotted: each mode at its defaults)")
        for ax in (position, heading, tracking):
            ax.grid(alpha=0.3)
    return fig
