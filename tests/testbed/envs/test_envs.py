"""The learning environments (docs/envs.md): the API checkers of Gymnasium and PettingZoo,
seeds that repeat bit for bit, rewards and endings from the truth, frames, bad arguments, and
the paper's strategy through the environment reproducing ``testbed run`` bit for bit."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import testbed.envs
from testbed.errors import UsageError

ROOT = Path(__file__).resolve().parents[3]
SHORT = ["duration=1.0"]
NOISY = ["duration=1.0", "noise.environmental=0.01", "noise.measurement=0.02",
         "localizer.position_sigma=0.01"]


def _example():
    spec = importlib.util.spec_from_file_location(
        "paper_through_env", ROOT / "examples" / "paper_through_env.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("scenario, overrides, view", [
    ("star", SHORT, "topdown"),
    ("arena-star", ["duration=0.5"], "camera"),
])
def test_team_env_passes_gymnasiums_checker(scenario, overrides, view):
    env = gym.make(testbed.envs.ENV_ID, scenario=scenario, overrides=overrides,
                   render_mode="rgb_array", render_view=view)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []  # 13 warnings of infinite bounds before
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # something is drawn
    if view == "camera":  # the camera that sees the robots: their black markers on the floor
        assert frame.min() < 60 and np.median(frame) > 150
    env.close()


@pytest.mark.parametrize("scenario, overrides, agents", [
    ("star", SHORT, ["L0", "C1", "R2"]),
    ("arena-star", ["duration=0.5"], ["L0", "C1", "R2"]),
    ("star", [*SHORT, "radio.drop=0.3"], ["L0", "C1", "R2"]),
    ("star", [*SHORT, "strategy.robots=5"], ["L0", "C1", "R2", "C3", "L4"]),
    ("arena-teams", ["duration=0.3"], [f"{r}{i}" for i, r in enumerate("LCR" * 3)]),
])
def test_parallel_env_passes_pettingzoos_api_test(scenario, overrides, agents):
    env = testbed.envs.parallel_env(scenario=scenario, overrides=overrides)
    parallel_api_test(env, num_cycles=10)
    assert env.possible_agents == agents
    obs, _ = env.reset(seed=0)
    size = 5 if "strategy.robots=5" in overrides else 3  # each robot hears its own team
    assert obs[agents[-1]]["heard_position"].shape == (size, 2)
    env.close()


def _rollout(env, seed, steps=5):
    obs, _ = env.reset(seed=seed)
    seen = [obs]
    for _ in range(steps):
        obs, *_ = env.step(np.tile([0.1, 0.5], (3, 1)))
        seen.append(obs)
    return seen


def test_a_seed_repeats_the_observations_bit_for_bit_and_another_seed_does_not():
    env = testbed.envs.TeamEnv("star", NOISY)
    a, b, c = _rollout(env, 3), _rollout(env, 3), _rollout(env, 4)
    for x, y in zip(a, b, strict=True):
        for key in x:
            assert x[key].tobytes() == y[key].tobytes(), key
    assert not np.array_equal(a[-1]["pose"], c[-1]["pose"])
    # the seed is the scenario's: the localizer's noise of run seed 3 is what the env saw
    from testbed.run.runner import Stepper
    from testbed.run.world import build_world
    from testbed.settings.scenario import load_scenario

    with build_world(load_scenario("star", NOISY, seed=3)) as world:
        sensing = Stepper(world).reset()
        assert np.array_equal(sensing.reading.pose, a[0]["pose"])
    env.close()


def test_reward_is_the_straddle_kept_minus_cs_distance_and_its_loss_ends_the_episode():
    env = testbed.envs.TeamEnv("star", ["duration=30"])
    obs, info = env.reset(seed=0)
    # L (row 0) heads for R (row 2) at top speed; the others drift with the current
    rewards, straddles = [], []
    while True:
        gap = obs["pose"][2, :2] - obs["pose"][0, :2]
        action = np.zeros((3, 2))
        action[0] = env.episode.top_speed, np.arctan2(gap[1], gap[0])
        obs, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        straddles.append(info["straddle"])
        assert reward == pytest.approx(float(info["straddle"]) - info["c_distance"])
        if terminated or truncated:
            break
    assert terminated and not truncated and not straddles[-1] and all(straddles[:-1])
    assert info["t"] < 30 and info["status"] == "running"
    # C drifts on the invariant boundary: its distance is the start's, far under d_min
    assert 0 <= info["c_distance"] < 0.05 and rewards[0] > 0.95
    env.close()


def test_the_duration_truncates_and_leaving_the_domain_terminates():
    env = testbed.envs.TeamEnv("star", ["duration=0.5"], end_on=())
    env.reset(seed=0)
    ends = [env.step(np.zeros((3, 2)))[2:4] for _ in range(5)]
    assert ends == [(False, False)] * 4 + [(False, True)]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((3, 2)))
    env = testbed.envs.TeamEnv("star", ["duration=60"], end_on=())
    env.reset(seed=0)
    for _ in range(600):  # every robot east at top speed: out of the domain within 60 s
        _, _, terminated, truncated, info = env.step(np.tile([0.3, 0.0], (3, 1)))
        if terminated or truncated:
            break
    assert terminated and not truncated and info["status"] == "diverged"
    assert [f["kind"] for f in info["faults"]] and \
        {f["kind"] for f in info["faults"]} == {"left_domain"}
    env.close()


def test_actions_are_clipped_to_the_robots_limits_and_recorded_so():
    env = testbed.envs.TeamEnv("star", SHORT)
    env.reset(seed=0)
    env.step(np.array([[5.0, 10.0], [-1.0, -10.0], [0.2, 1.0]]))
    record = env.episode.stepper.record().series
    assert record["command"][0].tolist() == [[0.3, np.pi], [0.0, -np.pi], [0.2, 1.0]]
    assert record["saturated"][0].tolist() == [True, False, False]
    assert (record["mode"][0] == -1).all() and np.isnan(record["estimate_xy"][0]).all()
    with pytest.raises(ValueError, match="must be finite"):
        env.step(np.full((3, 2), np.nan))
    assert env.episode.stepper.k == 1  # nothing was stepped
    env.close()


def test_bad_arguments_say_what_is_allowed():
    with pytest.raises(UsageError, match="strategy.dmin"):
        testbed.envs.TeamEnv("star", ["strategy.dmin=0.3"])
    with pytest.raises(ValueError, match="allowed: straddle_loss, faults"):
        testbed.envs.TeamEnv("star", SHORT, end_on=("crash",))
    with pytest.raises(ValueError, match="needs backend 'pybullet'"):
        testbed.envs.TeamEnv("star", SHORT, render_view="camera")
    with pytest.raises(ValueError, match="render_mode"):
        testbed.envs.parallel_env(scenario="star", render_mode="human")


def test_the_paper_through_the_env_is_testbed_run_bit_for_bit(tmp_path):
    out = tmp_path / "run"
    subprocess.run([sys.executable, "-m", "testbed", "run", "star", "--seed", "0", "--out",
                    str(out)], check=True, capture_output=True, cwd=tmp_path)
    series = _example().paper_through_env("star", 0)
    with np.load(out / "run.npz") as run:
        assert len(series["t"]) == len(run["t"]) == 1200
        for key, value in series.items():
            assert value.dtype == run[key].dtype and value.tobytes() == run[key].tobytes(), key


@pytest.mark.parametrize("scenario, overrides", [
    ("arena-star", ["duration=3"]),
    ("star", ["duration=10", "noise.environmental=0.01", "noise.measurement=0.01",
              "localizer.position_sigma=0.005", "localizer.dropout=0.2"]),
])
def test_the_paper_through_the_env_is_the_run_in_the_arena_and_under_noise(tmp_path, scenario,
                                                                          overrides):
    from testbed.run.rundir import execute
    from testbed.settings.scenario import load_scenario

    execute(load_scenario(scenario, overrides, seed=2), tmp_path / "run", figures=False)
    series = _example().paper_through_env(scenario, 2, overrides)
    with np.load(tmp_path / "run" / "run.npz") as run:
        for key, value in series.items():
            assert value.tobytes() == run[key].tobytes(), key


def _until_the_straddle_is_lost(env):
    """Step L towards R at top speed until the episode ends; the last step's result."""
    obs, _ = env.reset(seed=0)
    while True:
        gap = obs["pose"][2, :2] - obs["pose"][0, :2]
        action = np.zeros((3, 2))
        action[0] = env.episode.top_speed, np.arctan2(gap[1], gap[0])
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return terminated, truncated, info


