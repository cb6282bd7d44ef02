"""The index page of a set of runs (a sweep, a comparison, a reproduction; docs/design.md
"Reports"): its spec or tables, its figures, and one row per run, leading with its verdict,
linking the run's own page."""

from __future__ import annotations

import csv
import json
import os
from html import escape
from pathlib import Path

from testbed.report.html import figure, file_links, link, page, table
from testbed.report.run_page import FIGURE_SUFFIXES, is_run, verdict_badge

__all__ = ["index_page", "run_directories"]

RUN_METRICS = ("straddle_fraction", "c_error_mean", "c_error_mean_dmin", "valid_fraction")
"""The metrics of each run shown in the index (every metric is on the run's page)."""
TABLES = ("table.csv", "results.csv")
"""The results tables of a comparison (aggregated, then per run) or a sweep (per run)."""
TEXTS = ("spec.toml", "report.md")
"""The text files shown as they are: a sweep's spec, a reproduction's report."""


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


def _csv_table(path: Path) -> str:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return "<p>(empty)</p>"
    return table(rows[0], rows[1:])


def _kind(directory: Path) -> str:
    if (directory / "table.csv").is_file():  # a comparison is a sweep with its own tables
        return "comparison"
    if (directory / "spec.toml").is_file():
        return "sweep"
    if (directory / "report.md").is_file():
        return "reproduction"
    return "set of runs"


def index_page(directory: Path, runs: list[Path]) -> str:
    """The page of the set in ``directory`` whose run directories are ``runs``."""
    kind = _kind(directory)
    title = f"{kind} {directory.resolve().name}"
    files = sorted(p.name for p in directory.iterdir()
                   if p.is_file() and not p.name.startswith(".") and p.name != "report.html")
    body = [f"<h1>{escape(title)}</h1>",
            f"<p>{len(runs)} run directories; each links its own page.</p>"]
    for name in TEXTS:
        if name in files:
            body += [f"<h2>{escape(name)}</h2>",
                     f"<pre>{escape((directory / name).read_text())}</pre>"]
    figures = [name for name in files if Path(name).suffix in FIGURE_SUFFIXES]
    if figures:
        body.append("<h2>Figures</h2>")
        body += [figure(name, name) for name in figures]
    rows = []
    for run in runs:
        summary = json.loads((run / "summary.json").read_text())
        rel = run.relative_to(directory).as_posix()
        metrics = summary["metrics"]
        rows.append((link(f"{rel}/report.html", rel), verdict_badge(summary), summary["status"],
                     summary["strategy"], summary["seed"],
                     *(metrics.get(m) for m in RUN_METRICS)))
    if rows:
        body += ["<h2>Runs</h2>",
                 table(("run", "verdict", "status", "strategy", "seed", *RUN_METRICS), rows,
                       html_columns=(0, 1))]
    for name in TABLES:
        if name in files:
            body += [f"<h2>{escape(name)}</h2>", _csv_table(directory / name)]
    body += ["<h2>Files</h2>", file_links(directory, files)]
    return page(title, body)
