"""``gym.make_vec("lcs_testbed/Team-v0", num_envs=B)``: B teams of one scenario as one
Gymnasium vector environment, each sub-environment the team env (``testbed.envs.team``: its
spaces, seeds, rewards, endings and infos), the whole batch stepped in one call
(docs/envs.md "Vector environment"). Autoreset is Gymnasium's default, the next step.

Where the world side of the scenario is in the compiled batch's case (kinematic with a compiled
flow kernel, perfect radios, the truth localizer without latency or dropout:
``testbed.run.compiled_batch.world_not_compiled_because``), a step of every sub-env is the
compiled ``advance`` over the batch axis (the integration, the domain check and the next
period's measured flow, ``testbed.run.compiled_batch.kernels``), with each run's noise drawn
ahead from copies of its own streams (``draw_noise``); the localized poses, observations and
rewards follow per sub-env, through the team env's own ``Episode.observe`` and
``Episode.score``. A sub-env whose robot leaves the domain or meets no flow is run again on the
stepper from its seed with the commands it was given (its status and faults are the run's own).
Any other scenario steps each sub-env's ``Episode``. Either way every sub-env is bit for bit the
team env given the same seeds and actions (tests/testbed/envs/test_vector.py).
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array

from testbed.envs.episode import END_ON, Episode, Outcome, ResetNeeded
from testbed.envs.spaces import ACTIONS, OBSERVATIONS, ActionScale, check_choice
from testbed.run.compiled_batch import (
    DONE,
    RUNNING,
    draw_noise,
    kernels,
    world_not_compiled_because,
)
from testbed.run.runner import Sensing, control_periods
from testbed.sensors.localizer import LocalizerReading
from testbed.sensors.probe import kernel_sampler
from testbed.settings.scenario import Scenario

__all__ = ["TeamVectorEnv"]


class TeamVectorEnv(VectorEnv):
    """``num_envs`` team envs of ``scenario`` (``overrides``, ``end_on``, ``actions``,
    ``observations`` as ``TeamEnv`` takes them) stepped together (module docstring);
    ``max_episode_steps`` (what ``gym.make_vec`` passes from the registration) truncates an
    episode after that many steps as Gymnasium's ``TimeLimit`` does ``gym.make``'s team env.
    ``compiled`` says whether the world side runs compiled, else ``why_not`` says why."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 2, scenario: str | Scenario = "star",
                 overrides: str | Sequence[str] = (), end_on: Collection[str] = END_ON,
                 actions: str = "raw", observations: str = "dict",
                 max_episode_steps: int | None = None) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs {num_envs!r}: must be an int >= 1")
        check_choice("actions", actions, ACTIONS)
        check_choice("observations", observations, OBSERVATIONS)
        first = Episode(scenario, overrides, end_on)
        self.episodes = [first] + [Episode(first.scenario, (), end_on)
                                   for _ in range(num_envs - 1)]
        self.num_envs = num_envs
        self._scale = ActionScale(actions, first.top_speed)
        self._flat = observations == "flat"
        self.dict_space = first.space
        self.single_observation_space = (spaces.flatten_space(self.dict_space) if self._flat
                                         else self.dict_space)
        self.single_action_space = self._scale.space((first.n, 2))
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.periods = control_periods(first.scenario)
        self._observations = create_empty_array(self.single_observation_space, num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._seeded = [False] * num_envs
        self._seeds = [0] * num_envs
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self.max_episode_steps = max_episode_steps
        self._elapsed = np.zeros(num_envs, dtype=np.int64)
        self._obs: list = [None] * num_envs
        self.why_not = world_not_compiled_because(first.open(first.scenario.seed))
        self.compiled = self.why_not is None
        if self.compiled:
            self._allocate(first)
        first.close_world()

    # --- seeds and resets, as TeamEnv ---------------------------------------------------------

    def _run_seed(self, i: int, seed: int | None) -> int:
        """The run's seed of sub-env ``i``, as ``TeamEnv.reset`` picks it."""
        if seed is not None:
            self._rngs[i] = seeding.np_random(seed)[0]
            run_seed = seed
        elif not self._seeded[i]:
            run_seed = self.episodes[i].scenario.seed
        else:
            if self._rngs[i] is None:
                self._rngs[i] = seeding.np_random()[0]
            run_seed = int(self._rngs[i].integers(2**31))
        self._seeded[i] = True
        return run_seed

    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict | None = None):
        """Every sub-env reset: ``seed`` None (each as ``TeamEnv.reset()``), an int s (seeds
        s, s + 1, ...) or one seed or None per sub-env."""
        seeds = ([None] * self.num_envs if seed is None else
                 [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else
                 list(seed))
        if len(seeds) != self.num_envs:
            raise ValueError(f"{len(seeds)} seeds for {self.num_envs} sub-environments")
        infos: dict = {}
        for i, one in enumerate(seeds):
            infos = self._add_info(infos, self._reset_one(i, one), i)
        self._autoreset[:] = False
        return self._batched(), infos

    def _reset_one(self, i: int, seed: int | None) -> dict:
        run_seed = self._seeds[i] = self._run_seed(i, seed)
        self._elapsed[i] = 0
        episode = self.episodes[i]
        if self.compiled:
            self._obs[i] = self._view(self._start(i, episode.open(run_seed)))
        else:
            self._obs[i] = self._view(episode.reset(run_seed))
        return {"seed": run_seed, "roles": episode.roles, "true_pose": self._true_pose(i)}

    def _view(self, obs: dict[str, np.ndarray]):
        return spaces.flatten(self.dict_space, obs) if self._flat else obs

    def _batched(self):
        self._observations = concatenate(self.single_observation_space, self._obs,
                                         self._observations)
        return self._observations

    def _true_pose(self, i: int) -> np.ndarray:
        if self.compiled and self._stepper_of[i] is None:
            return np.column_stack([self._xy[i], self._heading[i]])
        return self.episodes[i].true_pose()

    # --- steps ----------------------------------------------------------------------------------

    def step(self, actions):
        """One control period of every sub-env (a sub-env that ended the step before is reset
        instead: reward 0, neither terminated nor truncated, its reset info)."""
        actions = np.asarray(actions, dtype=float)
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        infos: dict = {}
        stepping = [i for i in range(self.num_envs) if not self._autoreset[i]]
        for i in range(self.num_envs):
            if self._autoreset[i]:
                infos = self._add_info(infos, self._reset_one(i, None), i)
        commands = {i: self._scale.command(actions[i]) for i in stepping}
        on_stepper = [i for i in stepping if not self.compiled or self._stepper_of[i]]
        outcomes = {}
        for i in on_stepper:
            obs, outcomes[i] = self.episodes[i].step(commands[i])
            self._obs[i] = self._view(obs)
        if self.compiled:
            outcomes.update(self._step_compiled({i: commands[i] for i in stepping
                                                 if i not in outcomes}))
        for i in stepping:
            outcome = outcomes[i]
            rewards[i], terminated[i], truncated[i] = (outcome.reward, outcome.terminated,
                                                       outcome.truncated)
            self._elapsed[i] += 1
            if self.max_episode_steps is not None and self._elapsed[i] >= self.max_episode_steps:
                truncated[i] = True  # TimeLimit's rule
            infos = self._add_info(infos, outcome.info, i)
        self._autoreset = terminated | truncated
        return self._batched(), rewards, terminated, truncated, infos

    # --- the compiled world side ------------------------------------------------------------

    def _allocate(self, episode: Episode) -> None:
        """The batch's state and noise arrays, shaped by the first sub-env's world."""
        world = episode.world
        b, n, periods = self.num_envs, episode.n, max(self.periods, 1)
        sim = world.simulator
        self._h, self._n_sub = sim.settings.rk4_step, sim._n_sub
        self._kernel = sim._compiled.kernel
        self._advance = kernels(self._kernel)[1]
        self._sampler = kernel_sampler(self._kernel)
        self._status = np.full(b, DONE, dtype=np.int64)
        self._k = np.zeros(b, dtype=np.int64)
        self._xy, self._heading = np.zeros((b, n, 2)), np.zeros((b, n))
        self._flow = np.zeros((b, n, 2))
        self._t, self._t0, self._period = np.zeros(b), np.zeros(b), np.zeros(b)
        self._params = np.zeros((b, len(sim._compiled.params)))
        self._box = np.zeros((b, 4))
        self._periods = np.full(b, self.periods, dtype=np.int64)
        self._commands = np.zeros((b, periods, n, 2))
        """Each sub-env's commands so far, as given (to run it again on the stepper)."""
        self._r_command = np.zeros((b, periods, n, 2))
        self._r_saturated = np.zeros((b, periods, n), dtype=bool)
        noise = draw_noise([world], np.array([periods]), self._n_sub)
        self._noise = {key: np.zeros((b, *value.shape[1:]), dtype=value.dtype)
                       for key, value in noise.items()}
        self._stepper_of: list[Episode | None] = [None] * b
        """A sub-env run again on the stepper (its episode's last step), else None."""

    def _start(self, i: int, world) -> dict[str, np.ndarray]:
        """Sub-env ``i`` on a fresh ``world``: its state, its drawn noise, the first
        observation (``Stepper.reset``: the start poses at t = 0, sensed)."""
        sim = world.simulator
        self._stepper_of[i] = None
        poses = np.asarray(world.initial_poses, dtype=float)
        self._xy[i], self._heading[i] = poses[:, :2], poses[:, 2]
        self._t[i] = self._t0[i] = 0.0
        self._period[i] = sim.control_period
        self._params[i] = sim._compiled.params
        box = world.flow.domain
        self._box[i] = (box.xmin, box.xmax, box.ymin, box.ymax)
        self._k[i] = 0
        self._status[i] = RUNNING if self.periods else DONE
        noise = draw_noise([world], np.array([max(self.periods, 1)]), self._n_sub)
        for key, value in noise.items():
            self._noise[key][i] = value[0]
        flow = self._sampler(self._params[i], 0.0, np.ascontiguousarray(self._xy[i]))
        if self._noise["measured_on"][i]:  # FlowProbe.measure, the first period
            flow = flow + self._noise["measured"][i, 0]
        self._flow[i] = flow
        return self._sensed(i, 0)

    def _sensed(self, i: int, k: int) -> dict[str, np.ndarray]:
        """Sub-env ``i``'s observation of period ``k`` (``TruthLocalizer.observe`` with the
        drawn noise, then ``Episode.observe``)."""
        episode, noise = self.episodes[i], self._noise
        pose = np.column_stack([self._xy[i], self._heading[i]])
        if noise["seen_on"][i]:
            pose[:, :2] += noise["seen"][i, k]
        if noise["turned_on"][i]:
            pose[:, 2] += noise["turned"][i, k]
        n, t = episode.n, float(self._t[i])
        reading = LocalizerReading(pose, np.full(n, t), np.ones(n, dtype=bool),
                                   np.zeros(n, dtype=bool))
        teams = len(episode.teams)
        return episode.observe(Sensing(t, reading, self._flow[i].copy(), [None] * teams))

    def _step_compiled(self, commands: dict[int, np.ndarray]) -> dict[int, Outcome]:
        if any(self.episodes[i].world is None for i in commands):
            raise ResetNeeded("step() before reset(): call reset() to start an episode")
        held = {i: self.episodes[i].held(command) for i, command in commands.items()}
        speed = np.zeros(self._heading.shape)
        course = np.zeros(self._heading.shape)
        saturated = np.zeros(self._heading.shape, dtype=bool)
        for i, (v, theta, cut) in held.items():
            speed[i], course[i], saturated[i] = v, theta, cut
            self._commands[i, self._k[i]] = commands[i]
        through = np.empty_like(self._xy)  # KinematicSimulator._drift_and_noise
        np.multiply(speed, np.cos(course), out=through[..., 0])
        np.multiply(speed, np.sin(course), out=through[..., 1])
        noise, status = self._noise, self._status
        for k in sorted({int(self._k[i]) for i in commands}):  # after resets, several periods
            group = np.zeros(self.num_envs, dtype=bool)
            group[[i for i in commands if self._k[i] == k]] = True
            status_k = np.where(group, status, DONE)
            self._advance(k, status_k, self._periods, self._t, self._t0, self._period,
                          self._xy, self._heading, self._flow, self._params, self._box, speed,
                          course, through, saturated, self._h, self._n_sub, self._r_command,
                          self._r_saturated, noise["felt"], noise["felt_on"],
                          noise["measured"], noise["measured_on"])
            status[group] = status_k[group]
        outcomes = {}
        for i in commands:
            k = self._k[i] = self._k[i] + 1
            episode = self.episodes[i]
            if status[i] not in (RUNNING, DONE):  # left the domain or met no flow
                outcomes[i] = self._on_the_stepper(i)
                continue
            done = status[i] == DONE
            if not done:
                self._obs[i] = self._view(self._sensed(i, k))
            t = self._t0[i] + k * self._period[i]  # KinematicSimulator.t
            outcome = episode.score(float(t), self._true_pose(i), [], done, "completed")
            episode.ended = ("terminated" if outcome.terminated else
                             "truncated" if outcome.truncated else None)
            outcomes[i] = outcome
        return outcomes

    def _on_the_stepper(self, i: int) -> Outcome:
        """Sub-env ``i``'s episode run again on the stepper, from its seed with its commands
        so far: the outcome of its last step (the run's own status and faults)."""
        episode = self.episodes[i]
        self._obs[i] = self._view(episode.reset(self._seeds[i]))
        self._stepper_of[i] = episode
        for k in range(int(self._k[i])):
            obs, outcome = episode.step(self._commands[i, k])
            self._obs[i] = self._view(obs)
        return outcome

    def close_extras(self, **kwargs) -> None:
        for episode in self.episodes:
            episode.close()