def test_a_step_after_the_episode_ended_is_reset_needed_until_reset():
    env = testbed.envs.TeamEnv("star", ["duration=30"])
    terminated, truncated, info = _until_the_straddle_is_lost(env)
    assert terminated and not truncated and info["status"] == "running"  # the run goes on
    t = env.episode.world.simulator.t
    with pytest.raises(gym.error.ResetNeeded, match=r"terminated.*call reset\(\)"):
        env.step(np.zeros((3, 2)))
    assert env.episode.world.simulator.t == t  # nothing more was simulated
    env = testbed.envs.TeamEnv("star", ["duration=0.1"], end_on=())  # one control period
    env.reset(seed=0)
    assert env.step(np.zeros((3, 2)))[3]
    with pytest.raises(testbed.envs.ResetNeeded, match=r"truncated.*call reset\(\)"):
        env.step(np.zeros((3, 2)))
    env.reset(seed=0)
    assert env.step(np.zeros((3, 2)))[3]  # a reset starts the next episode
    with pytest.raises(gym.error.ResetNeeded, match=r"before reset\(\)"):
        testbed.envs.TeamEnv("star", SHORT).step(np.zeros((3, 2)))
    env.close()


def test_the_parallel_env_refuses_actions_for_agents_that_are_not_live():
    env = testbed.envs.parallel_env(scenario="star", overrides=["duration=0.1"], end_on=())
    env.reset(seed=0)
    act = {a: np.zeros(2) for a in env.agents}
    with pytest.raises(ValueError, match=r"'X9'.*live agents are \['L0', 'C1', 'R2'\]"):
        env.step({**act, "X9": np.zeros(2)})
    assert env.episode.world.simulator.t == 0  # refused before anything moved
    _, _, _, truncs, _ = env.step(act)
    assert all(truncs.values()) and env.agents == []
    with pytest.raises(ValueError, match=r"'L0'.*no live agents.*call reset\(\)"):
        env.step({"L0": np.zeros(2)})
    with pytest.raises(gym.error.ResetNeeded, match=r"call reset\(\)"):
        env.step({})
    env.close()


@pytest.mark.parametrize("make", [
    lambda overrides: testbed.envs.TeamEnv("star", overrides),
    lambda overrides: testbed.envs.parallel_env(scenario="star", overrides=overrides),
])
def test_one_override_string_is_one_override_and_other_types_are_refused(make):
    env = make("duration=0.3")
    assert env.episode.scenario.duration == 0.3
    assert make(("duration=0.3", "noise.measurement=0.02")).episode.scenario.duration == 0.3
    for bad in (None, 5, {"duration": 0.3}, ["duration=0.3", 0.3], b"duration=0.3"):
        with pytest.raises(TypeError, match="overrides must be a key=value string or a list"):
            make(bad)
    with pytest.raises(ValueError, match="with a Scenario, which is already resolved"):
        testbed.envs.TeamEnv(env.episode.scenario, "duration=5")  # was silently ignored
    env.close()


def test_load_scenario_takes_one_override_string_as_one_override():
    from testbed.settings.scenario import load_scenario

    assert load_scenario("star", "duration=5").duration == 5
    with pytest.raises(TypeError, match="overrides must be a key=value string or a list"):
        load_scenario("star", {"duration=5"})
