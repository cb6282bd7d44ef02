"""The spaces of the learning environments (testbed.envs.spaces, docs/envs.md "Spaces"): finite
bounds that hold what the shipped scenarios observe, normalised actions, flat observations,
the registered max_episode_steps."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import FlattenObservation
from pettingzoo.test import parallel_api_test

import testbed.envs
from testbed.envs.episode import Episode
from testbed.run.runner import control_periods
from testbed.settings.scenario import build_flow, load_scenario, shipped_scenarios
from tests.golden import TRAJECTORIES

SHORT = ["duration=1.0"]


def _no_warnings(env) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    return [str(w.message) for w in caught]


def test_every_shipped_scenarios_recorded_run_lies_inside_its_observation_bounds():
    with np.load(TRAJECTORIES) as record:
        recorded = {key: record[key] for key in record.files}
    assert {key.split("/")[0] for key in recorded} == set(shipped_scenarios())
    for name in shipped_scenarios():
        episode = Episode(name)
        bounds, space = episode.bounds, episode.space
        assert all(np.isfinite(box.low).all() and np.isfinite(box.high).all()
                   for box in space.values()), name
        t, xy = recorded[f"{name}/t"], recorded[f"{name}/true_xy"]
        xmin, xmax, ymin, ymax = bounds.xy
        inside = ((xy[..., 0] >= xmin) & (xy[..., 0] <= xmax) & (xy[..., 1] >= ymin)
                  & (xy[..., 1] <= ymax))
        assert inside.all(), name
        uv = build_flow(episode.scenario).velocity(t[:, None], xy)
        beyond = (np.abs(uv) > bounds.speed).any(axis=-1)
        if name != "star-strong":
            assert not beyond.any(), name
            continue
        # the star's flow is singular at its centre (|u| ~ 1/r): star-strong's team, after it
        # lost the boundary (t = 38.3), sits within 0.09 of the centre from t = 72 on, where no
        # finite bound holds: 11 of its 360 recorded positions see a flow beyond the bound
        centre = np.array([episode.scenario.flow.params.cx, episode.scenario.flow.params.cy])
        assert np.count_nonzero(beyond) == 11
        assert np.linalg.norm(xy[beyond] - centre, axis=-1).max() < 0.09
        assert t[np.nonzero(beyond)[0]].min() == 72.0
        assert bounds.t_end == episode.scenario.duration and bounds.not_heard < 0


def test_a_noisy_episode_driven_off_the_domain_is_never_clipped():
    overrides = ["duration=20", "noise.environmental=0.01", "noise.measurement=0.02",
                 "localizer.position_sigma=0.01", "localizer.dropout=0.2", "radio.drop=0.5"]
    env = gym.make(testbed.envs.ENV_ID, scenario="star", overrides=overrides, end_on=())
    obs, _ = env.reset(seed=3)
    done, info, steps = False, {}, 0
    while not done:
        assert env.observation_space.contains(obs)
        obs, _, terminated, truncated, info = env.step(np.tile([0.3, 0.0], (3, 1)))
        done, steps = terminated or truncated, steps + 1
    assert info["status"] == "diverged" and steps < 200  # it left the domain, east
    assert env.observation_space.contains(obs) and info["clipped"] == 0
    env.close()


@pytest.mark.parametrize("options", [{"actions": "normalized"}, {"observations": "flat"},
                                     {"actions": "normalized", "observations": "flat"}])
def test_the_options_pass_both_checkers_without_a_warning(options):
    env = gym.make(testbed.envs.ENV_ID, scenario="star", overrides=SHORT, **options)
    assert _no_warnings(env) == []
    env.close()
    par = testbed.envs.parallel_env(scenario="star", overrides=SHORT, **options)
    parallel_api_test(par, num_cycles=5)
    space = par.action_space("L0")
    if options.get("actions") == "normalized":
        assert (space.low == -1).all() and (space.high == 1).all()
    if options.get("observations") == "flat":
        assert par.observation_space("C1").shape == (1 + 3 + 2 + 1 + 6 + 6 + 3,)
    par.close()


def test_flat_observations_are_gymnasiums_flattening_and_normalised_actions_map_affinely():
    plain = gym.make(testbed.envs.ENV_ID, scenario="star", overrides=SHORT)
    flattened = FlattenObservation(gym.make(testbed.envs.ENV_ID, scenario="star",
                                            overrides=SHORT))
    flat = gym.make(testbed.envs.ENV_ID, scenario="star", overrides=SHORT,
                    actions="normalized", observations="flat")
    top = plain.unwrapped.episode.top_speed
    a, b, c = plain.reset(seed=1)[0], flattened.reset(seed=1)[0], flat.reset(seed=1)[0]
    np.testing.assert_array_equal(b, c)
    assert c.shape == flat.observation_space.shape and c.size == sum(v.size for v in a.values())
    normalized = np.array([[-1.0, -1.0], [0.5, -0.5], [1.0, 1.0]])
    raw = np.array([[0.0, -np.pi], [0.75 * top, -np.pi / 2], [top, np.pi]])
    for _ in range(3):
        a, *_ = plain.step(raw)
        b, *_ = flattened.step(raw)
        c, *_ = flat.step(normalized)
        np.testing.assert_array_equal(b, c)
    series = flat.unwrapped.episode.stepper.record().series
    np.testing.assert_allclose(series["command"], np.broadcast_to(raw, (3, 3, 2)))
    for env in (plain, flattened, flat):
        env.close()


def test_the_spec_bounds_every_shipped_scenario_and_a_longer_run_is_warned():
    spec = gym.spec(testbed.envs.ENV_ID)
    longest = max(control_periods(load_scenario(name)) for name in shipped_scenarios())
    assert spec.max_episode_steps == longest == 1200
    env = gym.make(testbed.envs.ENV_ID, scenario="star")
    assert env.spec.max_episode_steps == 1200 and env.unwrapped.max_episode_steps == 1200
    env.close()
    with pytest.warns(UserWarning, match="lasts 1500 control periods, more than the "
                                         "registered max_episode_steps 1200"):
        gym.make(testbed.envs.ENV_ID, scenario="star", overrides=["duration=150"]).close()


def test_an_unknown_option_says_what_is_allowed():
    with pytest.raises(ValueError, match="actions 'unit': allowed: 'raw', 'normalized'"):
        testbed.envs.TeamEnv("star", SHORT, actions="unit")
    with pytest.raises(ValueError, match="observations 'tuple': allowed: 'dict', 'flat'"):
        testbed.envs.parallel_env(scenario="star", overrides=SHORT, observations="tuple")
