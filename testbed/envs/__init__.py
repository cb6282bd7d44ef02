"""Learning environments around one run (docs/envs.md): importing this package registers the
Gymnasium environment ``lcs_testbed/Team-v0`` (the team as one agent, ``team.TeamEnv``);
``gymnasium.make_vec(ENV_ID, num_envs=B)`` its vector environment, B teams stepped at once
(``vector.TeamVectorEnv``); ``parallel_env(scenario=...)`` is the PettingZoo parallel
environment with one agent per robot (``parallel.RobotsEnv``). The team and parallel envs step
the run's own control loop (``testbed.run.runner.Stepper``), the vector env its compiled world
side where it can; a step before ``reset()`` or after the episode ended is ``ResetNeeded``.
"""

import gymnasium

from testbed.envs.episode import ResetNeeded
from testbed.envs.parallel import RobotsEnv, parallel_env
from testbed.envs.team import MAX_EPISODE_STEPS, TeamEnv
from testbed.envs.vector import TeamVectorEnv

__all__ = ["ENV_ID", "ResetNeeded", "RobotsEnv", "TeamEnv", "TeamVectorEnv", "parallel_env"]

ENV_ID = "lcs_testbed/Team-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(ENV_ID, entry_point="testbed.envs.team:TeamEnv",
                       vector_entry_point="testbed.envs.vector:TeamVectorEnv",
                       max_episode_steps=MAX_EPISODE_STEPS, disable_env_checker=False)
