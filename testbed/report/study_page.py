"""The page of a study directory (``testbed localization-study``, ``testbed calibration-study``;
docs/cameras.md "The calibration study", "The localization study"): its provenance, its table
(``study.md`` through the one table of every page, its units in its headings), its figures and
its files (docs/design.md "Reports")."""

from __future__ import annotations

from html import escape
from pathlib import Path

from testbed.report.html import figure, file_links, page
from testbed.report.markdown import markdown_html
from testbed.report.provenance import provenance_block
from testbed.report.run_page import FIGURE_SUFFIXES

__all__ = ["is_study", "study_page"]

STUDY_FILES = ("study.csv", "study.md")
"""What every study writes: its rows with every digit, and its table."""


def is_study(directory: Path) -> bool:
    """Whether ``directory`` is a study's (it holds ``STUDY_FILES``)."""
    return all((directory / name).is_file() for name in STUDY_FILES)


def study_page(directory: Path) -> str:
    """The page of the study in ``directory``, titled by its table's heading."""
    heading, _, table = (directory / "study.md").read_text().partition("\n")
    title = heading.lstrip("# ").strip() or f"study {directory.resolve().name}"
    files = sorted(p.name for p in directory.iterdir()
                   if p.is_file() and not p.name.startswith(".") and p.name != "report.html")
    figures = [name for name in files if Path(name).suffix in FIGURE_SUFFIXES]
    body = [f"<h1>{escape(title)}</h1>", provenance_block(directory),
            "<h2>Table</h2>", markdown_html(table),
            "<p class=muted>Every digit in study.csv.</p>"]
    if figures:
        body += ["<h2>Figures</h2>",
                 f'<div class="row">{"".join(figure(name, name) for name in figures)}</div>']
    body += ["<h2>Files</h2>", file_links(directory, files)]
    return page(title, body)
