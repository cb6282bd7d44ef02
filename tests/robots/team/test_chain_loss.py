"""A chain that loses a robot re-forms without it and keeps the straddle, and from the loss on the
run scores the re-formed chain; a chain of 9 maps the star's whole boundary within one lap
(docs/trackers.md "A chain that loses a robot")."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robots.estimators.stream_function import drift_time, increment
from robots.team.formation import chain, chain_over, reformed, straddler_side
from robots.team.settings import TeamSettings
from robots.trackers import make_team
from testbed.cli import main
from testbed.groundtruth.polylines import project
from testbed.run.robot_loss import Disabled, scored_triples
from testbed.run.rundir import execute
from testbed.run.world import build_world
from testbed.scoring.metrics import compute_metrics, valid_samples
from testbed.settings.scenario import load_scenario

SETTLE = 2.5
"""Seconds after a loss for the re-formed chain to settle: a tracker that becomes a straddler
starts on the boundary and crosses d_min = 0.3 m at the top speed 0.15 m/s in 2 s."""


def _side(formation, robot):
    return {"L": -1, "R": 1}.get(formation.roles[robot], 0)


@pytest.mark.parametrize("n", [5, 7, 9, 15])
def test_every_re_formed_chain_keeps_every_robots_side(n):
    assert chain_over(tuple(range(n)), n) == chain(n)
    start = chain(n)
    for lost in range(n):
        members, flipped, spare = reformed(tuple(range(n)), False, lost)
        f = chain_over(members, n, flipped)
        assert len(members) == n - 2 and lost not in members and spare not in members
        assert f.roles[lost] == f.roles[spare] == "-"
        for robot in members:  # a straddler that stays one keeps its side
            if f.roles[robot] != "C" and start.roles[robot] != "C":
                assert _side(f, robot) == _side(start, robot) == straddler_side(robot)
        changed = [r for r in members if (f.roles[r] == "C") != (start.roles[r] == "C")]
        if lost in (0, 1, n - 2, n - 1):
            assert changed == []  # an end pair goes: no robot changes role
        else:  # the shorter side of the gap moves one place
            assert len(changed) == min(lost - 1, n - 2 - lost)
        for left, _, right in f.triples:
            assert _side(f, left) == -1 and _side(f, right) == 1
    assert reformed((0, 1, 2), False, 1) is None


def test_the_engine_re_forms_and_holds_the_robots_out_of_the_chain():
    team = make_team("paper", TeamSettings(robots=7))
    assert team.lose(0) and team.chain.roles[:2] == ("-", "-")
    assert not team.lose(0), "a robot already out"
    assert team.formation == chain(7), "the team says what it started as"


def test_the_testbed_scores_the_chain_the_team_re_forms_into():
    """``scored_triples`` works the chain out from the losses alone; the team, told of the same
    losses, re-forms into the same chain (a loss of the spare, already out, changes nothing)."""
    losses = {4: 30.0, 8: 40.0, 0: 50.0}
    disabled = Disabled(make_team("paper", TeamSettings(robots=9)), losses)
    t = np.array([0.0, 29.9, 30.0, 45.0, 50.0, 60.0])
    slots = scored_triples([make_team("paper", TeamSettings(robots=9)), disabled],
                           [slice(0, 9), slice(9, 18)], t)
    assert slots.shape == (6, 8, 3)
    assert (slots[:, :4] == np.array(chain(9).triples)).all(), "a team without a loss"
    rows = slots[:, 4:] - 9
    team = make_team("paper", TeamSettings(robots=9))
    for k, now in enumerate(t):
        for robot, at in losses.items():
            if at <= now:
                team.lose(robot)
        triples = np.array(team.chain.triples)
        np.testing.assert_array_equal(rows[k, :len(triples)], triples)
        assert (slots[k, 4 + len(triples):] == -1).all()
    assert len(team.chain.triples) == 2 and (slots[-1, 6:] == -1).all()


def test_the_flux_carried_along_a_straddler_grows_with_its_drift_time_not_its_duration():
    """u = (U, a y), divergence a, the streamline y = 0 its boundary: the flux from the boundary
    to (x, h) is -U h whatever x. A robot carried along y = h at half the flow's speed keeps it
    when the flux is grown by a times the step's drift time (the hand-over's ``_carry``), not
    when it is grown by a times the step's duration (C's own odometry, for a drifting C)."""
    big_u, a, h = 0.1, 0.02, 0.3

    def u(p):
        return np.array([big_u, a * p[1]])

    drift = duration = -big_u * h
    for x0, x1 in zip(np.linspace(0, 1, 101)[:-1], np.linspace(0, 1, 101)[1:], strict=True):
        p0, p1 = np.array([x0, h]), np.array([x1, h])
        step = increment(p0, u(p0), p1, u(p1))
        drift = drift * (1 + a * drift_time(p0, u(p0), p1, u(p1))) + step
        duration = duration * (1 + a * 0.2) + step  # 0.01 m per 0.2 s
    assert drift == pytest.approx(-big_u * h, rel=1e-3)
    assert abs(duration + big_u * h) > 0.2 * big_u * h
    assert drift_time(np.zeros(2), np.zeros(2), np.ones(2), np.zeros(2)) is None


def _run(tmp_path, overrides, tracker="paper"):
    scn = load_scenario("star", [f'strategy.name="{tracker}"', "strategy.robots=9", *overrides])
    summary = execute(scn, tmp_path / "run", figures=False)
    with np.load(tmp_path / "run" / "run.npz") as data, build_world(scn) as world:
        t, xy, mode = data["t"], data["true_xy"], data["mode"]
        side = np.sign(world.truth.curve.gamma(xy))
        line = world.truth.line
    return summary, t, xy, mode, side, line


def test_a_chain_of_9_that_loses_its_end_straddler_keeps_the_straddle(tmp_path):
    summary, t, xy, mode, side, line = _run(tmp_path, ["start.disable=[[0, 30.0]]"])
    assert summary["status"] == "completed"
    members, flipped, spare = reformed(tuple(range(9)), False, 0)
    f = chain_over(members, 9, flipped)
    after = t >= 30.0
    assert (mode[after][:, [0, spare]] == 3).all()  # the dead robot and the spare hold
    triples = np.array(f.triples)
    straddles = side[:, triples[:, 0]] * side[:, triples[:, 2]] < 0
    assert straddles[after].all()
    error = np.array([project(line, xy[k, list(f.trackers)]).distance for k in range(len(t))])
    assert error[after].max() < 0.05 * 0.3
    assert np.linalg.norm(xy[-1, 0] - xy[int(np.argmax(after)), 0]) > 0.5, "the dead one drifts"


def test_a_dead_robot_that_drifts_out_of_the_domain_ends_nothing(tmp_path):
    """Robot 6, lost at 30 s, drifts with the current and leaves the arena at 98.2 s: it is out
    of the chain already, so that is one left_domain fault and the run goes on to its end,
    scored on every period (a live robot that leaves still ends the run: the test below)."""
    summary, t, xy, mode, side, line = _run(tmp_path, ["start.disable=[[6, 30.0]]"],
                                            "recommended")
    assert summary["status"] == "completed" and len(t) == 1200
    assert [(f["robot"], f["kind"]) for f in summary["faults"]] == [(6, "left_domain")]
    assert summary["faults"][0]["t"] == pytest.approx(98.2)
    assert (xy[(t > 99.0) & (t < 119.0), 6, 0] > 4.8).all()  # out of the arena 20 s
    assert summary["metrics"]["valid_fraction"] == 1.0


@pytest.mark.parametrize("lost", [4, 2, 0])
def test_the_recommended_tracker_closes_the_gap_and_the_run_scores_the_re_formed_chain(
        tmp_path, lost):
    """Robot 4 (a shared straddler: straddler 6 becomes a tracker), 2 (tracker 1 becomes a
    straddler) or the end straddler S_0 lost at t = 30 s: the re-formed chain straddles in every
    period after settling, its trackers, the new one included, within 0.1 d_min on average, and
    the run's error series are the re-formed chain's."""
    summary, t, xy, mode, side, line = _run(tmp_path, [f"start.disable=[[{lost}, 30.0]]"],
                                            "recommended")
    assert summary["status"] == "completed"
    with np.load(tmp_path / "run" / "run.npz") as data:
        c_error, straddle_ok = data["c_error"], data["straddle_ok"][:, 0]
    members, flipped, _ = reformed(tuple(range(9)), False, lost)
    f = chain_over(members, 9, flipped)
    after, settled = t >= 30.0, t >= 30.0 + SETTLE
    assert np.isnan(c_error[after, 3]).all() and not np.isnan(c_error[~after]).any()
    error = np.array([project(line, xy[k, list(f.trackers)]).distance for k in range(len(t))])
    np.testing.assert_allclose(c_error[after, :3], error[after], atol=1e-9)
    triples = np.array(f.triples)
    held = (side[:, triples[:, 0]] * side[:, triples[:, 2]] < 0).all(axis=1)
    np.testing.assert_array_equal(straddle_ok[after], held[after])
    assert straddle_ok[settled].all()
    new = [j for j, c in enumerate(f.trackers) if chain(9).roles[c] != "C"]
    assert len(new) == (lost == 4)
    assert error[settled].mean(axis=0).max() < 0.1 * 0.3
    assert all(error[settled, j].mean() < 0.1 * 0.3 for j in new)


def test_a_diverged_chain_is_not_scored_as_holding_the_straddle(tmp_path, capsys):
    """The paper tracker does not close a gap in the middle: its new tracker follows its own
    streamline and the chain's tail is pushed out of the domain at 64 s. Scored by the triples it
    started with (the dead robot's among them) the run held the straddle 100%; scored by the
    re-formed chain it did not (the new straddlers still on the boundary at the loss), its C
    error shows the new tracker off the boundary, and the command says how much of the run ran."""
    out = tmp_path / "run"
    overrides = ["strategy.robots=9", "start.disable=[[4, 30.0]]", "strategy.name=paper"]
    assert main(["run", "star", *[a for o in overrides for a in ("--set", o)], "--quiet",
                 "--no-report", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    m = summary["metrics"]
    assert summary["status"] == "diverged" and m["valid_fraction"] < 0.6
    assert m["straddle_fraction"] < 1.0 and m["first_straddle_loss_t"] == 30.0
    assert m["c_error_max_dmin"] > 0.5
    assert f"of the {100 * m['valid_fraction']:.1f}% of the planned periods it ran" in \
        capsys.readouterr().out
    with np.load(out / "run.npz") as data, build_world(load_scenario("star", overrides)) as world:
        series = {key: data[key] for key in data.files}
        valid = valid_samples(series, world.flow.domain)
        started = compute_metrics({k: v[valid] for k, v in series.items()}, world.truth,
                                  world.scenario.strategy.team.d_min, world.triples)
    assert started["straddle_fraction"] == 1.0 and started["first_straddle_loss_t"] is None


def test_a_chain_of_9_maps_the_whole_star_within_one_lap(tmp_path):
    summary, *_ = _run(tmp_path, ["duration=100.0"])  # a lap at the arc speed 0.1 m/s
    m = summary["metrics"]
    perimeter = float(np.sum(np.hypot(*np.diff(_star_line(), axis=0).T)))
    assert m["map_length"] >= 0.99 * perimeter
    assert m["map_error_mean_dmin"] < 0.05 and m["map_good_fraction"] == 1.0


def _star_line():
    with build_world(load_scenario("star", ["duration=1.0"])) as world:
        return world.truth.line
