"""The tracker registry (robots/trackers/__init__.py): every tracker in chains of any odd N,
and a tracker from another package found through its entry point."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from robots.team import Mode, TeamObservation, TeamSettings
from robots.team.formation import straddler_side
from robots.trackers import (
    ENTRY_POINTS,
    TRACKERS,
    available_trackers,
    make_team,
    registered_plugins,
)


def _chain_observation(robots: int) -> TeamObservation:
    """A chain laid along y = 0, trackers on it 0.5 apart, straddlers 0.3 off on their sides,
    in the affine flow u = (0.1 + 0.02 y, 0.05 y - 0.01 x), nowhere uniform."""
    i = np.arange(robots)
    x = np.column_stack([0.25 * i, [0.0 if k % 2 else 0.3 * straddler_side(k) for k in i]])
    flow = np.column_stack([0.1 + 0.02 * x[:, 1], 0.05 * x[:, 1] - 0.01 * x[:, 0]])
    return TeamObservation(0.0, x, flow, np.zeros(robots))


@pytest.mark.parametrize("robots", [3, 5, 7])
@pytest.mark.parametrize("name", sorted(TRACKERS))
def test_every_tracker_runs_a_step_in_a_chain_of_any_odd_size(name, robots):
    spec = TRACKERS[name]
    team = TeamSettings(**{**spec.team_defaults, "robots": robots})
    strategy = make_team(name, team)
    obs = _chain_observation(robots)
    cmd = strategy.step(obs)
    for value in (cmd.speed, cmd.heading, cmd.mode, cmd.saturated):
        assert value.shape == (robots,)
    assert strategy.size == robots and len(strategy.roles) == robots
    assert [strategy.roles[i] for i in strategy.trackers] == ["C"] * (robots // 2)
    assert (cmd.mode[list(strategy.trackers)] == Mode.TRACKER).all()
    assert np.isin(cmd.mode[list(strategy.straddlers)], [Mode.PASSIVE, Mode.ACTIVE]).all()
    assert np.isfinite(cmd.speed).all() and (cmd.speed <= team.top_speed).all()
    assert np.array_equal(cmd.saturated, cmd.speed == team.top_speed)
    # the low-pass estimate starts at the middle tracker's first sample (P7)
    assert np.array_equal(strategy.estimate, obs.position[strategy.estimator])
    assert len(strategy.tracker_for) == robots // 2


def test_make_team_names_what_it_refuses():
    with pytest.raises(ValueError, match="unknown tracker 'chain'; allowed: paper, drifter"):
        make_team("chain")
    with pytest.raises(ValueError, match="robots must be odd"):
        make_team("paper", TeamSettings(robots=6))
    with pytest.raises(TypeError, match="tracker 'paper' takes PaperSettings"):
        make_team("paper", tracker_settings=TRACKERS["drifter"].settings())
    assert make_team("hybrid").settings == TeamSettings(return_margin=0.8, history=8)


@pytest.fixture(autouse=True)
def _read_entry_points_afresh():
    """The registry reads the entry points once per process: again for each test here."""
    registered_plugins.cache_clear()
    yield
    registered_plugins.cache_clear()


def _plugin(tmp_path, monkeypatch, module: str, name: str) -> None:
    """A package installed beside this one (a dist-info on sys.path) whose module ``module``
    defines a tracker and registers it as ``name``: one module and one entry point line."""
    (tmp_path / f"{module}.py").write_text(textwrap.dedent('''
        from dataclasses import dataclass, field

        from robots.team.tracker import Tracker, TrackerCommand, TrackerSpec


        @dataclass(frozen=True)
        class StillSettings:
            """hold: the fraction of the current C cancels; in [0, 1]."""

            hold: float = field(default=1.0, metadata={"ge": 0, "le": 1})


        class Still(Tracker):
            """C cancels its measured current: it holds station."""

            def __init__(self, settings, team):
                self.settings = settings

            def command(self, view):
                return TrackerCommand(-self.settings.hold * view.flow[1],
                                      view.position[1].copy(), view.flow_normal)


        SPEC = TrackerSpec(StillSettings, Still, "C holds station")
    '''))
    info = tmp_path / f"{module}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {module}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINTS}]\n{name} = {module}:SPEC\n")
    monkeypatch.syspath_prepend(str(tmp_path))


def test_a_tracker_registered_by_an_entry_point_is_found_and_runs_in_a_chain(tmp_path,
                                                                              monkeypatch):
    _plugin(tmp_path, monkeypatch, "still_tracker", "still")
    trackers = available_trackers()
    assert list(trackers)[:len(TRACKERS)] == list(TRACKERS) and "still" in trackers
    assert "still" not in TRACKERS
    strategy = make_team("still", TeamSettings(robots=5))
    obs = _chain_observation(5)
    cmd = strategy.step(obs)
    # C cancels the current: through-water velocity -u_C, its speed |u_C|
    np.testing.assert_allclose(cmd.speed[[1, 3]], np.hypot(*obs.flow[[1, 3]].T), rtol=1e-15)
    assert strategy.tracker_settings.hold == 1.0


def test_a_plugin_that_takes_a_registered_name_is_an_error(tmp_path, monkeypatch):
    _plugin(tmp_path, monkeypatch, "clashing_tracker", "paper")
    with pytest.raises(ValueError, match="tracker 'paper' of entry point 'clashing_tracker:SPEC'"
                                         " clashes"):
        available_trackers()
