"""The Gymnasium environment ``lcs_testbed/Team-v0``: the whole team as one agent
(docs/envs.md).

Observation: a Dict of every robot's onboard measurements (``Episode.observe``), in finite
bounds, or with ``observations="flat"`` that Dict flattened to one vector; action: (N, 2) of
(V, theta) per robot, V in [0, top_speed], theta in [-pi, pi], or with ``actions="normalized"``
each in [-1, 1] (``testbed.envs.spaces``); reward from the truth,
``1{every straddle kept} - mean C distance / d_min`` per control period. Terminated when a
robot leaves the flow's domain or what ``end_on`` names happens (the loss of a straddle, a
fault); truncated when the scenario's duration runs out.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from testbed.envs.episode import END_ON, Episode
from testbed.envs.spaces import ACTIONS, OBSERVATIONS, ActionScale, check_choice
from testbed.run.runner import control_periods
from testbed.settings.scenario import Scenario

__all__ = ["MAX_EPISODE_STEPS", "TeamEnv"]

MAX_EPISODE_STEPS = 1200
"""The registered spec's ``max_episode_steps``: the control periods of the longest shipped
scenario (``star``, the default, and the other 120 s ones); every shipped scenario ends by
itself (truncated) at or before it. A run made longer by ``overrides`` needs
``gym.make(..., max_episode_steps=N)`` (the env warns)."""


class TeamEnv(gym.Env):
    """The team of ``scenario`` (a name, a file or a ``Scenario``; ``overrides`` as ``--set``)
    as one agent (module docstring). ``reset(seed=s)`` runs the scenario at seed s; a
    ``reset()`` without one runs the scenario's own seed first, and afterwards a seed drawn
    from the env's generator, so a sequence of episodes after ``reset(seed=s)`` repeats.
    ``render_mode="rgb_array"``; ``render_view`` "topdown" or "camera" (the arena);
    ``actions`` one of ACTIONS, ``observations`` one of OBSERVATIONS (module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scenario: str | Scenario = "star", overrides: str | Sequence[str] = (),
                 end_on: Collection[str] = END_ON, render_mode: str | None = None,
                 render_view: str = "topdown", actions: str = "raw",
                 observations: str = "dict") -> None:
        check_choice("actions", actions, ACTIONS)
        check_choice("observations", observations, OBSERVATIONS)
        self.episode = Episode(scenario, overrides, end_on, render_view, render_mode)
        self.render_mode = render_mode
        scn = self.episode.scenario
        self.metadata = {**self.metadata, "render_fps": 1.0 / scn.control_period}
        self._scale = ActionScale(actions, self.episode.top_speed)
        self._flat = observations == "flat"
        self.dict_space = self.episode.space
        self.observation_space = (spaces.flatten_space(self.dict_space) if self._flat
                                  else self.dict_space)
        self.action_space = self._scale.space((self.episode.n, 2))
        self.max_episode_steps = control_periods(scn)
        """The control periods of the scenario: the episode is truncated after them."""
        if self.max_episode_steps > MAX_EPISODE_STEPS:
            gym.logger.warn(f"{scn.name} lasts {self.max_episode_steps} control periods, more "
                            f"than the registered max_episode_steps {MAX_EPISODE_STEPS}: "
                            f"gym.make(..., max_episode_steps={self.max_episode_steps}) runs it "
                            f"to its end")
        self._seeded = False

    def _observation(self, obs: dict[str, np.ndarray]):
        return spaces.flatten(self.dict_space, obs) if self._flat else obs

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            run_seed = seed
        elif not self._seeded:
            run_seed = self.episode.scenario.seed
        else:
            run_seed = int(self.np_random.integers(2**31))
        self._seeded = True
        obs = self._observation(self.episode.reset(run_seed))
        return obs, {"seed": run_seed, "roles": self.episode.roles,
                     "true_pose": self.episode.true_pose()}

    def step(self, action):
        obs, outcome = self.episode.step(self._scale.command(action))
        return (self._observation(obs), outcome.reward, outcome.terminated, outcome.truncated,
                outcome.info)

    def render(self):
        return self.episode.render() if self.render_mode == "rgb_array" else None

    def close(self):
        self.episode.close()
