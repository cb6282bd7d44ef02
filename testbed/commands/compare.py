"""``testbed compare``: every tracker on every case of a suite over seeds (docs/trackers.md)."""

from __future__ import annotations

import logging
from pathlib import Path

from robots.trackers import ALIASES, available_trackers
from testbed.commands import add_batch_options, add_format_option, out_path, tally
from testbed.errors import UsageError
from testbed.report import write_report
from testbed.settings.seeds import SEEDS_HELP, parse_seeds
from testbed.sim.backends import BACKENDS
from testbed.studies.compare import SUITE_NAMES, compare, find_suite
from testbed.studies.sweep_points import counts

log = logging.getLogger(__name__)

DEFAULT_TRACKERS = ("paper", "drifter", "normal", "affine", "local-pim", "hybrid")


def _trackers(text: str) -> list[str]:
    known = [*available_trackers(), *ALIASES]
    names = [s.strip() for s in text.split(",") if s.strip()]
    unknown = [s for s in names if s not in known]
    if not names or unknown:
        raise UsageError(f"--strategies {text!r}: unknown {', '.join(map(repr, unknown))}; "
                         f"allowed: {', '.join(known)}")
    return names


def _compare(args) -> int:
    try:
        suite = find_suite(args.suite)
    except KeyError:
        raise UsageError(f"--suite {args.suite!r}: allowed: {', '.join(SUITE_NAMES)}") from None
    trackers = _trackers(args.strategies)
    seeds = parse_seeds(args.seeds)
    out = Path(args.out) if args.out else Path("runs") / f"compare-{suite.name}"

    ran = []

    def report(row: dict) -> None:
        ran.append(row)
        if row["status"] == "error":
            log.warning("failed: %s / %s seed %s: %s", row["strategy.name"], row["block"],
                        row["seed"], row["error"])

    rows, text = compare(trackers, suite, seeds, out, args.backend, args.workers,
                         args.scheduler, args.resume, figures=not args.no_figures,
                         progress=not args.quiet, on_row=report,
                         retry_errors=args.retry_errors)
    print(text)
    print(f"compare {suite.name}: {len(ran)} run: {tally(*counts(ran))}")
    print(f"tables: {out / 'table.md'}, {out / 'table.csv'}; results: {out / 'results.csv'}; "
          f"runs: {out / 'runs'}"
          + ("" if args.no_figures else f"; figure: {out / 'trajectories.png'}"))
    print(f"report: {write_report(out, progress=not args.quiet)}")
    failed = sum(r.failed for r in rows)
    if failed:
        log.error("testbed compare: %d of %d runs failed (see %s; --retry-errors runs them "
                  "again)", failed, sum(r.runs for r in rows), out / "table.md")
        return 1
    return 0


def register(sub) -> None:
    p = sub.add_parser("compare", help="score trackers on a suite of scenarios over seeds")
    p.add_argument("--strategies", default=",".join(DEFAULT_TRACKERS),
                   help="comma-separated tracker names (strategy.name)")
    p.add_argument("--suite", default="default",
                   help=f"suite of cases (allowed: {', '.join(SUITE_NAMES)})")
    p.add_argument("--seeds", default="3", help=f"seeds: {SEEDS_HELP}")
    p.add_argument("--backend", choices=BACKENDS.names(),
                   help="replace every scenario's backend (default: each scenario's own)")
    add_batch_options(p, "comparison")
    p.add_argument("--out", type=out_path, help="output directory (default runs/compare-SUITE)")
    p.add_argument("--no-figures", action="store_true", help="skip the trajectory grid")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_format_option(p)
    p.set_defaults(func=_compare)
