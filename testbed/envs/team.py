"""The Gymnasium environment ``lcs_testbed/Team-v0``: the whole team as one agent
(docs/envs.md).

Observation: a Dict of every robot's onboard measurements (``Episode.observe``); action: (N, 2)
of (V, theta) per robot, V in [0, top_speed], theta in [-pi, pi]; reward from the truth,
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
from testbed.settings.scenario import Scenario

__all__ = ["TeamEnv", "observation_space"]


def observation_space(n: int, team_size: int) -> spaces.Dict:
    """The Dict space of ``Episode.observe`` for ``n`` robots in teams of ``team_size``."""
    def box(*shape):
        return spaces.Box(-np.inf, np.inf, shape, np.float64)

    return spaces.Dict({"t": spaces.Box(0.0, np.inf, (1,), np.float64), "pose": box(n, 3),
                        "flow": box(n, 2), "stamp": box(n), "heard_position": box(n, team_size, 2),
                        "heard_flow": box(n, team_size, 2), "heard_stamp": box(n, team_size)})


class TeamEnv(gym.Env):
    """The team of ``scenario`` (a name, a file or a ``Scenario``; ``overrides`` as ``--set``)
    as one agent (module docstring). ``reset(seed=s)`` runs the scenario at seed s; a
    ``reset()`` without one runs the scenario's own seed first, and afterwards a seed drawn
    from the env's generator, so a sequence of episodes after ``reset(seed=s)`` repeats.
    ``render_mode="rgb_array"``; ``render_view`` "topdown" or "camera" (the arena)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scenario: str | Scenario = "star", overrides: str | Sequence[str] = (),
                 end_on: Collection[str] = END_ON, render_mode: str | None = None,
                 render_view: str = "topdown") -> None:
        self.episode = Episode(scenario, overrides, end_on, render_view, render_mode)
        self.render_mode = render_mode
        n, top = self.episode.n, self.episode.top_speed
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.episode.scenario.control_period}
        self.observation_space = observation_space(n, self.episode.team_size)
        self.action_space = spaces.Box(np.tile([0.0, -np.pi], (n, 1)),
                                       np.tile([top, np.pi], (n, 1)), (n, 2), np.float64)
        self._seeded = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            run_seed = seed
        elif not self._seeded:
            run_seed = self.episode.scenario.seed
        else:
            run_seed = int(self.np_random.integers(2**31))
        self._seeded = True
        obs = self.episode.reset(run_seed)
        return obs, {"seed": run_seed, "roles": self.episode.roles,
                     "true_pose": self.episode.true_pose()}

    def step(self, action):
        obs, outcome = self.episode.step(action)
        return obs, outcome.reward, outcome.terminated, outcome.truncated, outcome.info

    def render(self):
        return self.episode.render() if self.render_mode == "rgb_array" else None

    def close(self):
        self.episode.close()
