"""The report page of one run directory (docs/design.md "Reports"): its provenance, the run's
verdict, its metrics, the error over time and the trajectories (interactive), every figure, the
video, its status and faults as a timeline and the resolved scenario, everything either drawn
into the page or linked relatively."""

from __future__ import annotations

import json
import tomllib
from html import escape
from pathlib import Path

import numpy as np

from testbed.figures.errors import draw_errors, has_errors
from testbed.figures.quantities import heading, shown
from testbed.figures.style import Units, flow_units, plt
from testbed.figures.timeline import draw_timeline
from testbed.groundtruth.truth import TruthRecord
from testbed.report import interactive
from testbed.report.html import embedded_figure, figure, file_links, page, pairs, table
from testbed.report.provenance import provenance_block
from testbed.scoring.verdict import outcome, verdict

__all__ = ["FIGURE_SUFFIXES", "UP", "VIDEO_TYPES", "is_run", "run_page", "run_units", "status_tag",
           "verdict_badge"]

FIGURE_SUFFIXES = (".png", ".svg")
"""Figures shown in the page; other copies (``.pdf``) are listed with the files."""
VIDEO_TYPES = {".mp4": "video/mp4", ".webm": "video/webm"}
RUN_FILES = ("summary.json", "scenario.toml", "run.npz")
UP = "up: the whole set"
"""The text of a run page's link to the page of its set."""


def is_run(directory: Path) -> bool:
    """Whether ``directory`` is a run directory (``testbed run``)."""
    return all((directory / name).is_file() for name in RUN_FILES)


def verdict_badge(summary: dict) -> str:
    """The verdict of a run's ``summary`` (``testbed.scoring.verdict``, computed from its
    fields, so that a directory written before summaries carried it reads the same): green
    only when the team held the structure, amber when it lost it in a run that went on, red
    when the run left the domain off it."""
    found = verdict(summary)
    kind = outcome(found["held"], summary["status"])
    kind = kind if kind in ("held", "lost") else "ended"
    return f'<span class="verdict {kind}">{escape(found["label"])}</span>'


def status_tag(status: str) -> str:
    """A run's status (did it run to its end), uncoloured: the verdict is the badge."""
    return f'<span class="status">{escape(status)}</span>'


def run_units(scenario: dict) -> Units:
    """The units of a resolved ``scenario.toml`` (``figures.style.flow_units``)."""
    flow = scenario.get("flow", {})
    return flow_units(flow.get("slug", ""), "transform" in flow)


def _timeline(summary: dict, units: Units) -> str:
    roles = summary["team"]["roles"]
    fig, ax = plt.subplots(figsize=(8.0, 0.9 + 0.32 * len(roles)))
    draw_timeline(ax, summary["faults"], roles, summary["simulated_seconds"], summary["status"],
                  units)
    text = embedded_figure(fig, "Faults over time, one row per robot (docs/design.md, "
                                "\"Faults and statuses\")")
    plt.close(fig)
    return text


def _errors(series: dict, units: Units, d_min: float | None) -> str:
    fig, ax = plt.subplots(figsize=(8.0, 3.2))
    draw_errors(ax, series, units, d_min)
    text = embedded_figure(fig, "Error over time: each tracker C's distance to the truth, the "
                                "team's estimate's, and the periods with a straddle lost (grey)")
    plt.close(fig)
    return text


def _faults(faults: list[dict], units: Units) -> str:
    if not faults:
        return "<p>No fault was recorded.</p>"
    rows = [(shown("t", f["t"]), f["robot"], f["kind"], f.get("detail", "")) for f in faults]
    return table((units.axis("t", units.time), "robot", "kind", "detail"), rows)


