"""Reports: ``report.html`` beside the results of a run, a sweep, a comparison or a reproduction,
a page that opens in any browser and links only files beside it, so the folder can be zipped
and mailed (docs/design.md "Reports").

A report is replaced only by another report (the page carries the testbed's generator mark);
any other ``report.html`` is refused. It is written under a temporary name and renamed
(``testbed.run.recorder.atomic_file``).
"""

from __future__ import annotations

import os
import re
from html import unescape
from pathlib import Path

from tqdm import tqdm

from testbed.errors import OutputError, UsageError
from testbed.report.html import is_report
from testbed.report.index_page import index_page, run_directories
from testbed.report.run_page import UP, is_run, run_page
from testbed.run.recorder import atomic_file

__all__ = ["REPORT", "refresh_run_page", "write_report"]

REPORT = "report.html"


def _write(path: Path, text: str) -> None:
    if os.path.lexists(path) and not is_report(path):
        raise OutputError(f"{path} exists and is not a report the testbed wrote: move it away "
                          "to write the report")
    with atomic_file(path, mine=is_report) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_report(directory: Path, progress: bool = False) -> Path:
    """Write ``directory/report.html`` for the run, or for the set of runs (and each run's
    page), in ``directory``; returns the index page's path."""
    directory = Path(directory)
    if not directory.is_dir():
        raise UsageError(f"{directory}: not a directory")
    if is_run(directory):
        _write(directory / REPORT, run_page(directory))
        return directory / REPORT
    runs = run_directories(directory)
    if not runs and not (directory / "results.csv").is_file():
        raise UsageError(f"{directory}: not a run, sweep or compare directory (no summary.json, "
                         "run.npz and scenario.toml, no results.csv, no run directories below)")
    for run in tqdm(runs, desc="report", unit="run", disable=not progress, leave=False):
        up = os.path.relpath(directory / REPORT, run)
        _write(run / REPORT, run_page(run, up=Path(up).as_posix()))
    _write(directory / REPORT, index_page(directory, runs))
    return directory / REPORT


def refresh_run_page(run: Path) -> Path | None:
    """Write the page of the run directory ``run`` again (after a file was added to it, a
    video), keeping the link up to its set's page; only where the page there is a report the
    testbed wrote (``--no-report`` left none, and another file is not replaced). Returns the
    page's path, or None if there was none to refresh."""
    path = Path(run) / REPORT
    if not is_report(path):
        return None
    up = re.search(f'<a href="([^"]*)">{re.escape(UP)}</a>', path.read_text(encoding="utf-8"))
    _write(path, run_page(Path(run), up=unescape(up[1]) if up else None))
    return path
