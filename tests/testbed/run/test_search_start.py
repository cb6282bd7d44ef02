"""A team that starts without knowing where the structure is (start.kind = "search",
robots/team/search.py, docs/trackers.md "A search start"): it finds the boundary with its own
probes and motion, forms the straddle and hands over, and a run that finds nothing says so."""

from __future__ import annotations

import numpy as np

from testbed.run.rundir import execute
from testbed.settings.scenario import load_scenario
from testbed.studies.case_generator import Case, Suite
from testbed.studies.search_study import AWAY, random_starts, search_suite

SEARCH = ['start.kind="search"', "start.at=[3.4, 2.0]", "start.points=[[2.4, 3.4]]"]


def test_on_the_linear_saddle_the_team_finds_the_manifold_and_holds_it_from_there(tmp_path):
    scn = load_scenario("saddle", [*SEARCH, "duration=20.0", 'strategy.name="hybrid"'])
    summary = execute(scn, tmp_path / "run", figures=False)
    found = summary["search"]["found_at"]
    assert found is not None and 0.0 < found < 15.0
    with np.load(tmp_path / "run" / "run.npz") as run:
        t, x = run["t"], run["true_xy"]
    start = np.flatnonzero(t >= found)[0]
    assert abs(x[0, 1, 0] - 2.4) >= 0.6, "it started 1 m off the manifold x = 2.4"
    assert np.all((x[start:, 0, 0] - 2.4) * (x[start:, 2, 0] - 2.4) < 0), "a straddle from then"
    assert summary["verdict"]["held"], "scored from the hand-over on, as any run"
    assert summary["metrics"]["valid_fraction"] < 1.0


def test_a_team_that_finds_nothing_says_so(tmp_path):
    scn = load_scenario("saddle", [*SEARCH, "duration=3.0", "start.give_up=1.0"])
    summary = execute(scn, tmp_path / "run", figures=False)
    assert summary["search"] == {"found_at": None, "gave_up": True}
    assert summary["verdict"]["label"] == "no structure found (gave up)"
    assert not summary["verdict"]["held"] and summary["metrics"]["straddle_fraction"] is None


def test_the_study_draws_its_starts_away_from_the_truth_and_repeats_them():
    case = Case("saddle0", "saddle", ("flow.rate=0.15", "start.points=[[2.4, 1.4]]"))
    points = random_starts(case, 5, 0)
    assert points == random_starts(case, 5, 0) and points != random_starts(case, 5, 1)
    assert all(abs(x - 2.4) >= AWAY * 0.3 for x, _ in points), "the manifold is x = 2.4"
    suite = search_suite(Suite("s", "one case", (case,)), 2)
    assert [c.label for c in suite.cases] == ["saddle0@s0", "saddle0@s1"]
    assert suite.cases[0].overrides[-2:] == ('start.kind="search"',
                                             f"start.at={list(points[0])}")
