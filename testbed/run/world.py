"""A scenario made concrete: flow, ground truth, simulator, sensors and teams.

Seeds: one ``numpy.random.SeedSequence(seed)`` is split into one stream per
consumer (environmental noise, measurement noise, localizer, radio), so a run is
repeatable bit for bit and changing one noise does not reshuffle another.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.strategies import make_strategy
from robots.team import TeamStrategy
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

__all__ = ["World", "build_flow", "build_world", "initial_poses"]

STREAMS = ("environmental", "measurement", "localizer", "radio")


@dataclass
class World:
    scenario: Scenario
    flow: Flow
    truth: Truth
    simulator: Simulator
    localizer: Localizer
    probe: FlowProbe
    strategies: list[TeamStrategy]
    initial_poses: np.ndarray
    d_min: float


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
    """(N, 3) start poses, teams ordered L, C, R; headings along the local flow.

    Assumption 1: C at the point of the truth nearest each start point, L and
    R at d_min on either side along its normal (L on the negative side); a
    straddle chain spreads its trackers along the truth (``testbed.run.start``).
    """
    d_min = strategy.params.d_min
    if getattr(strategy, "team_size", 3) != 3:
        xy = chain_start(scn, truth, strategy.params)
    elif scn.start.kind == "explicit":
        xy = np.array(scn.start.positions, dtype=float)
    else:
        rows = []
        for point in scn.start.points:
            c, normal = truth.anchor(np.asarray(point, dtype=float))
            rows += [c - d_min * normal, c, c + d_min * normal]
        xy = np.array(rows)
    uv = flow.velocity(0.0, xy)
    return np.column_stack([xy, np.arctan2(uv[:, 1], uv[:, 0])])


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
    n_teams = len(scn.start.points) if scn.start.kind == "assumption1" else \
        len(scn.start.positions) // 3
    try:
        strategies = [make_strategy(scn.strategy, scn.strategy_params) for _ in range(n_teams)]
    except ValueError as err:
        raise UsageError(f"{scn.source}: [strategy] {err}") from None
    d_min = strategies[0].params.d_min
    truth = build_truth(scn, flow)
    loc = scn.localizer
    probe = FlowProbe(flow, scn.noise.measurement, scn.control_period, streams["measurement"])
    team_size = getattr(strategies[0], "team_size", 3)
    poses = initial_poses(scn, truth, flow, strategies[0])
    if loc.mode == "truth":
        localizer = TruthLocalizer(loc.position_sigma, loc.heading_sigma, loc.latency,
                                   loc.dropout, loc.lost_after, streams["localizer"])
    else:
        from testbed.cameras.build import make_camera_localizer  # cv2 only when asked for

        localizer = make_camera_localizer(scn, len(poses), streams["localizer"])
    simulator = _simulator(scn, flow, len(poses), streams["environmental"])
    if not scn.radio.perfect:
        strategies = link_teams(scn.radio, lambda: make_strategy(scn.strategy, scn.strategy_params),
                                len(strategies), team_size, streams["radio"], simulator)
    return World(scn, flow, truth, simulator, localizer, probe, strategies, poses, d_min)
