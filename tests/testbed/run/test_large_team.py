"""Chains of N robots in the world: their start (testbed.run.start), the rows the world
gives their teams, their map metrics, a radio, and their run directories."""

import json

import numpy as np
import pytest

from robots.team import Mode
from robots.team.decentralized import DecentralizedTeam
from robots.trackers import make_team
from testbed.cli import main
from testbed.run.rundir import summarize
from testbed.run.runner import run_world
from testbed.run.start import chain_arcs
from testbed.run.world import build_world
from testbed.scoring.map_metrics import MAP_BIN, map_metrics
from testbed.sensors.radio import RadioChannel, RadioSpec
from testbed.settings.scenario import load_scenario


def _chain(robots, *extra):
    return build_world(load_scenario("star", [f"strategy.robots={robots}", *extra]))


def test_an_even_team_from_the_command_line_exits_2_naming_the_key(capsys, tmp_path):
    assert main(["run", "star", "--set", "strategy.robots=6",
                 "--out", str(tmp_path / "x")]) == 2
    assert "key 'strategy.robots' must be odd" in capsys.readouterr().err


def test_the_world_gives_every_team_its_rows_roles_and_triples():
    world = build_world(load_scenario("arena-teams"))
    assert world.teams == [slice(0, 3), slice(3, 6), slice(6, 9)]
    assert world.roles == ("L", "C", "R") * 3
    assert world.triples.tolist() == [[0, 1, 2], [3, 4, 5], [6, 7, 8]]
    assert world.trackers.tolist() == [[1], [4], [7]]
    world = build_world(load_scenario("arena-teams", ["strategy.robots=5", "start.spacing=0.6"]))
    assert world.teams == [slice(0, 5), slice(5, 10), slice(10, 15)]
    assert world.triples.tolist()[:2] == [[0, 1, 2], [4, 3, 2]]
    assert world.triples.tolist()[2:4] == [[5, 6, 7], [9, 8, 7]]
    assert world.trackers.tolist() == [[1, 3], [6, 8], [11, 13]]
    assert world.roles[5:10] == ("L", "C", "R", "C", "L")


def test_chain_arcs_alternate_as_documented():
    arcs = chain_arcs(10.0, 7, 1.0)
    np.testing.assert_allclose(arcs, [9.0, 9.0, 9.5, 10.0, 10.5, 11.0, 11.0])


def test_a_team_of_three_starts_by_assumption_1_at_the_start_point():
    """C at the truth's anchor of the start point itself, L and R at d_min along its normal:
    the paper's start, whatever start.spacing says."""
    scn = load_scenario("star", ["start.spacing=0.37"])
    world = build_world(scn)
    c, normal = world.truth.anchor(np.asarray(scn.start.points[0]))
    assert np.array_equal(world.initial_poses[:, :2], [c - 0.3 * normal, c, c + 0.3 * normal])


def test_the_start_puts_trackers_on_the_boundary_spacing_apart_and_straddlers_across():
    world = _chain(7, "start.spacing=0.8")
    truth, xy = world.truth, world.initial_poses[None, :, :2]
    t = np.zeros(1)
    distance, side = truth.distance(t, xy)[0], truth.side(t, xy)[0]
    assert distance[1::2].max() < 1e-6
    np.testing.assert_allclose(distance[0::2], 0.3, atol=1e-3)
    assert side[0::2].tolist() == [-1, 1, -1, 1]
    arcs = truth.arc_position(t, xy)[0]  # the start straddles the star's arc origin
    np.testing.assert_allclose(np.diff(arcs[1::2]) % truth.period, 0.8, atol=1e-3)


def test_a_chain_straddles_with_every_triple_and_maps_a_longer_arc():
    """Weak star: each triple holds its straddle like the paper's (Theorem 1's regime), and
    k trackers spaced s apart map (k - 1) s more of the boundary than one tracker."""
    results = {}
    for robots in (3, 7):
        world = _chain(robots, "duration=40")
        record = run_world(world)
        assert record.status == "completed"
        results[robots] = summarize(world, record)["metrics"]
        modes = record.series["mode"]
        assert (modes[:, 1::2] == Mode.TRACKER).all()
        assert np.isin(modes[:, 0::2], [Mode.PASSIVE, Mode.ACTIVE]).all()
    three, seven = results[3], results[7]
    assert three["straddle_fraction"] == seven["straddle_fraction"] == 1.0
    assert seven["map_span_mean"] == pytest.approx(2.0, rel=0.05)
    assert three["map_span_mean"] == 0.0
    gained = seven["map_length"] - three["map_length"]
    assert gained == pytest.approx(2.0, abs=4 * MAP_BIN * 0.3)
    assert seven["map_error_mean_dmin"] < 0.05


