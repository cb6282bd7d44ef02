"""Choosing a tracker setting on the tuning split, and on it alone (docs/trackers.md "The
held-out protocol").

``python -m testbed.studies.tune TRACKER KEY V1,V2,... [--seeds N] [--out DIR]`` runs TRACKER on
every case of the tuning split once per value of its setting KEY (``strategy.KEY``) and prints,
per value, the cases held and accurate (``testbed compare``'s scores). The split is fixed here:
``tuning_suite`` reads only ``testbed/suites/tuning.toml``, takes no suite name, and
``tests/testbed/studies/test_tune.py`` checks that every case it gives is a tuning case with
the one setting added. A default chosen this way names this command in its docstring.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from testbed.settings.scenario import toml_literal
from testbed.settings.seeds import parse_seeds
from testbed.studies.case_generator import Case, Suite, load_suite
from testbed.studies.compare import compare

__all__ = ["SPLIT", "tuning_suite", "main"]

SPLIT = "tuning"
"""The only split a setting is chosen on."""


def tuning_suite(key: str, values: Sequence[float]) -> Suite:
    """The tuning split's cases once per value of ``strategy.KEY``, labelled ``CASE@KEY=V``."""
    split = load_suite(SPLIT)
    cases = tuple(Case(f"{case.label}@{key}={value:g}", case.scenario,
                       (*case.overrides, f"strategy.{key}={toml_literal(float(value))}"))
                  for value in values for case in split.cases)
    return Suite(f"{SPLIT}-{key}", f"{split.description}, once per {key} in "
                 f"{', '.join(f'{v:g}' for v in values)}", cases)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m testbed.studies.tune",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("tracker")
    parser.add_argument("key")
    parser.add_argument("values", help="comma-separated values of strategy.KEY")
    parser.add_argument("--seeds", default="1")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    values = [float(v) for v in args.values.split(",")]
    suite = tuning_suite(args.key, values)
    out = args.out or Path("runs") / f"tune-{args.tracker}-{args.key}"
    rows, _ = compare([args.tracker], suite, parse_seeds(args.seeds), out,
                      workers=args.workers, figures=False)
    for value in values:
        mine = [r for r in rows if r.case.endswith(f"@{args.key}={value:g}")]
        print(f"{args.key} = {value:g}: {sum(r.holds for r in mine)} hold, "
              f"{sum(r.accurate for r in mine)} accurate of {len(mine)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
