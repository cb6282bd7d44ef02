"""A scenario made concrete: flow, ground truth, simulator, sensors and teams.

Seeds: one ``numpy.random.SeedSequence(seed)`` is split into one stream per
consumer (environmental noise, measurement noise, localizer, radio), so a run is
repeatable bit for bit and changing one noise does not reshuffle another.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from robots.team import TeamSettings, TeamStrategy
from robots.trackers import available_trackers, make_team
from testbed.errors import UsageError
from testbed.flows import ScaledFlow, TimeReversed, make_flow
from testbed.flows.base import Flow, FlowError
from testbed.run.start import chain_start
from testbed.scoring.truth import Truth, build_truth
from testbed.sensors.localizer import Localizer, TruthLocalizer
from testbed.sensors.probe import FlowProbe
from testbed.sensors.radio import link_teams
from testbed.settings.scenario import Scenario
from testbed.sim.base import Simulator
from testbed.sim.kinematic import KinematicSimulator
from testbed.validation import Origins, build, fields_of, unknown_key_error

__all__ = ["World", "build_flow", "build_world", "initial_poses", "strategy_table", "team_settings"]

STREAMS = ("environmental", "measurement", "localizer", "radio")


@dataclass
class World:
    """Everything a run needs. The robots of all teams sit in one row, team after team, each
    team's robots in its own order (``TeamStrategy``); the properties below say where."""

    scenario: Scenario
    flow: Flow
    truth: Truth
    simulator: Simulator
    localizer: Localizer
    probe: FlowProbe
    strategies: list[TeamStrategy]
    initial_poses: np.ndarray
    d_min: float

    @property
    def teams(self) -> list[slice]:
        """Each team's rows among all robots."""
        rows, start = [], 0
        for strategy in self.strategies:
            rows.append(slice(start, start + strategy.size))
            start += strategy.size
        return rows

    @property
    def roles(self) -> tuple[str, ...]:
        """Every robot's role ("L", "C" or "R"; ``TeamStrategy.roles``), team after team."""
        return tuple(role for strategy in self.strategies for role in strategy.roles)

    @property
    def triples(self) -> np.ndarray:
        """(K, 3) the rows (left, tracker, right) of every triple of every team."""
        return np.array([[team.start + i for i in triple]
                         for team, strategy in zip(self.teams, self.strategies, strict=True)
                         for triple in strategy.triples], dtype=int).reshape(-1, 3)

    @property
    def trackers(self) -> np.ndarray:
        """(teams, k) the rows of every team's trackers, in chain order."""
        return np.array([[team.start + i for i in strategy.trackers]
                         for team, strategy in zip(self.teams, self.strategies, strict=True)],
                        dtype=int)


def build_flow(scn: Scenario) -> Flow:
    """The flow the robots live in: the named flow, mapped into the arena by the
    scenario's transform, and time-reversed when the unstable manifold is tracked."""
    try:
        flow = make_flow(scn.flow.slug, **scn.flow.params)
        if scn.flow.transform is not None:
            flow = ScaledFlow(flow, scn.flow.transform)
    except FlowError as err:
        raise UsageError(f"{scn.source}: [flow] {err}") from None
    return TimeReversed(flow) if scn.truth.manifold == "unstable" else flow


def initial_poses(scn: Scenario, truth: Truth, flow: Flow, strategy: TeamStrategy
                  ) -> np.ndarray:
    """(N x teams, 3) start poses, team after team, each in its own order; headings along the
    local flow.

    Explicit positions as given; otherwise one chain per start point (``testbed.run.start``:
    Assumption 1, the paper's start for a team of three).
    """
    if scn.start.kind == "explicit":
        xy = np.array(scn.start.positions, dtype=float)
    else:
        xy = chain_start(scn, truth, strategy.size, strategy.settings.d_min)
    uv = flow.velocity(0.0, xy)
    return np.column_stack([xy, np.arctan2(uv[:, 1], uv[:, 0])])