def test_map_metrics_of_points_laid_on_the_boundary_are_exact():
    """Trackers placed on the truth's own polyline: the mapped length is the arc they
    cover (to a bin), their error zero; moved 2 d_min off, they map nothing."""
    world = _chain(5)
    line = world.truth.polylines(0.0)[0]
    lengths = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
    t = np.linspace(0.0, 10.0, 101)
    arcs = np.stack([0.5 + 0.2 * t, 2.5 + 0.2 * t], axis=1)  # (T, 2) two trackers, 2 m apart
    xy = np.zeros((len(t), 5, 2))
    for j, tracker in enumerate((1, 3)):
        xy[:, tracker] = np.column_stack([np.interp(arcs[:, j], lengths, line[:, 0]),
                                          np.interp(arcs[:, j], lengths, line[:, 1])])
    m = map_metrics({"t": t, "measured_xy": xy}, world.truth, 0.3, world.trackers)
    width = MAP_BIN * 0.3
    assert m["map_length"] == pytest.approx(2 * 2.0, abs=2 * width)
    assert m["map_rate"] == pytest.approx(m["map_length"] / 10.0)
    assert m["map_error_mean"] < 1e-9 and m["map_good_fraction"] == 1.0
    assert m["map_span_mean"] == pytest.approx(2.0, abs=1e-6)
    centre = np.array([2.4, 2.7])
    off = centre + (xy - centre) * 1.4  # pushed radially 0.6 m or more off the star
    m_off = map_metrics({"t": t, "measured_xy": off}, world.truth, 0.3, world.trackers)
    assert m_off["map_length"] == 0.0 and m_off["map_good_fraction"] == 0.0


def test_a_chain_behind_a_radio_runs_and_its_perfect_radio_changes_nothing():
    plain = _chain(5, "duration=10")
    linked = _chain(5, "duration=10", "radio.latency=0.3")
    assert isinstance(linked.strategies[0], DecentralizedTeam) and linked.radios[0] is not None
    record = run_world(linked)
    metrics = summarize(linked, record)["metrics"]
    assert metrics["radio_teammate_age_max"] == pytest.approx(0.3)
    assert metrics["straddle_fraction"] == 1.0
    perfect = _chain(5, "duration=10")
    plain_team = plain.strategies[0]
    copies = DecentralizedTeam(lambda: make_team("paper", plain_team.settings,
                                                 plain_team.tracker_settings))
    perfect.strategies = [copies]
    perfect.radios = [RadioChannel(RadioSpec(), copies.size, np.random.default_rng(0))]
    assert perfect.strategies[0].roles == plain_team.roles
    a, b = run_world(plain).series, run_world(perfect).series
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


def test_a_chain_run_directory_names_its_roles(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "star", "--set", "strategy.robots=5", "--set", "duration=2",
                 "--out", str(out), "--quiet"]) == 0
    run = np.load(out / "run.npz")
    assert run["true_xy"].shape == (20, 5, 2) and run["estimate_xy"].shape == (20, 1, 2)
    rows = (out / "run.csv").read_text().splitlines()
    assert len(rows) == 1 + 20 * 5
    assert [r.split(",")[3] for r in rows[1:6]] == ["L", "C", "R", "C", "L"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["team"] == {"size": 5, "roles": ["L", "C", "R", "C", "L"]}
    assert summary["metrics"]["map_span_mean"] > 0.0
    again = tmp_path / "again"
    assert main(["run", str(out / "scenario.toml"), "--out", str(again), "--quiet"]) == 0
    for key in run.files:
        np.testing.assert_array_equal(run[key], np.load(again / "run.npz")[key])
