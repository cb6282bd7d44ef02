"""Every shipped scenario, and the first point of every block of every shipped sweep, builds
its world, not only parses: the start formation of Assumption 1 (docs/paper-readings.md) with
one pose per robot inside the flow's domain, and a simulator that takes it."""

import tomllib

import numpy as np
import pytest

from testbed.run.runner import run_world
from testbed.run.world import build_world, seed_free_world
from testbed.settings.scenario import load_scenario, shipped_scenarios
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


# --- the seed-free world (testbed.run.world.SeedFreeWorld, docs/design.md "Seeds") -----------

@pytest.mark.parametrize("name", SCENARIOS)
def test_no_shipped_scenarios_flow_truth_or_start_depends_on_its_seed(name):
    """The builders of flows, truths and starts are given no seed: the seed-free world of
    every shipped scenario is the same at two seeds."""
    at = [seed_free_world(load_scenario(name, seed=seed)) for seed in (0, 5)]
    assert at[0].initial_poses.tobytes() == at[1].initial_poses.tobytes()
    assert at[0].start_moves == at[1].start_moves
    assert [line.tobytes() for line in at[0].truth.polylines(0.0)] == \
        [line.tobytes() for line in at[1].truth.polylines(0.0)]
    xy = at[0].initial_poses[None, :, :2]
    assert at[0].flow.velocity(0.0, xy[0]).tobytes() == at[1].flow.velocity(0.0, xy[0]).tobytes()


def test_a_run_on_a_shared_seed_free_world_is_the_fresh_run_bit_for_bit():
    noisy = ["duration=3", "noise.environmental=0.01", "noise.measurement=0.02",
             "localizer.position_sigma=0.01", "radio.drop=0.3"]
    shared = seed_free_world(load_scenario("star", noisy, seed=0))
    for seed in (1, 4):
        scn = load_scenario("star", noisy, seed=seed)
        with build_world(scn) as world:
            want = run_world(world)
        with build_world(scn, shared) as world:
            assert world.truth is shared.truth and world.flow is shared.flow
            got = run_world(world)
        assert got.status == want.status and got.faults == want.faults
        assert got.series.keys() == want.series.keys()
        for key in want.series:
            assert got.series[key].tobytes() == want.series[key].tobytes(), key


def test_a_seed_free_world_of_another_scenario_is_refused():
    shared = seed_free_world(load_scenario("star", ["duration=1"]))
    assert shared.fits(load_scenario("star", ["duration=1"], seed=9))
    with pytest.raises(ValueError, match="differ in more than the seed"):
        build_world(load_scenario("star", ["duration=2"]), shared)
