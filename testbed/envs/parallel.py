"""The PettingZoo parallel environment: one agent per robot (docs/envs.md).

Agents are named by role and row (``"L0"``, ``"C1"``, ``"R2"``, ``"L3"``, ... team after
team). Each sees its own slice of the team observation (``Episode.observe``): ``t``, its
localized ``pose`` (3,), its measured ``flow`` (2,) and ``stamp`` (1,), and what it holds of
its team's samples, ``heard_position``, ``heard_flow`` (n, 2) and ``heard_stamp`` (n,), in the
bounds of the team's (``testbed.envs.spaces``), or with ``observations="flat"`` flattened to one
vector. Each acts (V, theta), or with ``actions="normalized"`` each in [-1, 1]. The reward is
the team's, shared by every agent (the task is cooperative); an episode ends for every agent at
once.
"""

from __future__ import annotations

import functools
from collections.abc import Collection, Sequence

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from testbed.envs.episode import END_ON, Episode
from testbed.envs.spaces import ACTIONS, OBSERVATIONS, ActionScale, check_choice
from testbed.settings.scenario import Scenario

__all__ = ["RobotsEnv", "parallel_env"]


class RobotsEnv(ParallelEnv):
    """The robots of ``scenario`` as agents (module docstring); the arguments and seeding as
    ``testbed.envs.team.TeamEnv``."""

    metadata = {"name": "lcs_testbed_robots_v0", "render_modes": ["rgb_array"],
                "is_parallelizable": True}

    def __init__(self, scenario: str | Scenario = "star", overrides: str | Sequence[str] = (),
                 end_on: Collection[str] = END_ON, render_mode: str | None = None,
                 render_view: str = "topdown", actions: str = "raw",
                 observations: str = "dict") -> None:
        check_choice("actions", actions, ACTIONS)
        check_choice("observations", observations, OBSERVATIONS)
        self.episode = Episode(scenario, overrides, end_on, render_view, render_mode)
        self.render_mode = render_mode
        self._scale = ActionScale(actions, self.episode.top_speed)
        self._flat = observations == "flat"
        m = self.episode.team_size
        self._agent_space = self.episode.bounds.space({
            "t": (1,), "pose": (3,), "flow": (2,), "stamp": (1,), "heard_position": (m, 2),
            "heard_flow": (m, 2), "heard_stamp": (m,)})
        self.possible_agents = [f"{role}{i}" for i, role in enumerate(self.episode.roles)]
        self.agents: list[str] = []
        self._rng = np.random.default_rng()
        self._seeded = False

    @functools.cache  # noqa: B019 - one space object per agent, as PettingZoo asks
    def observation_space(self, agent: str) -> spaces.Space:
        return spaces.flatten_space(self._agent_space) if self._flat else self._agent_space

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Box:
        return self._scale.space((2,))

    def _split(self, obs: dict[str, np.ndarray]) -> dict[str, dict[str, np.ndarray]]:
        split = {agent: {"t": obs["t"], "pose": obs["pose"][i], "flow": obs["flow"][i],
                         "stamp": obs["stamp"][i:i + 1],
                         "heard_position": obs["heard_position"][i],
                         "heard_flow": obs["heard_flow"][i], "heard_stamp": obs["heard_stamp"][i]}
                 for i, agent in enumerate(self.possible_agents)}
        if self._flat:
            return {agent: spaces.flatten(self._agent_space, o) for agent, o in split.items()}
        return split

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng, run_seed = np.random.default_rng(seed), seed
        elif not self._seeded:
            run_seed = self.episode.scenario.seed
        else:
            run_seed = int(self._rng.integers(2**31))
        self._seeded = True
        self.agents = list(self.possible_agents)
        obs = self._split(self.episode.reset(run_seed))
        return obs, {agent: {"seed": run_seed} for agent in self.agents}

    def step(self, actions: dict[str, np.ndarray]):
        """Every live agent's (V, theta); an action for any other name (unknown, or an agent
        whose episode has ended) is a ValueError naming it and the live agents."""
        stray = [a for a in actions if a not in self.agents]
        if stray:
            live = (f"the live agents are {self.agents}" if self.agents else
                    "there are no live agents: the episode has ended (or never began), "
                    "call reset()")
            raise ValueError(f"actions for {stray}, which are not live agents: {live}")
        self.episode.require_running()
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for agents {missing}")
        command = np.stack([np.asarray(actions[a], dtype=float) for a in self.possible_agents])
        obs, outcome = self.episode.step(self._scale.command(command))
        agents = self.agents
        if outcome.terminated or outcome.truncated:
            self.agents = []
        return (self._split(obs), dict.fromkeys(agents, outcome.reward),
                dict.fromkeys(agents, outcome.terminated), dict.fromkeys(agents, outcome.truncated),
                {a: outcome.info for a in agents})

    def render(self):
        return self.episode.render() if self.render_mode == "rgb_array" else None

    def close(self):
        self.episode.close()


def parallel_env(**kwargs) -> RobotsEnv:
    """``RobotsEnv(**kwargs)``: ``testbed.envs.parallel_env(scenario="star")``."""
    return RobotsEnv(**kwargs)
