"""``strategy.name = "recommended"``: an alias of the tracker the README recommends, resolved
when the scenario is read, so that runs record the tracker and not the alias."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from robots.trackers import ALIASES, RECOMMENDED, TRACKERS, make_team, resolve
from testbed.errors import UsageError
from testbed.run.rundir import execute
from testbed.settings.scenario import load_scenario
from testbed.studies.compare import SUITES, compare_spec


def test_recommended_is_one_built_in_tracker_and_resolves_to_it():
    assert ALIASES == {"recommended": RECOMMENDED} and RECOMMENDED in TRACKERS
    assert resolve("recommended") == RECOMMENDED and resolve("paper") == "paper"
    assert "recommended" not in TRACKERS  # an alias, never a tracker of its own
    scn = load_scenario("star", ['strategy.name="recommended"'])
    assert scn.strategy.name == RECOMMENDED
    assert scn.strategy.tracker == load_scenario(
        "star", [f"strategy.name={json.dumps(RECOMMENDED)}"]).strategy.tracker
    assert type(make_team("recommended").tracker_settings) is TRACKERS[RECOMMENDED].settings


def test_a_run_records_the_resolved_tracker_and_repeats_from_its_scenario(tmp_path):
    scn = load_scenario("star", ['strategy.name="recommended"', "duration=3.0"])
    summary = execute(scn, tmp_path / "a", figures=False)
    assert summary["strategy"] == RECOMMENDED
    written = tomllib.loads((tmp_path / "a" / "scenario.toml").read_text())
    assert written["strategy"]["name"] == RECOMMENDED
    execute(load_scenario(str(tmp_path / "a" / "scenario.toml")), tmp_path / "b", figures=False)
    direct = load_scenario("star", [f"strategy.name={json.dumps(RECOMMENDED)}", "duration=3.0"])
    execute(direct, tmp_path / "c", figures=False)
    with np.load(tmp_path / "a" / "run.npz") as a, np.load(tmp_path / "b" / "run.npz") as b, \
            np.load(tmp_path / "c" / "run.npz") as c:
        assert all(np.array_equal(a[k], b[k]) and np.array_equal(a[k], c[k]) for k in a.files)


def test_a_comparison_takes_the_alias_and_an_unknown_name_is_refused():
    spec = compare_spec(["recommended"], SUITES["quick"], [0])
    assert all(p.run_name.startswith("recommended/") for p in spec.points)
    with pytest.raises(UsageError, match="'recommended'"):
        load_scenario("star", ['strategy.name="recomended"'])
