"""``testbed compare``: every strategy on every case of a suite over seeds (docs/trackers.md)."""

from __future__ import annotations

import sys
from pathlib import Path

from tqdm import tqdm

from robots.trackers import TRACKERS as STRATEGIES
from testbed.errors import UsageError
from testbed.settings.scenario import BACKENDS
from testbed.studies.compare import SUITES, compare

DEFAULT_STRATEGIES = ("paper", "drifter", "normal", "affine", "local-pim", "hybrid")


def _strategies(text: str) -> list[str]:
    names = [s.strip() for s in text.split(",") if s.strip()]
    unknown = [s for s in names if s not in STRATEGIES]
    if not names or unknown:
        raise UsageError(f"--strategies {text!r}: unknown {', '.join(map(repr, unknown))}; "
                         f"allowed: {', '.join(STRATEGIES)}")
    return names


def _compare(args) -> int:
    if args.suite not in SUITES:
        raise UsageError(f"--suite {args.suite!r}: allowed: {', '.join(SUITES)}")
    suite = SUITES[args.suite]
    strategies = _strategies(args.strategies)
    out = Path(args.out) if args.out else Path("runs") / f"compare-{suite.name}"
    total = len(strategies) * len(suite.cases) * args.seeds
    bar = tqdm(total=total, unit="run", desc=f"compare {suite.name}", disable=args.quiet,
               file=sys.stderr)

    def progress(result) -> None:
        bar.update(1)
        if result.error:
            bar.write(f"failed: {result.spec.strategy} / {result.spec.case.label} seed "
                      f"{result.spec.seed}: {result.error}")

    try:
        _, text = compare(strategies, suite, args.seeds, out, args.backend, args.workers,
                          figures=not args.no_figures, progress=progress)
    finally:
        bar.close()
    print(text)
    print(f"tables: {out / 'table.md'}, {out / 'table.csv'}; runs: {out / 'runs'}"
          + ("" if args.no_figures else f"; figure: {out / 'trajectories.png'}"))
    return 0


def register(sub) -> None:
    p = sub.add_parser("compare", help="score strategies on a suite of scenarios over seeds")
    p.add_argument("--strategies", default=",".join(DEFAULT_STRATEGIES),
                   help=f"comma-separated strategy names (default {','.join(DEFAULT_STRATEGIES)}; "
                        f"allowed: {', '.join(STRATEGIES)})")
    p.add_argument("--suite", default="default",
                   help=f"suite of cases (default 'default'; allowed: {', '.join(SUITES)})")
    p.add_argument("--seeds", type=int, default=3, help="seeds 0 ... N-1 per case (default 3)")
    p.add_argument("--backend", choices=BACKENDS,
                   help="replace every scenario's backend (default: each scenario's own)")
    p.add_argument("--workers", type=int,
                   help="parallel processes (default: os.cpu_count())")
    p.add_argument("--out", help="output directory (default runs/compare-SUITE); the tables "
                                 "and this comparison's run directories are replaced")
    p.add_argument("--no-figures", action="store_true", help="skip the trajectory grid")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_compare)
