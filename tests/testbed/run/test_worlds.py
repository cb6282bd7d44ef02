"""Every shipped scenario, and the first point of every block of every shipped sweep, builds
its world, not only parses: the start formation of Assumption 1 (docs/paper-readings.md) with
one pose per robot inside the flow's domain, and a simulator that takes it."""

import tomllib

import numpy as np
import pytest

from testbed.settings.scenario import shipped_scenarios
from testbed.studies.sweep_spec import load_spec, shipped_sweeps


def _first_point_of_each_block():
    points = {}
    for sweep in sorted(shipped_sweeps()):
        for point in load_spec(sweep).points:
            points.setdefault(f"{sweep}/{point.block}", point)
    return points


SCENARIOS = sorted(shipped_scenarios())
BLOCKS = _first_point_of_each_block()


def _robots(scenario: str, overrides) -> int:
    """The number of robots the scenario file and the overrides ask for: one team per start
    point (or per three explicit positions), of ``strategy.robots`` robots (3 by default)."""
    path = shipped_scenarios().get(scenario, scenario)
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    swept = {key: tomllib.loads(f"v = {value}")["v"]
             for key, value in (o.split("=", 1) for o in overrides)}
    start = data["start"]
    teams = (len(start["points"]) if start.get("kind", "assumption1") == "assumption1"
             else len(start["positions"]) // 3)
    return teams * swept.get("strategy.robots", data["strategy"].get("robots", 3))


def _check_start(world, robots: int) -> None:
    poses = world.initial_poses
    assert poses.shape == (robots, 3) and np.isfinite(poses).all()
    xy = poses[:, :2]
    assert world.flow.domain.contains(xy).all()
    uv = world.flow.velocity(0.0, xy)
    np.testing.assert_allclose(np.cos(poses[:, 2]), uv[:, 0] / np.hypot(*uv.T), atol=1e-12)
    np.testing.assert_allclose(np.sin(poses[:, 2]), uv[:, 1] / np.hypot(*uv.T), atol=1e-12)
    size = robots // len(world.strategies)
    t0 = np.zeros(1)
    for strategy, team in zip(world.strategies, xy.reshape(-1, size, 2), strict=True):
        # the chain S, C, S, ..., S with its straddlers alternating L, R from the negative side
        assert strategy.roles == tuple("LCRC" * size)[:size]
        distance = world.truth.distance(t0, team[None])[0]
        side = world.truth.side(t0, team[None])[0]
        d_min = world.scenario.strategy.team.d_min
        assert np.all(distance[1::2] < 1e-6 * d_min), distance
        np.testing.assert_allclose(distance[0::2], d_min, rtol=1e-2)
        assert list(side[0::2]) == [{"L": -1, "R": 1}[r] for r in strategy.roles[0::2]], side
    world.simulator.reset(poses, 0.0)
    np.testing.assert_allclose(world.simulator.poses(), poses, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_shipped_scenario_builds_its_world(make_world, name):
    _check_start(make_world(name), _robots(name, ()))


@pytest.mark.parametrize("block", list(BLOCKS))
def test_every_block_of_every_shipped_sweep_builds_its_world(make_world, block):
    point = BLOCKS[block]
    world = make_world(point.scenario, *point.overrides, seed=point.seed)
    _check_start(world, _robots(point.scenario, point.overrides))
