"""A reset builds only what the seed changes (docs/envs.md "Resets"): an env reset again and
again on its one seed-free world (``testbed.run.world.SeedFreeWorld``) gives, seed after seed,
what a fresh env gives at that seed, bit for bit: observations, rewards, endings and infos (a
fresh env's first reset builds the whole world of its seed, as ``build_world`` alone does).
The scenarios draw on every stream the seed splits into (environmental and measurement noise,
the localizer, a lossy radio), start two teams of five, search for the structure, or run in the
arena."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence

from testbed.envs.team import TeamEnv
from testbed.envs.vector import TeamVectorEnv

NOISY = ["duration=2", "noise.environmental=0.01", "noise.measurement=0.02",
         "localizer.position_sigma=0.01", "localizer.heading_sigma=0.02", "radio.drop=0.3"]
SEEDS = (3, 0, 7, 3, 12)
STEPS = 8


def _episode(env: TeamEnv, seed: int | None, actions: list) -> list:
    """Everything ``env`` returns over a reset at ``seed`` and ``actions``."""
    returned = [env.reset(seed=seed)]
    for action in actions:
        returned.append(env.step(action))
        if returned[-1][2] or returned[-1][3]:
            break
    return returned


@pytest.mark.parametrize("scenario, overrides", [
    ("star", NOISY),
    ("star", [*NOISY, "strategy.robots=5", "start.points=[[4.05, 2.7], [1.6875, 1.466]]"]),
    ("star", ["duration=2", 'start.kind="search"', "start.at=[3.4, 2.0]",
              "start.points=[[2.4, 3.4]]", "noise.measurement=0.02"]),
    ("arena-star", ["duration=0.5", "noise.measurement=0.02"]),
])
def test_a_reused_reset_is_a_fresh_envs_reset_seed_after_seed(scenario, overrides):
    reused = TeamEnv(scenario, overrides)
    reused.action_space.seed(1)
    actions = [reused.action_space.sample() for _ in range(STEPS)]
    try:
        shared = None
        for seed in SEEDS:
            fresh = TeamEnv(scenario, overrides)
            try:
                want = _episode(fresh, seed, actions)
            finally:
                fresh.close()
            got = _episode(reused, seed, actions)
            assert data_equivalence(got, want, exact=True), f"seed {seed}"
            shared = shared or reused.episode.seed_free
            assert reused.episode.seed_free is shared  # built at the first reset, then kept
        # the seeds an unseeded reset draws go through the same world
        drawn = _episode(reused, None, actions)
        fresh = TeamEnv(scenario, overrides)
        try:
            fresh.reset(seed=SEEDS[-1])
            assert data_equivalence(drawn, _episode(fresh, None, actions), exact=True)
        finally:
            fresh.close()
    finally:
        reused.close()


def test_the_sub_envs_of_a_vector_env_share_one_seed_free_world():
    env = TeamVectorEnv(3, "star", ["duration=1"])
    try:
        env.reset(seed=0)
        shared = {id(episode.seed_free) for episode in env.episodes}
        assert len(shared) == 1 and env.episodes[0].seed_free is not None
        assert all(e.world.truth is env.episodes[0].seed_free.truth for e in env.episodes)
    finally:
        env.close()


def test_the_shared_start_poses_are_read_only():
    env = TeamEnv("star", ["duration=1"])
    try:
        env.reset(seed=0)
        poses = env.episode.world.initial_poses
        with pytest.raises(ValueError, match="read-only"):
            poses[0, 0] = 0.0
        assert np.array_equal(poses, env.episode.seed_free.initial_poses)
    finally:
        env.close()
