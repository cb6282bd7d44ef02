"""The trackers in whole runs: the claims of docs/trackers.md as properties, and their
settings from a scenario's [strategy] table."""

from __future__ import annotations

import numpy as np
import pytest

from robots.trackers import TRACKERS
from robots.trackers.hybrid import HybridSettings, HybridTracker
from testbed.errors import UsageError
from testbed.run.rundir import execute
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario

NEW = ("drifter", "normal", "affine", "local-pim", "hybrid")


# --- settings from the scenario -----------------------------------------------------------


def test_every_tracker_builds_from_a_shipped_scenario_with_its_team_defaults():
    """double-gyre's [strategy] sets the paper tracker's lookahead and the team's fields; a
    model tracker takes the team's fields, its own team defaults and its default settings."""
    paper = build_world(load_scenario("double-gyre")).strategies[0]
    assert paper.settings.return_margin == 0.0 and paper.settings.history == 1
    assert paper.tracker_settings.lookahead == 2.0
    for name in NEW:
        world = build_world(load_scenario("double-gyre", [f"strategy.name={name}"]))
        strategy = world.strategies[0]
        assert strategy.settings.d_min == 2.0 and strategy.settings.gain == 5.0
        assert strategy.settings.history_period == 0.01
        assert strategy.settings.return_margin == 0.8 and strategy.settings.history == 8
        assert strategy.tracker_settings == TRACKERS[name].settings()


@pytest.mark.parametrize(("sets", "message"), [
    (["strategy.name=hybrid", "strategy.restore_above=0.0"],
     r"key 'strategy.restore_above' must be greater than 0"),
    (["strategy.name=drifter", "strategy.return_margin=1.5"],
     r"key 'strategy.return_margin' must be less than or equal to 1"),
    (["strategy.dmin=0.3"], r"key 'strategy.dmin' is not a setting of tracker 'paper'.*"
                            r"did you mean 'strategy.d_min'"),
    (["strategy.d_max=0.2"], r"key 'strategy.d_max' must be greater than d_min \(0.3\)"),
    (["strategy.robots=4"], r"key 'strategy.robots' must be odd"),
    (["strategy.name=chain"], r"key 'strategy.name' must be one of 'paper', .* \(got 'chain'\)"),
])
def test_a_bad_strategy_setting_names_its_key(sets, message):
    with pytest.raises(UsageError, match=message):
        build_world(load_scenario("star", sets))


def test_a_setting_of_the_chosen_tracker_reaches_it_and_another_trackers_is_left_out():
    world = build_world(load_scenario("star", ["strategy.name=drifter",
                                               "strategy.rate_memory=120.0"]))
    settings = world.strategies[0].tracker_settings
    assert settings.rate_memory == 120.0 and not hasattr(settings, "lookahead")
    assert world.strategies[0].tracker_for[1].settings.rate_memory == 120.0


# --- whole runs: the claims as properties -------------------------------------------------


def _metrics(tmp_path, name, strategy, *overrides, seed=None):
    scn = load_scenario(name, [f"strategy.name={strategy}", *overrides], seed)
    return execute(scn, tmp_path / f"{name}-{strategy}-{seed}", figures=False)


def test_the_drifter_follows_a_weak_boundary_exactly_without_noise(tmp_path):
    summary = _metrics(tmp_path, "star", "drifter", "duration=60.0")
    m = summary["metrics"]
    assert summary["status"] == "completed" and m["straddle_fraction"] == 1.0
    assert m["c_error_max"] < 1e-4


def test_hybrid_keeps_the_straddle_where_the_literal_tracker_loses_it(tmp_path):
    """star-strong: the literal tracker leaves the curve at 38 s; the hybrid holds,
    within the gradient-normal estimate's bias (a few cm; docs/trackers.md "normal")."""
    paper = _metrics(tmp_path, "star-strong", "paper", "duration=60.0")["metrics"]
    hybrid = _metrics(tmp_path, "star-strong", "hybrid", "duration=60.0")["metrics"]
    assert paper["straddle_fraction"] < 1.0
    assert hybrid["straddle_fraction"] == 1.0
    assert hybrid["c_error_mean_dmin"] < 0.25 and hybrid["c_error_max"] < 0.3


def test_hybrid_holds_the_noisy_saddle_near_its_stagnation_point(tmp_path):
    noise = ["noise.environmental=0.005", "noise.measurement=0.005"]
    for seed in (0, 1):
        m = _metrics(tmp_path, "saddle", "hybrid", *noise, seed=seed)["metrics"]
        assert m["straddle_fraction"] == 1.0 and m["c_error_mean_dmin"] < 0.1


def test_hybrid_drifts_where_the_repulsion_is_weak_and_restores_where_it_is_strong():
    modes = {}
    for name in ("star", "star-strong"):
        world = build_world(load_scenario(name, ["strategy.name=hybrid", "duration=20.0"]))
        run_world(world)
        tracker = world.strategies[0].tracker_for[1]
        assert isinstance(tracker, HybridTracker) and isinstance(tracker.settings, HybridSettings)
        modes[name] = tracker.restoring
    assert modes == {"star": False, "star-strong": True}


def test_runs_of_every_new_strategy_repeat_bit_for_bit_per_seed():
    noise = ["noise.environmental=0.005", "noise.measurement=0.005", "duration=10.0"]

    def track(name, seed):
        scn = load_scenario("star-strong", [f"strategy.name={name}", *noise], seed=seed)
        return run_world(build_world(scn)).series["true_xy"]

    for name in NEW:
        assert np.array_equal(track(name, 3), track(name, 3)), name
    assert not np.array_equal(track("hybrid", 3), track("hybrid", 4))