def team_settings(name: str, table: Mapping[str, Any], origins: Origins
                  ) -> tuple[TeamSettings, Any]:
    """The ``[strategy]`` table (without ``name``) as the team's and tracker ``name``'s
    settings, split by field name, with the tracker's team defaults; UsageError naming the key.

    A key that only another tracker reads is left out for now, so that switching the tracker
    (``--set strategy.name=...``, ``testbed compare``) keeps working on a scenario written for
    another one; the scenario loader will drop (and list) such keys when it validates
    ``[strategy]`` itself.
    """
    trackers = available_trackers()
    spec = trackers.get(name)
    if spec is None:
        raise UsageError(f"{origins.of('strategy.name')}: key 'strategy.name': {name!r} is not "
                         f"one of {', '.join(map(repr, trackers))}")
    team_keys, own = fields_of(TeamSettings), fields_of(spec.settings)
    others = {key for other in trackers.values() for key in fields_of(other.settings)}
    for key in table:
        if key not in team_keys and key not in own and key not in others:
            raise unknown_key_error("strategy", key, ["name", *team_keys, *own], origins,
                                    f" of tracker '{name}'")
    context = f" of tracker '{name}'"
    team = build(TeamSettings, {k: v for k, v in table.items() if k in team_keys}, "strategy",
                 origins, context=context, defaults=spec.team_defaults)
    tracker = build(spec.settings, {k: v for k, v in table.items() if k in own}, "strategy",
                    origins, context=context)
    return team, tracker


def strategy_table(strategy: TeamStrategy) -> dict[str, Any]:
    """The team's and its tracker's settings, field by field, as a ``[strategy]`` table
    (without ``name``) that ``team_settings`` reads back to the same settings."""
    return {**asdict(strategy.settings), **asdict(strategy.tracker_settings)}


ARENA_KEYS = ("physics_rate", "drive_rate", "solver_iterations", "gui")
"""Settings of the ``[arena]`` table, fields of ``PyBulletSimulator``."""


def _simulator(scn: Scenario, flow: Flow, n_robots: int, rng: np.random.Generator
               ) -> Simulator:
    if scn.backend == "kinematic":
        try:
            return KinematicSimulator(flow, scn.control_period, scn.rk4_step,
                                      scn.noise.environmental, rng)
        except ValueError as err:
            raise UsageError(f"{scn.source}: [kinematic] {err}") from None
    unknown = sorted(set(scn.arena) - set(ARENA_KEYS))
    if unknown:
        raise UsageError(f"{scn.source}: key 'arena.{unknown[0]}': unknown key; allowed keys "
                         f"here: {', '.join(ARENA_KEYS)}")
    if scn.noise.environmental > 0:
        raise UsageError(f"{scn.source}: key 'noise.environmental': the pybullet backend has "
                         "no environmental noise (the robots emulate the current); use 0")
    from testbed.sim.pybullet_sim import PyBulletSimulator  # pybullet only when asked for

    try:
        return PyBulletSimulator(flow, n_robots, control_period=scn.control_period,
                                 **scn.arena)
    except (ValueError, TypeError) as err:
        raise UsageError(f"{scn.source}: [arena] {err}") from None


def build_world(scn: Scenario) -> World:
    flow = build_flow(scn)
    streams = dict(zip(STREAMS, (np.random.default_rng(s) for s in
                                 np.random.SeedSequence(scn.seed).spawn(len(STREAMS))),
                       strict=True))
    team, tracker = team_settings(scn.strategy, scn.strategy_params, Origins(scn.source))

    def make() -> TeamStrategy:
        return make_team(scn.strategy, team, tracker)

    if scn.start.kind == "assumption1":
        n_teams = len(scn.start.points)
    elif len(scn.start.positions) % team.robots:
        raise UsageError(f"{scn.source}: key 'start.positions': explicit starts need "
                         f"{team.robots} [x, y] per team (strategy.robots)")
    else:
        n_teams = len(scn.start.positions) // team.robots
    strategies = [make() for _ in range(n_teams)]
    truth = build_truth(scn, flow)
    loc = scn.localizer
    probe = FlowProbe(flow, scn.noise.measurement, scn.control_period, streams["measurement"])
    poses = initial_poses(scn, truth, flow, strategies[0])
    if loc.mode == "truth":
        localizer = TruthLocalizer(loc.position_sigma, loc.heading_sigma, loc.latency,
                                   loc.dropout, loc.lost_after, streams["localizer"])
    else:
        from testbed.cameras.build import make_camera_localizer  # cv2 only when asked for

        localizer = make_camera_localizer(scn, len(poses), streams["localizer"])
    simulator = _simulator(scn, flow, len(poses), streams["environmental"])
    if not scn.radio.perfect:
        strategies = link_teams(scn.radio, make, len(strategies), streams["radio"], simulator)
    return World(scn, flow, truth, simulator, localizer, probe, strategies, poses, team.d_min)