def _plots(directory: Path, series: dict, summary: dict, units: Units, d_min: float | None
           ) -> tuple[str, list[str]]:
    """The page's head and its sections of plots: the trajectories and the error over time,
    interactive where Bokeh is installed (``testbed.report.interactive``), else the error over
    time as a picture (the trajectories are ``trajectories.png``)."""
    if not (interactive.available() and has_errors(series) and "true_xy" in series):
        return "", ["<h2>Error over time</h2>", _errors(series, units, d_min)]
    t_end = float(series["t"][-1]) if len(series["t"]) else 0.0
    truth_path = directory / "truth.npz"
    truth = TruthRecord.load(truth_path) if truth_path.is_file() else None
    boundary = truth.polylines(t_end) if truth is not None else []
    window = None if truth is None else (truth.window.xmin, truth.window.xmax,
                                         truth.window.ymin, truth.window.ymax)
    head, errors, tracks = interactive.interactive_plots(
        series, summary["team"]["roles"], boundary, units, d_min, window)
    hint = ("<p class=muted>Drag to pan, scroll to zoom, hover for values; click a legend "
            "entry to hide it.</p>")
    return head, ["<h2>Error over time</h2>", hint, f'<div class="plot">{errors}</div>',
                  "<h2>Trajectories</h2>", f'<div class="plot">{tracks}</div>']


def run_page(directory: Path, up: str | None = None) -> str:
    """The page of the run in ``directory``; ``up``, a relative link to the index page of the
    set the run belongs to, if any."""
    summary = json.loads((directory / "summary.json").read_text())
    scenario_text = (directory / "scenario.toml").read_text()
    scenario = tomllib.loads(scenario_text)
    units = run_units(scenario)
    with np.load(directory / "run.npz") as npz:
        series = {key: npz[key] for key in npz.files if key in
                  ("t", "c_error", "estimate_error", "straddle_ok", "true_xy", "estimate_xy")}
    d_min = scenario.get("strategy", {}).get("d_min")
    title = f"{summary['scenario']} ({summary['strategy']}, seed {summary['seed']})"
    files = sorted(p.name for p in directory.iterdir()
                   if p.is_file() and not p.name.startswith(".") and p.name != "report.html")
    figures = [name for name in files if Path(name).suffix in FIGURE_SUFFIXES]
    videos = [name for name in files if Path(name).suffix in VIDEO_TYPES]
    rtf = summary.get("realtime_factor")
    shown_files = [figure(name, name) for name in figures]
    if videos:
        sources = "".join(f'<source src="{escape(name)}" type="{VIDEO_TYPES[Path(name).suffix]}">'
                          for name in videos)
        shown_files.append(f'<figure><video controls muted playsinline preload="auto">{sources}'
                           f"</video><figcaption>{escape(', '.join(videos))}</figcaption>"
                           "</figure>")
    head, plots = _plots(directory, series, summary, units, d_min)
    body = [
        f'<p><a href="{escape(up)}">{UP}</a></p>' if up else "",
        f"<h1>{escape(title)}</h1>",
        provenance_block(directory),
        f"<p>{verdict_badge(summary)} {status_tag(summary['status'])} "
        f"{escape(summary['backend'])} backend, a team of "
        f"{summary['team']['size']} ({escape(' '.join(summary['team']['roles']))}), "
        f"{summary['simulated_seconds']:g} simulated {escape(units.time or 'time units')}"
        + (f" at {rtf:.3g}x real time" if rtf else "") + f", {len(summary['faults'])} "
        "fault(s).</p>",
        "<h2>Metrics</h2>",
        "<p class=muted>In the scenario's units, d_min the straddlers' distance "
        "(docs/design.md, \"Ground truth and scores\").</p>",
        pairs((heading(k, units), shown(k, v)) for k, v in summary["metrics"].items()),
        *plots,
        "<h2>Figures and video</h2>" if shown_files else "",
        f'<div class="row">{"".join(shown_files)}</div>',
        "<h2>Status and faults</h2>", _timeline(summary, units),
        _faults(summary["faults"], units),
        "<h2>Scenario</h2>",
        "<p class=muted>The resolved scenario: <code>testbed run scenario.toml</code> in "
        "this folder runs it again.</p>",
        f"<pre>{escape(scenario_text)}</pre>",
        "<h2>Files</h2>", file_links(directory, files),
    ]
    return page(title, body, head)
