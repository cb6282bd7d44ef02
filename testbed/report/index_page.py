"""The index page of a set of runs (a sweep, a comparison, a reproduction, a batch of seeds;
docs/design.md "Reports"): its provenance, its summary (a sweep's points over their seeds, a
comparison's ``table.md``, a reproduction's ``report.md``, a batch's mean row and the error over
time of every seed), its figures, and one row per run, leading with its verdict, linking the
run's own page."""

from __future__ import annotations

import json
import os
import tomllib
from html import escape
from pathlib import Path

import numpy as np

from testbed.figures.errors import draw_seed_errors
from testbed.figures.quantities import heading, read_rows, shown
from testbed.figures.style import Units, plt
from testbed.report.html import embedded_figure, figure, file_links, link, page, table
from testbed.report.markdown import markdown_html
from testbed.report.provenance import provenance_block
from testbed.report.run_page import FIGURE_SUFFIXES, is_run, verdict_badge
from testbed.report.set_summary import interval_number, set_units, sweep_summary, verdict_word
from testbed.studies.intervals import CONFIDENCE, counted

__all__ = ["index_page", "run_directories"]

RUN_METRICS = ("straddle_fraction", "c_error_mean", "c_error_mean_dmin", "valid_fraction")
"""The metrics of each run shown in the index (every metric is on the run's page)."""
SUMMARIES = {"comparison": "table.md", "reproduction": "report.md"}
"""The summary a comparison or a reproduction writes, shown as its page's summary."""


def run_directories(directory: Path) -> list[Path]:
    """Every run directory under ``directory`` (not inside another run's), sorted."""
    found = []
    for root, dirs, _ in os.walk(directory):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        here = Path(root)
        if here != directory and is_run(here):
            found.append(here)
            dirs[:] = []
    return found


def _results(directory: Path) -> list[dict[str, str]]:
    path = directory / "results.csv"
    return read_rows(path) if path.is_file() else []


def _kind(directory: Path) -> str:
    if (directory / "table.md").is_file():  # a comparison is a sweep with its own tables
        return "comparison"
    if (directory / "spec.toml").is_file():
        return "sweep"
    if (directory / "report.md").is_file():
        return "reproduction"
    if (directory / "results.csv").is_file():
        return "seeds"
    return "set of runs"


def _title(kind: str, directory: Path, spec: dict, summaries: list[dict]) -> str:
    if kind == "sweep" and spec.get("name"):
        return f"sweep {spec['name']}"
    if kind == "comparison" and spec.get("suite"):
        return f"comparison on suite {spec['suite']}"
    if kind == "seeds" and summaries:
        seeds = ", ".join(str(s["seed"]) for s in summaries)
        return f"{summaries[0]['scenario']} ({summaries[0]['strategy']}), seeds {seeds}"
    return f"{kind} {directory.resolve().name}"


def _count(kind: str, runs: list[Path], rows: list[dict]) -> str:
    """How many runs the set holds, and how many have a directory (with its page)."""
    if rows and len(rows) != len(runs):
        kept = (f"{len(runs)} of them with a run directory and its page" if runs else
                "their run directories were not kept (save_runs = false): results.csv "
                "holds every metric")
        return f"<p>{len(rows)} runs ({kind}); {kept}.</p>"
    if len(runs) == 1:
        return "<p>1 run, with its directory and its page.</p>"
    return f"<p>{len(runs)} runs, each with its directory and its page.</p>"


def _seeds_figure(runs: list[Path], directory: Path, units: Units) -> str:
    drawn = []
    for run in runs:
        with np.load(run / "run.npz") as npz:
            drawn.append((run.relative_to(directory).as_posix(),
                          {k: npz[k] for k in ("t", "c_error") if k in npz.files}))
    fig, ax = plt.subplots(figsize=(8.0, 3.2))
    draw_seed_errors(ax, drawn, units)
    text = embedded_figure(fig, "Error over time of every seed: the largest distance of a "
                                "tracker C to the truth")
    plt.close(fig)
    return text


def index_page(directory: Path, runs: list[Path]) -> str:
    """The page of the set in ``directory`` whose run directories are ``runs``."""
    kind = _kind(directory)
    spec_path = directory / "spec.toml"
    spec = tomllib.loads(spec_path.read_text()) if spec_path.is_file() else {}
    summaries = [json.loads((run / "summary.json").read_text()) for run in runs]
    rows = _results(directory)
    units = set_units(runs)
    title = _title(kind, directory, spec, summaries)
    files = sorted(p.name for p in directory.iterdir()
                   if p.is_file() and not p.name.startswith(".") and p.name != "report.html")
    body = [f"<h1>{escape(title)}</h1>", provenance_block(directory, runs),
            _count(kind, runs, rows)]
    if spec.get("description"):
        body.append(f"<p>{escape(spec['description'])}</p>")
    if kind in SUMMARIES:
        body += ["<h2>Summary</h2>", markdown_html((directory / SUMMARIES[kind]).read_text())]
    elif kind == "sweep":
        metrics = list(dict.fromkeys([*spec.get("metrics", ()), "straddle_fraction",
                                      "c_error_mean_dmin"]))
        body += ["<h2>Summary</h2>",
                 f"<p class=muted>Each point over its seeds: the mean ± the half-width of its "
                 f"{100 * CONFIDENCE:.0f}% t-interval where it shows at the printed "
                 "digits.</p>", sweep_summary(rows, metrics, units)]
    figures = [name for name in files if Path(name).suffix in FIGURE_SUFFIXES]
    if figures or (kind == "seeds" and runs):
        shown = [figure(name, name) for name in figures]
        if kind == "seeds" and runs:
            shown.append(_seeds_figure(runs, directory, units))
        body += ["<h2>Figures</h2>", f'<div class="row">{"".join(shown)}</div>']
    if runs:
        body += ["<h2>Runs</h2>", _runs_table(directory, runs, summaries, units,
                                              mean_row=kind == "seeds")]
    if spec_path.is_file():
        body += ["<h2>spec.toml</h2>", f"<pre>{escape(spec_path.read_text())}</pre>"]
    body += ["<h2>Files</h2>", file_links(directory, files)]
    return page(title, body)


def _runs_table(directory: Path, runs: list[Path], summaries: list[dict], units: Units,
                mean_row: bool) -> str:
    """A row per run, its verdict first; with ``mean_row`` (a batch of seeds) a last row of
    the means over the runs with their intervals."""
    rows = []
    for run, summary in zip(runs, summaries, strict=True):
        rel = run.relative_to(directory).as_posix()
        metrics = summary["metrics"]
        rows.append((link(f"{rel}/report.html", rel), verdict_badge(summary), summary["status"],
                     summary["strategy"], summary["seed"],
                     *(shown(m, metrics.get(m)) for m in RUN_METRICS)))
    foot = []
    if mean_row:
        values = {m: [s["metrics"][m] for s in summaries if s["metrics"].get(m) is not None]
                  for m in RUN_METRICS}
        words = [verdict_word(s["verdict"]["held"], s["verdict"]["label"], s["status"])
                 for s in summaries]
        foot = [(f"mean ± {100 * CONFIDENCE:.0f}%", escape(counted(words)),
                 counted([s["status"] for s in summaries]), "", "",
                 *(interval_number(m, values[m], units) for m in RUN_METRICS))]
    return table(("run", "verdict", "status", "strategy", "seed",
                  *(heading(m, units) for m in RUN_METRICS)), rows, html_columns=(0, 1),
                 foot=foot)
