"""``gym.make_vec("lcs_testbed/Team-v0", num_envs=B)``: B teams of one scenario as one
Gymnasium vector environment, each sub-environment the team env (``testbed.envs.team``: its
spaces, seeds, rewards, endings and infos), the whole batch stepped in one call
(docs/envs.md "Vector environment"). Autoreset is Gymnasium's default, the next step.

Where the world side of the scenario is in the compiled batch's case (kinematic with a compiled
flow kernel, perfect radios, the truth localizer without latency or dropout:
``testbed.run.compiled_batch.world_not_compiled_because``), a step is the batch's arrays
throughout: the commands held (``rows.held``), the compiled ``advance`` over the batch axis, each
sub-env at its own period (the integration, the domain check and the next period's measured
flow, ``testbed.run.compiled_batch.kernels``), with each run's noise drawn ahead from copies of
its own streams (``draw_noise``); then the localized poses, the observations clipped into their
space (``rows.observe``), the truth's sides and distances of every sub-env in one call each and
the rewards and endings (``rows.score``), the infos by columns: the team env's own functions,
which it calls with one row. A sub-env whose robot leaves the domain or meets no flow is run
again on the stepper from its seed with the commands it was given (its status and faults are
the run's own). Any other scenario steps each sub-env's ``Episode``. Either way every sub-env is
bit for bit the team env given the same seeds and actions (tests/testbed/envs/test_vector.py).
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from testbed.envs import rows
from testbed.envs.episode import END_ON, Episode, ResetNeeded
from testbed.envs.rows import Outcome
from testbed.envs.spaces import ACTIONS, OBSERVATIONS, ActionScale, check_choice
from testbed.run.compiled_batch import (
    DONE,
    RUNNING,
    draw_noise,
    kernels,
    world_not_compiled_because,
)
from testbed.run.runner import control_periods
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
        self._obs = {key: np.zeros((num_envs, *box.shape))
                     for key, box in self.dict_space.spaces.items()}
        """Every sub-env's Dict observation now, a row each."""
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._seeded = [False] * num_envs
        self._seeds = [0] * num_envs
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self.max_episode_steps = max_episode_steps
        self._elapsed = np.zeros(num_envs, dtype=np.int64)
        self.why_not = world_not_compiled_because(first.open(first.scenario.seed))
        for episode in self.episodes[1:]:  # one truth and flow for all (Episode.seed_free)
            episode.seed_free = first.seed_free
        self.compiled = self.why_not is None
        self._alone = np.full(num_envs, not self.compiled)
        """The sub-envs each on its own stepper: all of them outside the compiled case, else
        those run again there (``_on_the_stepper``) until they reset."""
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
        if self.compiled:
            self._sense(np.arange(self.num_envs))
        self._autoreset[:] = False
        return self._batched(), infos

    def _reset_one(self, i: int, seed: int | None) -> dict:
        """Sub-env ``i`` reset (its observation sensed by the caller on the compiled side)."""
        run_seed = self._seeds[i] = self._run_seed(i, seed)
        self._elapsed[i] = 0
        episode = self.episodes[i]
        if self.compiled:
            self._start(i, episode.open(run_seed))
        else:
            self._set_obs(i, episode.reset(run_seed))
        return {"seed": run_seed, "roles": episode.roles, "true_pose": self._true_pose(i)}

    def _set_obs(self, i: int, obs: dict[str, np.ndarray]) -> None:
        for key, value in obs.items():
            self._obs[key][i] = value

    def _batched(self):
        """The batch's observations, the team env's of each sub-env in a row: the Dict's keys,
        or each row flattened as ``gymnasium.spaces.flatten`` flattens the Dict."""
        if self._flat:
            return np.concatenate([value.reshape(self.num_envs, -1)
                                   for value in self._obs.values()], axis=1)
        return {key: value.copy() for key, value in self._obs.items()}

    def _true_pose(self, i: int) -> np.ndarray:
        if not self._alone[i]:
            return np.column_stack([self._xy[i], self._heading[i]])
        return self.episodes[i].true_pose()

    # --- steps ----------------------------------------------------------------------------------

    def step(self, actions):
        """One control period of every sub-env (a sub-env that ended the step before is reset
        instead: reward 0, neither terminated nor truncated, its reset info)."""
        commands = self._scale.command(np.asarray(actions, dtype=float))
        resetting = np.flatnonzero(self._autoreset)
        stepping = np.flatnonzero(~self._autoreset)
        if self.compiled and any(self.episodes[i].world is None for i in stepping):
            raise ResetNeeded("step() before reset(): call reset() to start an episode")
        rows.check_finite(commands[stepping])  # before any sub-env moves: none half-stepped
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        reset_infos = {i: self._reset_one(i, None) for i in resetting.tolist()}
        alone = self._alone[stepping]
        outcomes = {}
        for i in stepping[alone].tolist():  # the sub-envs on the stepper, one by one
            obs, outcomes[i] = self.episodes[i].step(commands[i])
            self._set_obs(i, obs)
        scored, batch = np.zeros(0, dtype=np.int64), None
        if self.compiled:
            self._sense(resetting)
            scored, batch, moved = self._step_compiled(stepping[~alone], commands)
            outcomes.update(moved)
        for i, outcome in outcomes.items():
            rewards[i], terminated[i], truncated[i] = (outcome.reward, outcome.terminated,
                                                       outcome.truncated)
        if batch is not None:
            rewards[scored], terminated[scored], truncated[scored] = (
                batch.reward, batch.terminated, batch.truncated)
        self._elapsed[stepping] += 1
        if self.max_episode_steps is not None:  # TimeLimit's rule
            truncated[stepping] |= self._elapsed[stepping] >= self.max_episode_steps
        infos: dict = {}
        kinds = sorted((int(subs[0]), kind) for subs, kind in ((resetting, "reset"),
                                                               (stepping, "step")) if len(subs))
        for _, kind in kinds:  # the keys in the order SyncVectorEnv meets them
            if kind == "reset":
                for i, info in reset_infos.items():
                    infos = self._add_info(infos, info, i)
                continue
            for i in sorted(outcomes):
                infos = self._add_info(infos, outcomes[i].info, i)
            if len(scored):
                infos = self._add_rows(infos, scored, batch)
        self._autoreset = terminated | truncated
        return self._batched(), rewards, terminated, truncated, infos

    def _add_rows(self, infos: dict, subs: np.ndarray, batch: rows.Outcomes) -> dict:
        """``infos`` with the infos of sub-envs ``subs`` added from ``batch``'s columns:
        the first through ``VectorEnv._add_info`` (its arrays and masks), the others into
        them."""
        infos = self._add_info(infos, batch.info_of(0), int(subs[0]))
        for key, column in batch.info.items():
            array = infos[key]
            if array.dtype == object:
                for i, value in zip(subs.tolist(), column, strict=True):
                    array[i] = value
            else:
                array[subs] = column
            infos[f"_{key}"][subs] = True
        return infos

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
        self._clipped = np.zeros(b, dtype=np.int64)
        """Each sub-env's values clipped into the space this episode (``Episode.clipped``)."""
        noise = draw_noise([world], np.array([periods]), self._n_sub)
        self._noise = {key: np.zeros((b, *value.shape[1:]), dtype=value.dtype)
                       for key, value in noise.items()}

    def _start(self, i: int, world) -> None:
        """Sub-env ``i`` on a fresh ``world``: its state, its drawn noise, the first period's
        measured flow (``Stepper.reset``: the start poses at t = 0; ``_sense`` senses them)."""
        sim = world.simulator
        self._alone[i] = False
        poses = np.asarray(world.initial_poses, dtype=float)
        self._xy[i], self._heading[i] = poses[:, :2], poses[:, 2]
        self._t[i] = self._t0[i] = 0.0
        self._period[i] = sim.control_period
        self._params[i] = sim._compiled.params
        box = world.flow.domain
        self._box[i] = (box.xmin, box.xmax, box.ymin, box.ymax)
        self._k[i] = 0
        self._clipped[i] = 0
        self._status[i] = RUNNING if self.periods else DONE
        noise = draw_noise([world], np.array([max(self.periods, 1)]), self._n_sub)
        for key, value in noise.items():
            self._noise[key][i] = value[0]
        flow = self._sampler(self._params[i], 0.0, np.ascontiguousarray(self._xy[i]))
        if self._noise["measured_on"][i]:  # FlowProbe.measure, the first period
            flow = flow + self._noise["measured"][i, 0]
        self._flow[i] = flow

    def _sense(self, subs: np.ndarray) -> None:
        """The observations of sub-envs ``subs`` at their periods now, all at once
        (``TruthLocalizer.observe`` with the drawn noise, then ``rows.observe`` as
        ``Episode.observe``), into the batch's; their clipped values counted."""
        if not len(subs):
            return
        episode, noise, k = self.episodes[0], self._noise, self._k[subs]
        pose = np.concatenate([self._xy[subs], self._heading[subs, :, None]], axis=2)
        if (seen := noise["seen_on"][subs]).any():
            pose[seen, :, :2] += noise["seen"][subs[seen], k[seen]]
        if (turned := noise["turned_on"][subs]).any():
            pose[turned, :, 2] += noise["turned"][subs[turned], k[turned]]
        t = self._t[subs]
        stamp = np.repeat(t[:, None], episode.n, axis=1)
        obs, clipped = rows.observe(episode.bounds, episode.space, episode.teams, t, pose,
                                    self._flow[subs], stamp, [None] * len(episode.teams))
        for key, value in obs.items():
            self._obs[key][subs] = value
        self._clipped[subs] += clipped

    def _step_compiled(self, subs: np.ndarray, commands: np.ndarray
                       ) -> tuple[np.ndarray, rows.Outcomes | None, dict[int, Outcome]]:
        """One period of sub-envs ``subs`` on the compiled world side, ``commands`` (B, N, 2)
        given: the sub-envs scored together and their ``Outcomes``, and the outcome of each
        sub-env that left the compiled case, run again on the stepper."""
        if not len(subs):
            return subs, None, {}
        speed = np.zeros(self._heading.shape)
        course = np.zeros(self._heading.shape)
        saturated = np.zeros(self._heading.shape, dtype=bool)
        speed[subs], course[subs], saturated[subs] = rows.held(commands[subs],
                                                               self.episodes[0].top_speed)
        self._commands[subs, self._k[subs]] = commands[subs]
        through = np.empty_like(self._xy)  # KinematicSimulator._drift_and_noise
        np.multiply(speed, np.cos(course), out=through[..., 0])
        np.multiply(speed, np.sin(course), out=through[..., 1])
        noise = self._noise
        status = np.full(self.num_envs, DONE, dtype=np.int64)
        status[subs] = self._status[subs]
        self._advance(self._k, status, self._periods, self._t, self._t0, self._period,
                      self._xy, self._heading, self._flow, self._params, self._box, speed,
                      course, through, saturated, self._h, self._n_sub, self._r_command,
                      self._r_saturated, noise["felt"], noise["felt_on"], noise["measured"],
                      noise["measured_on"])
        self._status[subs] = status[subs]
        self._k[subs] += 1
        inside = (status[subs] == RUNNING) | (status[subs] == DONE)
        moved = {i: self._on_the_stepper(i) for i in subs[~inside].tolist()}  # left the domain
        kept = subs[inside]  # or met no flow
        if not len(kept):
            return kept, None, moved
        done = self._status[kept] == DONE
        self._sense(kept[~done])
        t = self._t0[kept] + self._k[kept] * self._period[kept]  # KinematicSimulator.t
        true_pose = np.concatenate([self._xy[kept], self._heading[kept, :, None]], axis=2)
        batch = self.episodes[int(kept[0])].score(t, true_pose, [[] for _ in kept], done,
                                                  ["completed"] * len(kept),
                                                  self._clipped[kept])
        return kept, batch, moved

    def _on_the_stepper(self, i: int) -> Outcome:
        """Sub-env ``i``'s episode run again on the stepper, from its seed with its commands
        so far: the outcome of its last step (the run's own status and faults)."""
        episode = self.episodes[i]
        self._set_obs(i, episode.reset(self._seeds[i]))
        self._alone[i] = True
        for k in range(int(self._k[i])):
            obs, outcome = episode.step(self._commands[i, k])
            self._set_obs(i, obs)
        return outcome

    def close_extras(self, **kwargs) -> None:
        for episode in self.episodes:
            episode.close()
