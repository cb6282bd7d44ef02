"""The vector environment (testbed.envs.vector, docs/envs.md "Vector environment"): made by
Gymnasium from the registered id, its observations in its spaces, and every sub-env bit for bit
the team env given the same seeds and actions (Gymnasium's own ``SyncVectorEnv`` of
``TeamEnv`` as the reference: the same autoreset, seeds and infos), on the compiled world side
and on the stepper."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence

import testbed.envs
from testbed.envs.team import TeamEnv
from testbed.envs.vector import TeamVectorEnv

NOISY = ["duration=3", "noise.environmental=0.004", "noise.measurement=0.003",
         "localizer.position_sigma=0.002", "localizer.heading_sigma=0.01"]


def _pair(n, scenario, overrides, **kwargs):
    vector = TeamVectorEnv(n, scenario, overrides, **kwargs)
    reference = gym.vector.SyncVectorEnv(
        [lambda: TeamEnv(scenario, overrides, **kwargs) for _ in range(n)])
    return vector, reference


def _run_both(vector, reference, actions, seed):
    """Reset both with ``seed`` and step both with each of ``actions``; every return equal,
    exactly. Returns how many sub-env episodes ended terminated and truncated, and the
    statuses they ended with."""
    assert data_equivalence(vector.reset(seed=seed), reference.reset(seed=seed), exact=True)
    ended = {"terminated": 0, "truncated": 0, "statuses": set()}
    for step, action in enumerate(actions):
        got, want = vector.step(action), reference.step(action)
        assert data_equivalence(got, want, exact=True), f"step {step}"
        assert vector.observation_space.contains(got[0])
        ended["terminated"] += int(got[2].sum())
        ended["truncated"] += int(got[3].sum())
        statuses = got[4].get("status", [None] * vector.num_envs)
        ended["statuses"] |= {s for s, d in zip(statuses, got[2] | got[3], strict=True) if d}
    return ended


def test_make_vec_builds_the_vector_env_of_the_registered_id():
    env = gym.make_vec(testbed.envs.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                       scenario="star", overrides=["duration=1"])
    try:
        assert isinstance(env.unwrapped, TeamVectorEnv) and env.num_envs == 3
        assert env.unwrapped.compiled and env.unwrapped.why_not is None
        obs, info = env.reset(seed=0)
        assert env.observation_space.contains(obs) and list(info["seed"]) == [0, 1, 2]
        assert obs["pose"].shape == (3, 3, 3)
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and reward.shape == (3,)
    finally:
        env.close()


def test_the_compiled_vector_env_is_the_team_envs_through_ends_and_autoresets():
    vector, reference = _pair(3, "star", NOISY, end_on=())
    assert vector.compiled
    rng = np.random.default_rng(4)
    top = vector.single_action_space.high[0, 0]
    actions = []
    for _ in range(75):  # 30 periods an episode: two truncations and resets each
        action = np.stack([rng.uniform([0.0, -np.pi], [top, np.pi], (3, 2)) for _sub in range(3)])
        action[2, :] = (top, 0.0)  # sub-env 2 drives east out of the domain, again and again
        actions.append(action)
    ended = _run_both(vector, reference, actions, seed=7)
    assert ended["truncated"] >= 4 and ended["terminated"] >= 2
    assert "diverged" in ended["statuses"] or "reached_edge" in ended["statuses"]


def test_the_compiled_vector_env_ends_on_a_lost_straddle_as_the_team_env():
    vector, reference = _pair(2, "star", ["duration=2.5"], actions="normalized",
                              observations="flat")
    rng = np.random.default_rng(1)
    actions = [rng.uniform(-1.0, 1.0, (2, 3, 2)) for _ in range(40)]
    for action in actions[:20]:  # sub-env 1: full speed, L and R apart, loses it at t = 1.7
        action[1] = ((1.0, 0.5), (1.0, 0.0), (1.0, -0.5))
    ended = _run_both(vector, reference, actions, seed=[3, 9])
    assert ended["terminated"] >= 1 and ended["statuses"] >= {"running"}


def test_a_scenario_outside_the_compiled_case_steps_each_episode_alike():
    overrides = ["duration=1.5", "radio.latency=0.3", "radio.drop=0.3"]
    vector, reference = _pair(2, "star", overrides)
    assert not vector.compiled and vector.why_not == "a radio between the robots"
    rng = np.random.default_rng(2)
    top = vector.single_action_space.high[0, 0]
    actions = [rng.uniform([0.0, -np.pi], [top, np.pi], (2, 3, 2)) for _ in range(20)]
    _run_both(vector, reference, actions, seed=11)


def test_make_vecs_time_limit_truncates_as_make_does_the_team_env():
    kwargs = {"scenario": "star", "overrides": ["duration=1"], "max_episode_steps": 4}
    vector = gym.make_vec(testbed.envs.ENV_ID, num_envs=2,
                          vectorization_mode="vector_entry_point", **kwargs)
    reference = gym.vector.SyncVectorEnv(
        [lambda: gym.make(testbed.envs.ENV_ID, **kwargs) for _ in range(2)])
    rng = np.random.default_rng(5)
    top = vector.single_action_space.high[0, 0]
    actions = [rng.uniform([0.0, -np.pi], [top, np.pi], (2, 3, 2)) for _ in range(11)]
    ended = _run_both(vector, reference, actions, seed=0)
    assert ended["truncated"] == 4  # steps 4 and 9 of each, not the scenario's 10 periods


def test_a_step_before_reset_is_reset_needed():
    vector = TeamVectorEnv(2, "star", ["duration=1"])
    with pytest.raises(testbed.envs.ResetNeeded):
        vector.step(np.zeros((2, 3, 2)))
    with pytest.raises(ValueError, match="num_envs"):
        TeamVectorEnv(0, "star")


def test_sub_envs_ending_and_resetting_at_different_periods_stay_the_team_envs():
    """A straddle lost (the default ``end_on``), a domain exit and the time limit, each at
    its own period: the sub-envs run at different periods, some reset while others step
    (before and after them), and every return is SyncVectorEnv's, its infos' keys in the same
    order."""
    n = 5
    vector = TeamVectorEnv(n, "star", NOISY, observations="flat", max_episode_steps=25)
    reference = gym.vector.SyncVectorEnv(
        [lambda: gym.wrappers.TimeLimit(TeamEnv("star", NOISY, observations="flat"), 25)
         for _ in range(n)])
    rng = np.random.default_rng(8)
    top = vector.single_action_space.high[0, 0]
    got, want = vector.reset(seed=[4, 5, 6, 7, 8]), reference.reset(seed=[4, 5, 6, 7, 8])
    assert data_equivalence(got, want, exact=True)
    periods, mixed, ends = set(), 0, 0
    for step in range(90):
        action = rng.uniform([0.0, -np.pi], [top, np.pi], (n, 3, 2))
        action[3] = (top, 0.0)  # sub-env 3 drives east out of the domain
        action[1] = ((top, np.pi / 2), (top, 0.0), (top, -np.pi / 2))  # L, R apart: lost
        resetting = vector._autoreset.copy()
        got, want = vector.step(action), reference.step(action)
        assert data_equivalence(got, want, exact=True), f"step {step}"
        assert list(got[4]) == list(want[4]), f"step {step}: the infos' keys in order"
        assert vector.observation_space.contains(got[0])
        periods.add(len(set(vector._k.tolist())))
        mixed += bool(resetting.any() and not resetting.all())
        ends += int((got[2] | got[3]).sum())
    assert max(periods) >= 3 and mixed >= 5 and ends >= 10


def test_an_action_that_is_not_finite_is_refused_before_any_sub_env_moves():
    """A NaN in one stepping sub-env's action, in a step where others reset: a ValueError,
    and the batch as if the step had not been asked for (none reset, none stepped)."""
    n = 5
    vector = TeamVectorEnv(n, "star", NOISY, max_episode_steps=25)
    reference = gym.vector.SyncVectorEnv(
        [lambda: gym.wrappers.TimeLimit(TeamEnv("star", NOISY), 25) for _ in range(n)])
    rng = np.random.default_rng(8)
    top = vector.single_action_space.high[0, 0]
    assert data_equivalence(vector.reset(seed=list(range(n))), reference.reset(
        seed=list(range(n))), exact=True)
    refused = 0
    for step in range(40):
        action = rng.uniform([0.0, -np.pi], [top, np.pi], (n, 3, 2))
        action[1] = ((top, np.pi / 2), (top, 0.0), (top, -np.pi / 2))  # L, R apart: lost
        resetting = vector._autoreset.copy()
        if resetting.any() and not resetting.all():
            bad = action.copy()
            bad[np.flatnonzero(~resetting)[-1], 0, 0] = np.nan
            with pytest.raises(ValueError, match="finite"):
                vector.step(bad)
            refused += 1
        got, want = vector.step(action), reference.step(action)
        assert data_equivalence(got, want, exact=True), f"step {step}"
    assert refused >= 1
