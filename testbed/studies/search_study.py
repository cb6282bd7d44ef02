"""How often a team that starts without knowing where the structure is finds it
(docs/trackers.md "A search start").

``python -m testbed.studies.search_study [--suite heldout] [--starts 20] [--tracker NAME]
[--cases PREFIXES] [--out DIR]`` runs the recommended tracker (or NAME) behind a search start
(``start.kind = "search"``, ``robots.team.search``) on every flow of the suite from ``--starts``
random points each, drawn in the flow's domain at least ``AWAY`` d_min from the truth at t = 0
(``random_starts``), and writes ``search.md``: per flow the runs that reached a straddle of
the truth within the duration (``search_result``), the time to it, the verdicts of the
tracking after a hand-over, scored as any run from the hand-over on, and why the others
reached none. ``--table-only`` writes ``search.md`` from the runs already in ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from robots.drive.msrv1 import MSRV1
from robots.team.settings import TeamSettings
from robots.trackers import RECOMMENDED, resolve
from testbed.flows.saddle import ARENA
from testbed.run.recorder import atomic_file
from testbed.run.world import build_world
from testbed.scoring.verdict import WENT_ON, outcome
from testbed.settings.scenario import load_scenario, toml_literal
from testbed.sim.backends import BACKENDS
from testbed.studies.case_generator import Case, Suite
from testbed.studies.compare import compare_spec, find_suite
from testbed.studies.intervals import mean_cell
from testbed.studies.sweep import run_sweep

__all__ = ["AWAY", "random_starts", "search_result", "search_suite", "main"]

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


def search_result(run: Path, team: TeamSettings) -> dict:
    """What the search of the run directory ``run`` did, judged against the truth: ``reached``
    (it handed over on a straddle of the truth: ``straddle_ok`` at the hand-over), ``found_at``,
    ``after`` (the verdict of the tracking after a hand-over, in a word), and for a run that
    reached none ``why``: "false straddle" (it handed over on none), "left the domain" or
    "time ran out", with ``faster`` the fastest flow the team measured over its last second as
    a multiple of the team's top speed, ``off`` C's distance from the truth at a hand-over in
    d_min and ``candidates`` the sign changes it checked."""
    summary = json.loads((run / "summary.json").read_text())
    search, found = summary["search"], summary["search"]["found_at"]
    with np.load(run / "run.npz") as series:
        t, ok, flow = series["t"], series["straddle_ok"], series["measured_uv"]
        c_error = series["c_error"]
    last = t >= t[-1] - 1.0 if len(t) else np.zeros(0, dtype=bool)
    faster = (float(np.hypot(*flow[last].transpose(2, 0, 1)).max() / team.top_speed)
              if last.any() else float("nan"))
    at = None if found is None else int(np.searchsorted(t, found - 1e-9))
    reached = at is not None and bool(ok[at].all())
    why = None
    if not reached:
        why = "false straddle" if found is not None else \
            "time ran out" if summary["status"] in WENT_ON else \
            "left the domain"
    return {"reached": reached, "found_at": found,
            "after": outcome(summary["verdict"]["held"], summary["status"]) if found is not None
            else None, "why": why, "faster": faster,
            "off": None if at is None else float(np.abs(c_error[at]).max() / team.d_min),
            "candidates": search.get("candidates", 0)}


def _table(suite: Suite, runs: Path, tracker: str) -> str:
    by: dict[str, list[dict]] = {}
    teams: dict[str, TeamSettings] = {}
    missing = 0
    for case in suite.cases:
        flow = case.label.split("@")[0]
        run = runs / tracker / f"{case.label}-seed0"
        if not (run / "summary.json").exists():  # a study still running, or a run that failed
            missing += 1
            continue
        if flow not in teams:
            teams[flow] = load_scenario(case.scenario, list(case.overrides)).strategy.team
        by.setdefault(flow, []).append(search_result(run, teams[flow]))
    lines = ["| flow | straddle reached | time to straddle | verdicts after a hand-over "
             "| no straddle reached: why |", "|---|---|---|---|---|"]
    total = reached_total = 0
    for flow, results in by.items():
        found = [r["found_at"] for r in results if r["reached"]]
        after = Counter(r["after"] for r in results if r["after"] is not None)
        why = []
        for word in ("false straddle", "left the domain", "time ran out"):
            failed = [r for r in results if r["why"] == word]
            if failed:
                if word == "false straddle":
                    off = [r["off"] for r in failed]
                    detail = f"C {min(off):.2g}-{max(off):.2g} d_min off the truth"
                elif word == "left the domain":
                    detail = f"flow up to {max(r['faster'] for r in failed):.2g} x top speed"
                else:
                    detail = f"{sum(r['candidates'] for r in failed)} candidates checked"
                why.append(f"{word} {len(failed)} ({detail})")
        time = mean_cell(found, ".3g") if found else "n/a"
        lines.append(f"| {flow} | {len(found)} of {len(results)} | {time} | "
                     + ", ".join(f"{w} {n}" for w, n in sorted(after.items())) + " | "
                     + ("; ".join(why) or "-") + " |")
        total += len(results)
        reached_total += len(found)
    lines.append(f"| **all** | {reached_total} of {total} "
                 f"({100 * reached_total / max(total, 1):.1f}%) | | | |")
    if missing:
        lines.append(f"\n{missing} of the {len(suite.cases)} runs have no summary (not run).")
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
    parser.add_argument("--table-only", action="store_true",
                        help="write search.md from the runs already in --out")
    args = parser.parse_args(argv)
    suite = find_suite(args.suite)
    if args.cases:
        prefixes = tuple(args.cases.split(","))
        suite = Suite(suite.name, suite.description,
                      tuple(c for c in suite.cases if c.label.startswith(prefixes)))
    searching = search_suite(suite, args.starts)
    tracker = resolve(args.tracker)
    if not args.table_only:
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
