"""A chain that loses a robot re-forms without it and keeps the straddle; a chain of 9 maps the
star's whole boundary within one lap (docs/trackers.md "A chain that loses a robot")."""

from __future__ import annotations

import numpy as np
import pytest

from robots.team.formation import chain, chain_over, reformed, straddler_side
from robots.team.settings import TeamSettings
from robots.trackers import make_team
from testbed.groundtruth.curves import project
from testbed.run.rundir import execute
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario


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


def _run(tmp_path, overrides):
    scn = load_scenario("star", ['strategy.name="paper"', "strategy.robots=9", *overrides])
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


def test_a_chain_of_9_maps_the_whole_star_within_one_lap(tmp_path):
    summary, *_ = _run(tmp_path, ["duration=100.0"])  # a lap at the arc speed 0.1 m/s
    m = summary["metrics"]
    perimeter = float(np.sum(np.hypot(*np.diff(_star_line(), axis=0).T)))
    assert m["map_length"] >= 0.99 * perimeter
    assert m["map_error_mean_dmin"] < 0.05 and m["map_good_fraction"] == 1.0


def _star_line():
    with build_world(load_scenario("star", ["duration=1.0"])) as world:
        return world.truth.line
