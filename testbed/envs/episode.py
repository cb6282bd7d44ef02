"""One episode of a scenario for a learning agent: the run's own control loop
(``testbed.run.runner.Stepper``) with the agent's (V, theta) in place of the onboard software,
what the robots measure as observations, and rewards from the truth (docs/envs.md).

Both environments (``testbed.envs.team``, ``testbed.envs.parallel``) are views of this one
``Episode``: the team env sees every robot at once, the parallel env one robot per agent.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import replace

import gymnasium
import numpy as np

from robots.trackers import make_team
from testbed.envs import rows
from testbed.envs.rows import Outcome
from testbed.envs.spaces import observation_bounds
from testbed.errors import placed
from testbed.run.runner import Sensing, Stepper
from testbed.run.world import SeedFreeWorld, World, build_world, seed_free_world
from testbed.settings.scenario import Scenario, build_flow, load_scenario, override_list
from testbed.settings.starts import STARTS
from testbed.sim.backends import BACKENDS

__all__ = ["END_ON", "RENDER_VIEWS", "Episode", "Outcome", "ResetNeeded"]

END_ON = ("straddle_loss", "faults")
"""What may end an episode early besides a robot leaving the flow's domain (which always
does): the loss of any triple's straddle, any fault (``summary.json``'s kinds)."""
RENDER_VIEWS = ("topdown", "camera")
"""``render()``'s frames: a top-down map drawn like ``trajectories.png``, or what the overhead
camera that sees the most robots sees (the arena only; the planar renderer of
``testbed.cameras``)."""


class ResetNeeded(gymnasium.error.ResetNeeded, RuntimeError):
    """``step`` before ``reset``, or after the episode was terminated or truncated: Gymnasium's
    own error for a step out of order (what its order-enforcing wrapper raises), and a
    RuntimeError (docs/envs.md "Endings")."""


class Episode:
    """A scenario run period by period under an agent's commands (module docstring).

    scenario: a shipped scenario's name or a scenario file, with ``overrides`` as ``--set``
    takes them (one string ``"duration=5"``, or a list or tuple of them; anything else is a
    TypeError), validated once here; a ``Scenario`` is already resolved and takes none.
    ``reset(seed)`` builds a fresh world with the scenario's seed replaced (the same seed gives
    the same observations bit for bit), on the scenario's ``seed_free`` world, built at the
    first reset and kept (``testbed.run.world.SeedFreeWorld``: a reset builds only what the seed
    changes); ``step`` clips the commands to the robots' limits.
    ``bounds`` (``testbed.envs.spaces``) bound every observation, ``space`` is the team's Dict
    space, and ``clipped`` counts the observed values clipped into it this episode.
    """

    def __init__(self, scenario: str | Scenario, overrides: str | Sequence[str] = (),
                 end_on: Collection[str] = END_ON, render_view: str = "topdown",
                 render_mode: str | None = None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: allowed: None, 'rgb_array'")
        overrides = override_list(overrides)
        if isinstance(scenario, Scenario) and overrides:
            raise ValueError(f"overrides {overrides} with a Scenario, which is already resolved: "
                             "give its name or file with the overrides")
        self.scenario = (scenario if isinstance(scenario, Scenario) else
                         load_scenario(scenario, overrides, label="overrides"))
        unknown = sorted(set(end_on) - set(END_ON))
        if unknown:
            raise ValueError(f"end_on {unknown}: allowed: {', '.join(END_ON)}")
        if render_view not in RENDER_VIEWS:
            raise ValueError(f"render_view {render_view!r}: allowed: {', '.join(RENDER_VIEWS)}")
        if render_view == "camera" and not BACKENDS.get(self.scenario.backend).bodies:
            raise ValueError("render_view 'camera' needs backend 'pybullet' (the arena's "
                             "cameras); the kinematic backend renders 'topdown'")
        self.end_on, self.render_view = frozenset(end_on), render_view
        self.world: World | None = None
        self.seed_free: SeedFreeWorld | None = None
        """What every reset's world shares (``testbed.run.world.seed_free_world``), built at
        the first; the vector env's sub-envs share one."""
        self.triples: np.ndarray | None = None
        """(K, 3) the rows (left, tracker, right) of every triple (``World.triples``)."""
        self.stepper: Stepper | None = None
        self.ended: str | None = None
        """How the episode ended (``"terminated"``, ``"truncated"``), None while it runs."""
        self._renderer = None
        scn = self.scenario
        team = make_team(scn.strategy.name, scn.strategy.team, scn.strategy.tracker)
        self.team_size = team.size
        n_teams = STARTS.get(scn.start.kind).teams(scn.start, team.size)
        self.roles = team.roles * n_teams
        self.teams = [slice(i * team.size, (i + 1) * team.size) for i in range(n_teams)]
        self.top_speed = scn.strategy.team.top_speed
        self.n = len(self.roles)
        self.sensing: Sensing | None = None
        with placed(scn.origin):
            self.bounds = observation_bounds(scn, build_flow(scn))
        n, m = self.n, self.team_size
        self.space = self.bounds.space({"t": (1,), "pose": (n, 3), "flow": (n, 2), "stamp": (n,),
                                        "heard_position": (n, m, 2), "heard_flow": (n, m, 2),
                                        "heard_stamp": (n, m)})
        self.clipped = 0

    # --- the episode -------------------------------------------------------------------------

    def open(self, seed: int) -> World:
        """A fresh world of the scenario at ``seed``, its episode not started (``reset``
        starts it on the stepper; the vector env steps the world's side itself)."""
        self.close_world()
        scn = replace(self.scenario, seed=int(seed))
        if self.seed_free is None:
            self.seed_free = seed_free_world(scn)
        self.world = build_world(scn, self.seed_free)
        self.triples = self.world.triples
        self.ended = None
        self.clipped = 0
        return self.world

    def reset(self, seed: int) -> dict[str, np.ndarray]:
        """A fresh world of the scenario at ``seed``; the first period's observation."""
        self.stepper = Stepper(self.open(seed))
        self.sensing = self.stepper.reset()
        self._observation = self.observe(self.sensing)
        return self._observation

    def true_pose(self) -> np.ndarray:
        """(N, 3) the true poses now: for scoring and ``info``, never for the policy."""
        return self.world.simulator.poses()

    def require_running(self) -> None:
        """``ResetNeeded`` unless an episode is under way (reset, and neither terminated nor
        truncated since)."""
        if self.stepper is None:
            raise ResetNeeded("step() before reset(): call reset() to start an episode")
        if self.ended:
            raise ResetNeeded(f"step() after the episode was {self.ended} at t = "
                              f"{self.world.simulator.t:g}: call reset() to start a new one")

    def step(self, command: np.ndarray) -> tuple[dict[str, np.ndarray], Outcome]:
        """Hold ``command`` (N, 2) of (V, theta) for one control period. V is clipped to
        [0, top_speed] (``saturated`` where it was cut), theta to [-pi, pi]; NaN or inf is a
        ValueError. Returns the next observation (the last one again when the episode has
        ended: the run senses no further) and the period's ``Outcome``; once it has ended,
        a further step is ``ResetNeeded``."""
        self.require_running()
        speed, heading, saturated = self.held(command)
        self.sensing = self.stepper.step(speed, heading, saturated=saturated)
        if self.sensing is not None:
            self._observation = self.observe(self.sensing)
        outcome = self._outcome()
        self.ended = ("terminated" if outcome.terminated else
                      "truncated" if outcome.truncated else None)
        return self._observation, outcome

    def held(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(speed, heading, saturated) (N,) each that ``step`` holds for ``command`` (N, 2);
        ValueError for NaN or inf (``step``, ``rows.held``)."""
        command = np.asarray(command, dtype=float).reshape(1, self.n, 2)
        return tuple(value[0] for value in rows.held(command, self.top_speed))

    def _outcome(self) -> Outcome:
        stepper = self.stepper
        return self.score(np.array([self.world.simulator.t]), self.true_pose()[None],
                          [[f.as_dict() for f in stepper.new_faults]], np.array([stepper.done]),
                          [stepper.status], np.array([self.clipped])).row(0)

    def score(self, t: np.ndarray, true_pose: np.ndarray, faults: Sequence[list],
              done: np.ndarray, status: Sequence[str], clipped: np.ndarray) -> rows.Outcomes:
        """The ``Outcomes`` (``rows.score``) of R runs of this episode's scenario, at any seeds
        (its truth and triples do not depend on them), whose period ended at ``t`` (R,) with
        the robots at ``true_pose`` (R, N, 3), with their new ``faults``, whether each is
        ``done``, its ``status`` and the values ``clipped`` so far (R,)."""
        return rows.score(self.world.truth, self.triples, self.scenario.strategy.team.d_min,
                          self.end_on, t, true_pose, faults, done, status, clipped)

    def observe(self, sensing: Sensing) -> dict[str, np.ndarray]:
        """Every robot's observation (docs/envs.md "Observations", ``rows.observe``), team
        after team: ``t`` (1,), the localized ``pose`` (N, 3), the measured ``flow`` (N, 2) and
        ``stamp`` (N,), and what each robot holds of its own team's samples,
        ``heard_position``, ``heard_flow`` (N, n, 2) and ``heard_stamp`` (N, n), n the team's
        size: its own on the diagonal, a teammate's as the radio delivered it (zeros, stamp
        ``bounds.not_heard``, until it first arrives), everyone's at once where the radio is
        perfect; clipped into ``space`` (``testbed.envs.spaces``)."""
        reading = sensing.reading
        heard = [None if views is None else tuple(view[None] for view in views)
                 for views in sensing.heard]
        obs, clipped = rows.observe(self.bounds, self.space, self.teams, np.array([sensing.t]),
                                    np.asarray(reading.pose)[None],
                                    np.asarray(sensing.flow)[None],
                                    np.asarray(reading.stamp)[None], heard)
        self.clipped += int(clipped[0])
        return {key: value[0] for key, value in obs.items()}

    # --- frames ------------------------------------------------------------------------------

    def render(self) -> np.ndarray:
        """(H, W, 3) uint8: the ``render_view`` frame of the true state now."""
        if self.world is None:
            raise RuntimeError("call reset() before render()")
        if self.render_view == "camera":
            return self._camera_frame()
        return self._topdown_frame()

    def _topdown_frame(self) -> np.ndarray:
        from testbed.figures.plots import draw_tracks
        from testbed.figures.style import TRUTH_COLOUR, plt

        world = self.world
        t = world.simulator.t
        xy = np.concatenate([self.stepper.record().series["true_xy"],
                             world.simulator.poses()[None, :, :2]])
        fig, ax = plt.subplots(figsize=(4, 4), dpi=80)
        try:
            for line in world.truth.polylines(t):
                ax.plot(line[:, 0], line[:, 1], "-", color=TRUTH_COLOUR, lw=1.5)
            draw_tracks(ax, xy, self.roles)
            box = world.truth.window
            ax.set_xlim(box.xmin, box.xmax)
            ax.set_ylim(box.ymin, box.ymax)
            ax.set_aspect("equal")
            ax.set_title(f"{self.scenario.name}, t = {t:.2f}", fontsize=9)
            fig.canvas.draw()
            return np.array(fig.canvas.buffer_rgba())[..., :3]
        finally:
            plt.close(fig)

    def _camera_frame(self) -> np.ndarray:
        from testbed.cameras import camera_setup, make_renderer

        if self._renderer is None:
            scn = self.scenario
            with placed(scn.origin):
                setup = camera_setup(scn.cameras)
            self._cameras = setup.true_cameras
            # its own stream: drawing frames never changes the run's numbers
            self._renderer = make_renderer("planar", setup, self.n,
                                           np.random.default_rng(scn.seed))
        poses = self.world.simulator.poses()
        floor = np.column_stack([poses[:, :2], np.zeros(len(poses))])
        seen = [int(camera.sees(floor).sum()) for camera in self._cameras]
        frame = self._renderer.render(int(np.argmax(seen)), poses)
        return np.repeat(frame[..., None], 3, axis=2) if frame.ndim == 2 else frame

    def close_world(self) -> None:
        """Close the episode's world (its simulator and localizer); harmless twice."""
        if self.world is not None:
            self.world.close()
            self.world, self.stepper, self.sensing = None, None, None

    def close(self) -> None:
        """Close the world and the renderer."""
        self.close_world()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
