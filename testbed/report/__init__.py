"""Reports: ``report.html`` beside the results of a run, a sweep, a comparison, a reproduction
or a study, a page that opens in any browser and links only files beside it, so the folder can
be zipped and mailed (docs/design.md "Reports").

A report is replaced only by another report (the page carries the testbed's generator mark);
any other ``report.html`` is refused. It is written under a temporary name and renamed
(``testbed.run.recorder.atomic_file``).
"""

from __future__ import annotations

import os
import re
from html import unescape
from pathlib import Path

from testbed.errors import OutputError, UsageError
from testbed.report.html import is_report
from testbed.report.index_page import index_page, run_directories
from testbed.report.run_page import UP, is_run, run_page
from testbed.report.study_page import is_study, study_page
from testbed.run.pool import forked_map
from testbed.run.recorder import atomic_file
from testbed.run.rundir import MAP, draw_run_map

__all__ = ["REPORT", "refresh_run_page", "write_report"]

REPORT = "report.html"


def _write(path: Path, text: str) -> None:
    if os.path.lexists(path) and not is_report(path):
        raise OutputError(f"{path} exists and is not a report the testbed wrote: move it away "
                          "to write the report")
    with atomic_file(path, mine=is_report) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_report(directory: Path, progress: bool = False, workers: int = 1,
                 figures: bool = False) -> Path:
    """Write ``directory/report.html`` for the run, the study, or the set of runs (and each
    run's page, on ``workers`` forked processes: ``testbed.run.pool``), in ``directory``;
    returns the index page's path. ``figures`` first draws each run's map where it has none
    (``testbed.run.rundir.draw_run_map``: a batch's runs are written without theirs)."""
    directory = Path(directory)
    if not directory.is_dir():
        raise UsageError(f"{directory}: not a directory")
    if is_run(directory):
        _run_report(directory, None, figures)
        return directory / REPORT
    if is_study(directory):
        if figures:
            raise UsageError(f"{directory}: --figures draws run directories' maps; a study's "
                             "page has its figure already")
        _write(directory / REPORT, study_page(directory))
        return directory / REPORT
    runs = run_directories(directory)
    if not runs and not (directory / "results.csv").is_file():
        raise UsageError(f"{directory}: not a run, sweep, compare or study directory (no "
                         "summary.json, run.npz and scenario.toml, no results.csv, no study.csv "
                         "and study.md, no run directories below)")
    ups = [Path(os.path.relpath(directory / REPORT, run)).as_posix() for run in runs]
    forked_map(lambda k: _run_report(runs[k], ups[k], figures), len(runs), workers,
               "report" if progress else None)
    _write(directory / REPORT, index_page(directory, runs))
    return directory / REPORT


def _run_report(run: Path, up: str | None, figures: bool) -> None:
    """The page of the run directory ``run`` (``up``: the link to its set's page), after its
    map if ``figures`` and it has none."""
    if figures and not (run / MAP).exists():
        draw_run_map(run)
    try:
        page = run_page(run, up=up)
    except (KeyError, TypeError) as err:  # a summary.json edited or cut short by hand
        raise UsageError(f"{run / 'summary.json'}: not a run summary the testbed wrote "
                         f"(missing or wrong {err})") from None
    _write(run / REPORT, page)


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
