"""How often a team that starts without knowing where the structure is finds it
(docs/trackers.md "A search start").

``python -m testbed.studies.search_study [--suite heldout] [--starts 20] [--tracker NAME]
[--cases PREFIXES] [--out DIR]`` runs the recommended tracker (or NAME) behind a search start
(``start.kind = "search"``, ``robots.team.search``) on every flow of the suite from ``--starts``
random points each, drawn in the flow's domain at least ``AWAY`` d_min from the truth at t = 0
(``random_starts``), and writes ``search.md``: per
flow the runs that formed a straddle within the duration, the time to straddle, and the
verdicts of the tracking after it, scored as any run from the hand-over on.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from robots.drive.msrv1 import MSRV1
from robots.trackers import RECOMMENDED, resolve
from testbed.flows.saddle import ARENA
from testbed.run.recorder import atomic_file
from testbed.run.world import build_world
from testbed.scoring.verdict import outcome
from testbed.settings.scenario import load_scenario, toml_literal
from testbed.sim.backends import BACKENDS
from testbed.studies.case_generator import Case, Suite
from testbed.studies.compare import compare_spec, find_suite
from testbed.studies.intervals import mean_cell
from testbed.studies.sweep import run_sweep

__all__ = ["AWAY", "random_starts", "search_suite", "main"]

AWAY = 2.0
"""The least distance of a search's start from the truth, in d_min: away from any boundary."""

_MARGIN = 1.0
"""The least distance of a start from the domain's edge, in d_min, beyond the line's spread."""


def random_starts(case: Case, count: int, seed: int) -> list[tuple[float, float]]:
    """``count`` points of ``case``'s domain (in the arena: its floor, with room for the bodies),
    uniform, redrawn until at least AWAY d_min from the truth at t = 0; deterministic in
    ``seed``."""
    scn = load_scenario(case.scenario, [*case.overrides, "duration=0.1"])
    d_min = scn.strategy.team.d_min
    with build_world(scn) as world:
        box, truth = world.flow.domain, world.truth
    if BACKENDS.get(scn.backend).bodies:
        box = ARENA
    edge = (_MARGIN + 1.0) * d_min + MSRV1().circumscribed_radius
    rng = np.random.default_rng(seed)
    points: list[tuple[float, float]] = []
    while len(points) < count:
        p = np.array([rng.uniform(box.xmin + edge, box.xmax - edge),
                      rng.uniform(box.ymin + edge, box.ymax - edge)])
        if truth.distance(np.zeros(1), p[None])[0] >= AWAY * d_min:
            points.append((round(float(p[0]), 4), round(float(p[1]), 4)))
    return points


def search_suite(suite: Suite, count: int) -> Suite:
    """Every case of ``suite`` from ``count`` random starts (``random_starts``, seeded by the
    case's place in the suite), its team of three searching: ``CASE@sK``."""
    cases = []
    for k, case in enumerate(suite.cases):
        kept = [o for o in case.overrides if not o.startswith("strategy.robots")
                and not o.startswith("start.spacing")]
        for j, at in enumerate(random_starts(case, count, k)):
            cases.append(Case(f"{case.label}@s{j}", case.scenario,
                              (*kept, 'start.kind="search"', f"start.at={toml_literal(list(at))}")))
    return Suite(f"{suite.name}-search", f"{suite.description}, {count} searching starts each",
                 tuple(cases))


def _table(suite: Suite, runs: Path, tracker: str) -> str:
    by: dict[str, list[dict]] = {}
    for case in suite.cases:
        summary = json.loads((runs / tracker / f"{case.label}-seed0" / "summary.json").read_text())
        by.setdefault(case.label.split("@")[0], []).append(summary)
    lines = ["| flow | straddle formed | time to straddle | verdicts after it |",
             "|---|---|---|---|"]
    total = found_total = 0
    for flow, summaries in by.items():
        found = [s["search"]["found_at"] for s in summaries if s["search"]["found_at"] is not None]
        words: dict[str, int] = {}
        for s in summaries:
            word = "no structure found" if s["search"]["found_at"] is None else \
                outcome(s["verdict"]["held"], s["status"])
            words[word] = words.get(word, 0) + 1
        time = mean_cell(found, ".3g") if found else "n/a"
        lines.append(f"| {flow} | {len(found)} of {len(summaries)} | {time} | "
                     + ", ".join(f"{w} {n}" for w, n in sorted(words.items())) + " |")
        total += len(summaries)
        found_total += len(found)
    lines.append(f"| **all** | {found_total} of {total} ({100 * found_total / total:.1f}%) | | |")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m testbed.studies.search_study",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="heldout")
    parser.add_argument("--starts", type=int, default=20)
    parser.add_argument("--cases", default="", help="comma-separated label prefixes (all)")
    parser.add_argument("--tracker", default=RECOMMENDED)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--out", type=Path, default=Path("runs/search-study"))
    args = parser.parse_args(argv)
    suite = find_suite(args.suite)
    if args.cases:
        prefixes = tuple(args.cases.split(","))
        suite = Suite(suite.name, suite.description,
                      tuple(c for c in suite.cases if c.label.startswith(prefixes)))
    searching = search_suite(suite, args.starts)
    tracker = resolve(args.tracker)
    run_sweep(compare_spec([tracker], searching, [0]), args.out, workers=args.workers,
              figures=False)
    text = (f"# Search starts: suite '{suite.name}', {args.starts} random starts per flow, "
            f"tracker {tracker}\n\n" + _table(searching, args.out / "runs", tracker))
    with atomic_file(args.out / "search.md") as tmp:
        tmp.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
