"""Learning environments around one run (docs/envs.md): importing this package registers the
Gymnasium environment ``lcs_testbed/Team-v0`` (the team as one agent, ``team.TeamEnv``);
``parallel_env(scenario=...)`` is the PettingZoo parallel environment with one agent per robot
(``parallel.RobotsEnv``). Both step the run's own control loop (``testbed.run.runner.Stepper``);
a step before ``reset()`` or after the episode ended is ``ResetNeeded``.
"""

import gymnasium

from testbed.envs.episode import ResetNeeded
from testbed.envs.parallel import RobotsEnv, parallel_env
from testbed.envs.team import MAX_EPISODE_STEPS, TeamEnv

__all__ = ["ENV_ID", "ResetNeeded", "RobotsEnv", "TeamEnv", "parallel_env"]

ENV_ID = "lcs_testbed/Team-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(ENV_ID, entry_point="testbed.envs.team:TeamEnv",
                       max_episode_steps=MAX_EPISODE_STEPS, disable_env_checker=False)
