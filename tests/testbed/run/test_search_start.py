"""A team that starts without knowing where the structure is (start.kind = "search",
robots/team/search.py, docs/trackers.md "A search start"): it finds the boundary with its own
probes and motion, forms the straddle and hands over, and a run that finds nothing says so."""

from __future__ import annotations

import numpy as np

from robots.team.contract import TeamObservation
from robots.team.search import SearchingTeam
from robots.team.settings import TeamSettings
from robots.trackers import make_team
from testbed.run.rundir import execute
from testbed.settings.scenario import load_scenario
from testbed.studies.case_generator import Case, Suite
from testbed.studies.search_study import AWAY, random_starts, search_result, search_suite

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
    assert summary["search"] == {"found_at": None, "gave_up": True, "candidates": 0,
                                 "reason": "no sign change of the normal flow met"}
    assert summary["verdict"]["label"] == \
        "no structure found (gave up: no sign change of the normal flow met)"
    assert not summary["verdict"]["held"] and summary["metrics"]["straddle_fraction"] is None


def test_in_the_clean_star_flow_a_known_start_reaches_a_straddle_of_the_truth(tmp_path):
    scn = load_scenario("star", ['start.kind="search"', "start.at=[3.2, 2.7]",
                                 "start.points=[[4.05, 2.7]]", "duration=30.0"])
    summary = execute(scn, tmp_path / "run", figures=False)
    found = summary["search"]["found_at"]
    assert found is not None and found < 15.0, "0.85 m inside the boundary at x = 4.05"
    with np.load(tmp_path / "run" / "run.npz") as run:
        t, ok = run["t"], run["straddle_ok"]
    assert ok[t >= found].all(), "a straddle of the truth from the hand-over to the end"
    assert summary["verdict"]["held"]
    result = search_result(tmp_path / "run", scn.strategy.team)
    assert result["reached"] and result["why"] is None and result["after"] == "held"


def test_in_a_flow_with_no_repelling_boundary_the_team_says_so_and_stays_in_its_tank(tmp_path):
    # a = 0: the circle is a streamline the flow goes round, not a boundary that repels
    scn = load_scenario("star", ['start.kind="search"', "start.at=[3.5, 3.0]",
                                 "start.points=[[3.9, 2.7]]", "duration=30.0", "flow.a=0.0",
                                 "flow.amplitude=0.0"])
    summary = execute(scn, tmp_path / "run", figures=False)
    assert summary["search"]["found_at"] is None and summary["status"] == "completed"
    assert summary["verdict"]["label"] == \
        f"no structure found (completed, searching: {summary['search']['reason']})"
    candidates = summary["search"]["candidates"]
    assert candidates >= 1 and summary["search"]["reason"].startswith(
        f"{candidates} candidates, none verified ("), "a sign change met, and refused"
    with np.load(tmp_path / "run" / "run.npz") as run:
        x = run["true_xy"]
    assert x.min() >= 0.5 * 0.3 and x[..., 0].max() <= 4.8 - 0.15 and x[..., 1].max() <= 5.4 - 0.15


def test_in_still_water_the_team_sweeps_its_tank_without_leaving_it():
    team = SearchingTeam(lambda: make_team("paper", TeamSettings(), None), 200.0,
                         (0.0, 4.8, 0.0, 5.4))
    x = np.array([[1.7, 2.0], [2.0, 2.0], [2.3, 2.0]])
    visited = []
    for k in range(2000):
        obs = TeamObservation(0.1 * k, x.copy(), np.zeros((3, 2)), np.full(3, 0.1 * k))
        x = x + 0.1 * team.step(obs).velocity
        visited.append(x[1].copy())
    visited = np.array(visited)
    low, high = np.array([0.6, 0.6]), np.array([4.2, 4.8])  # C keeps 2 d_min from the walls
    assert ((visited >= low - 0.05) & (visited <= high + 0.05)).all()
    assert np.ptp(visited[:, 0]) > 3.0 and np.ptp(visited[:, 1]) > 3.0, "legs both ways"
    assert team.found_at is None and team.reason == "no sign change of the normal flow met"


def test_the_study_draws_its_starts_away_from_the_truth_and_repeats_them():
    case = Case("saddle0", "saddle", ("flow.rate=0.15", "start.points=[[2.4, 1.4]]"))
    points = random_starts(case, 5, 0)
    assert points == random_starts(case, 5, 0) and points != random_starts(case, 5, 1)
    assert all(abs(x - 2.4) >= AWAY * 0.3 for x, _ in points), "the manifold is x = 2.4"
    suite = search_suite(Suite("s", "one case", (case,)), 2)
    assert [c.label for c in suite.cases] == ["saddle0@s0", "saddle0@s1"]
    assert suite.cases[0].overrides[-2:] == ('start.kind="search"',
                                             f"start.at={list(points[0])}")
