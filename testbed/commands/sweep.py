"""``testbed sweep``: a grid or random sample of runs on a Dask cluster (``testbed.studies.sweep``).
"""

from __future__ import annotations

import logging
from pathlib import Path

from testbed.commands import add_batch_options, add_format_option, out_path, tally
from testbed.errors import UsageError
from testbed.report import write_report
from testbed.studies.sweep import run_sweep
from testbed.studies.sweep_spec import load_spec

log = logging.getLogger(__name__)


def _sweep(args) -> int:
    spec = load_spec(args.spec)
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1 (got {args.workers})")
    if args.workers is not None and args.scheduler:
        raise UsageError("--workers sizes the embedded cluster; with --scheduler start workers "
                         "with 'dask worker'")
    out = Path(args.out) if args.out else Path("runs") / f"sweep-{spec.name}"
    result = run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers,
                       resume=args.resume, retry_errors=args.retry_errors,
                       progress=not args.quiet)
    done = tally(result.verdicts, result.statuses)
    rate = result.ran / result.wall_seconds if result.ran and result.wall_seconds else 0.0
    print(f"sweep {spec.name}: {result.total} points, {result.skipped} already done, "
          f"{result.ran} run in {result.wall_seconds:.1f} s ({rate:.2f} runs/s): {done}")
    print(f"  table:   {result.table}")
    for path in result.figures:
        print(f"  figure:  {path}")
    print(f"  report:  {write_report(out, progress=not args.quiet)}")
    if result.errored:
        log.error("testbed sweep: %d of %d points errored (see the error column; "
                  "--retry-errors runs them again)", result.errored, result.total)
        return 1
    return 0


def register(sub) -> None:
    p = sub.add_parser("sweep", help="run a parameter sweep on Dask (grid or random, x seeds)")
    p.add_argument("spec", help="a sweep spec TOML file or a shipped sweep name")
    add_batch_options(p, "sweep")
    p.add_argument("--out", type=out_path, help="sweep directory (default runs/sweep-NAME)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_format_option(p)
    p.set_defaults(func=_sweep)
