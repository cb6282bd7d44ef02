"""``testbed report DIR``: the HTML page of a run, sweep, comparison or reproduction
(``testbed.report``; docs/design.md "Reports")."""

from __future__ import annotations

from pathlib import Path

from testbed.report import write_report


def _report(args) -> int:
    path = write_report(Path(args.directory), progress=not args.quiet)
    print(f"report: {path}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("report", help="write report.html for a run, sweep or compare directory")
    p.add_argument("directory", help="a run, sweep, compare or reproduce directory")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_report)
