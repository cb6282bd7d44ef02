"""``testbed report DIR``: the HTML page of a run, sweep, comparison, reproduction or study
(``testbed.report``; docs/design.md "Reports")."""

from __future__ import annotations

from pathlib import Path

from testbed.report import write_report
from testbed.run.pool import cores


def _report(args) -> int:
    path = write_report(Path(args.directory), progress=not args.quiet, workers=cores(),
                        figures=args.figures)
    print(f"report: {path}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("report", help="write report.html for a run, sweep, comparison or study")
    p.add_argument("directory", help="a run, sweep, compare, reproduce or study directory")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--figures", action="store_true",
                   help="also draw each run's trajectories.png where it has none (the runs of "
                        "`testbed run --seeds` are written without theirs)")
    p.set_defaults(func=_report)
