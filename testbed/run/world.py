"""A scenario made concrete: flow, ground truth, simulator, sensors, radio and teams.

Seeds: one ``numpy.random.SeedSequence(seed)`` is split into one stream per consumer
(environmental noise, measurement noise, localizer, radio), so a run is repeatable bit for bit
and changing one noise does not reshuffle another (docs/design.md "Seeds").

The world owns what it builds: it is a context manager that closes the simulator and the
localizer (with any renderer it holds) when the block ends, on success and on error
(docs/design.md "A run has one owner").

Only those streams read the seed: the flow, its truth, the start moves and the start poses are
the same at every seed (``SeedFreeWorld``), built once and shared, read only, by the worlds of
one scenario at many seeds (an env's resets, a batch of seeds; docs/design.md "Seeds").
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from robots.team import TeamStrategy
from robots.team.decentralized import DecentralizedTeam, StaleHandling
from robots.team.search import SearchingTeam
from robots.trackers import make_team
from testbed.cameras.localizer_modes import LOCALIZERS
from testbed.errors import StartError, placed
from testbed.flows.base import Box, Flow, FlowError
from testbed.groundtruth.truth import Truth, TruthContext
from testbed.groundtruth.truths import build_truth
from testbed.run.robot_loss import Disabled
from testbed.run.start import StartMove, chain_positions, check_start, start_moves
from testbed.sensors.localizer import Localizer
from testbed.sensors.probe import FlowProbe
from testbed.sensors.radio import RadioChannel
from testbed.settings.scenario import Scenario, build_flow
from testbed.settings.starts import STARTS
from testbed.sim.backends import BACKENDS
from testbed.sim.base import Simulator

__all__ = ["SeedFreeWorld", "SeedFreeWorlds", "World", "build_world", "initial_poses",
           "onboard_team", "random_streams", "scenario_truth", "seed_free_world", "team_count"]

STREAMS = ("environmental", "measurement", "localizer", "radio")


@dataclass
class World:
    """Everything a run needs. The robots of all teams sit in one row, team after team, each
    team's robots in its own order (``TeamStrategy``); the properties below say where.
    ``radios`` holds each team's channel, or None where the radio is perfect (the team then
    hears every sample at once)."""

    scenario: Scenario
    flow: Flow
    truth: Truth
    simulator: Simulator
    localizer: Localizer
    probe: FlowProbe
    strategies: list[TeamStrategy]
    radios: list[RadioChannel | None]
    initial_poses: np.ndarray
    start_moves: tuple[StartMove, ...] = ()
    """Each start point's move onto the truth (``testbed.run.start.start_moves``)."""

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the simulator and the localizer; closing twice is harmless."""
        try:
            self.simulator.close()
        finally:
            self.localizer.close()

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
    def disabled_at(self) -> np.ndarray:
        """(N,) the time each robot is disabled (``start.disable``, or lost on the bus:
        ``Disabled``), inf for the others: from then on it is out of its chain
        (``testbed.run.robot_loss``)."""
        at = np.full(len(self.initial_poses), np.inf)
        for team, strategy in zip(self.teams, self.strategies, strict=True):
            for robot, t in (strategy.at if isinstance(strategy, Disabled) else {}).items():
                at[team.start + robot] = t
        return at

    @property
    def trackers(self) -> np.ndarray:
        """(teams, k) the rows of every team's trackers, in chain order."""
        return np.array([[team.start + i for i in strategy.trackers]
                         for team, strategy in zip(self.teams, self.strategies, strict=True)],
                        dtype=int)


def initial_poses(scn: Scenario, truth: Truth, flow: Flow, robots: int) -> np.ndarray:
    """(N x teams, 3) start poses, team after team, each in its own order; headings along the
    local flow.

    The start kind places them (``testbed.settings.starts``): explicit positions as given, or
    one chain of ``robots`` per start point (``testbed.run.start``: Assumption 1, the paper's
    start for a team of three). A start no run could score is refused first (``check_start``).
    """
    d_min = scn.strategy.team.d_min

    def place(point, spacing: float) -> np.ndarray:
        return chain_positions(truth, point, robots, spacing, d_min)

    xy = STARTS.get(scn.start.kind).build(scn.start, place)
    check_start(scn, flow, xy)
    uv = flow.velocity(0.0, xy)
    return np.column_stack([xy, np.arctan2(uv[:, 1], uv[:, 0])])


def _simulator(scn: Scenario, flow: Flow, n_robots: int, rng: np.random.Generator
               ) -> Simulator:
    backend = BACKENDS.get(scn.backend)
    return backend.build(scn.backend_settings, flow, n_robots, scn.control_period,
                         scn.noise.environmental, rng)


def _localizer(scn: Scenario, n_robots: int, rng: np.random.Generator) -> Localizer:
    return LOCALIZERS.get(scn.localizer.mode).build(scn.localizer, scn.cameras, n_robots, rng)


def scenario_truth(scn: Scenario, flow: Flow) -> Truth:
    """The truth ``scn`` names, for the flow its robots live in (``build_flow``: already
    time-reversed for an unstable manifold, whose stable manifold it then is)."""
    start = STARTS.get(scn.start.kind).trace_point(scn.start)
    inputs = repr((scn.flow, sorted((k, f.sha256) for k, f in scn.data_files.items())))
    return build_truth(scn.truth, TruthContext(flow, scn.flow.slug, start, scn.duration,
                                               scn.strategy.team.d_min, inputs))


def team_count(scn: Scenario) -> int:
    """How many teams the scenario's start makes, each of ``strategy.robots`` robots."""
    return STARTS.get(scn.start.kind).teams(scn.start, scn.strategy.team.robots)


def random_streams(seed: int) -> dict[str, np.random.Generator]:
    """One random stream per consumer of ``STREAMS``, split from ``seed`` (module docstring)."""
    return dict(zip(STREAMS, (np.random.default_rng(s) for s in
                              np.random.SeedSequence(seed).spawn(len(STREAMS))), strict=True))


def _teams(scn: Scenario, rng: np.random.Generator, domain: Box
           ) -> tuple[list[TeamStrategy], list[RadioChannel | None]]:
    """Each team's onboard software, built once, and its radio channel. Behind an imperfect
    radio every robot runs its own copy on what it heard (``DecentralizedTeam``)."""
    teams = [onboard_team(scn, domain) for _ in range(team_count(scn))]
    if scn.radio.perfect:
        return _disabled(scn, teams), [None] * len(teams)
    if getattr(scn.start, "disable", None):
        raise StartError("disabling a robot needs the perfect radio (the default [radio])",
                         key="start.disable")
    return teams, [RadioChannel(scn.radio, t.size, rng) for t in teams]


def onboard_team(scn: Scenario, domain: Box | None = None) -> TeamStrategy:
    """One team's onboard software as ``scn`` says it, fresh: its strategy, and behind an
    imperfect radio one copy of it per robot (``DecentralizedTeam``). A searching team knows
    its tank's walls: ``domain``, the flow's (built from ``scn`` when not given)."""
    strategy = scn.strategy
    searches = STARTS.get(scn.start.kind).searches
    if searches and strategy.team.robots != 3:
        raise StartError(f"a search start needs strategy.robots = 3 (got "
                         f"{strategy.team.robots})", key="start.kind")
    box = (domain or build_flow(scn).domain) if searches else None

    def chain() -> TeamStrategy:
        return make_team(strategy.name, strategy.team, strategy.tracker)

    def team() -> TeamStrategy:
        if box is None:
            return chain()
        give_up = scn.start.give_up if scn.start.give_up is not None else scn.duration
        return SearchingTeam(chain, give_up, (box.xmin, box.xmax, box.ymin, box.ymax))

    if scn.radio.perfect:
        return team()
    return DecentralizedTeam(team, StaleHandling(scn.radio.coping, scn.radio.hold_after))


def _disabled(scn: Scenario, teams: list[TeamStrategy]) -> list[TeamStrategy]:
    """The teams with the robots of ``start.disable`` disabled at their times (``Disabled``);
    a robot index beyond the teams is a StartError."""
    pairs = getattr(scn.start, "disable", None) or ()
    if not pairs:
        return teams
    n = teams[0].size
    at: list[dict[int, float]] = [{} for _ in teams]
    for robot, t in pairs:
        if not 0 <= robot < n * len(teams):
            raise StartError(f"robot {robot} is not one of the {n * len(teams)} robots "
                             f"(0 ... {n * len(teams) - 1})", key="start.disable")
        at[robot // n][robot % n] = t
    return [Disabled(team, a) if a else team for team, a in zip(teams, at, strict=True)]


def _check_time_span(scn: Scenario, flow: Flow) -> None:
    """Refuse a run longer than the flow's data: a gridded flow (``extrapolate = "error"``)
    asked at the run's first and last time names the time and the grid's span."""
    box = flow.domain
    centre = np.array([[(box.xmin + box.xmax) / 2, (box.ymin + box.ymax) / 2]] * 2)
    try:
        flow.velocity(np.array([0.0, scn.duration]), centre)
    except FlowError as err:
        raise FlowError(f"the run's time [0, {scn.duration:g}] is not covered by the flow "
                        f"(key 'duration'): {err}", where=scn.origin("duration")) from None


@dataclass(frozen=True)
class SeedFreeWorld:
    """What a world of ``scenario`` is at every seed (module docstring): its ``flow``, its
    ``truth``, each start point's move onto it and the (N x teams, 3) start poses (read only).
    Built by ``seed_free_world``; ``build_world`` takes it for any scenario that differs from
    ``scenario`` in its seed alone (``fits``)."""

    scenario: Scenario
    flow: Flow
    truth: Truth
    start_moves: tuple[StartMove, ...]
    initial_poses: np.ndarray

    def fits(self, scn: Scenario) -> bool:
        """Whether ``scn`` is this one's scenario but for its seed."""
        return scn is self.scenario or replace(scn, seed=self.scenario.seed) == self.scenario


def seed_free_world(scn: Scenario) -> SeedFreeWorld:
    """The ``SeedFreeWorld`` of ``scn``; bad input placed as ``build_world`` places it."""
    with placed(scn.origin):
        return _seed_free(scn)


class SeedFreeWorlds:
    """The seed-free worlds of many scenarios (a batch of seeds, sweep points): ``of(scn)``
    gives the one built for ``scn`` but its seed, built on first need; the ``keep`` last
    built are kept (a batch runs a scenario's seeds one after another)."""

    def __init__(self, keep: int = 8) -> None:
        self._built: deque[SeedFreeWorld] = deque(maxlen=keep)

    def of(self, scn: Scenario) -> SeedFreeWorld:
        for built in self._built:
            if built.fits(scn):
                return built
        self._built.append(seed_free_world(scn))
        return self._built[-1]


def _seed_free(scn: Scenario) -> SeedFreeWorld:
    flow = build_flow(scn)
    _check_time_span(scn, flow)
    truth = scenario_truth(scn, flow)
    moves = start_moves(scn, truth, flow.domain)
    poses = initial_poses(scn, truth, flow, scn.strategy.team.robots)
    poses.flags.writeable = False  # shared by the worlds of every seed
    return SeedFreeWorld(scn, flow, truth, moves, poses)


def build_world(scn: Scenario, seed_free: SeedFreeWorld | None = None) -> World:
    """The world of ``scn``, to be used as a context manager (module docstring). A component's
    bad input is placed where its key came from (docs/design.md "Errors"). ``seed_free``: the
    ``SeedFreeWorld`` of ``scn`` at any seed, built before and shared (the same world, bit for
    bit, without building it again); one of another scenario is a ValueError."""
    if seed_free is not None and not seed_free.fits(scn):
        raise ValueError(f"the seed-free world of scenario {seed_free.scenario.name!r} does "
                         f"not fit scenario {scn.name!r}: they differ in more than the seed")
    with placed(scn.origin):
        return _assembled(scn, seed_free or _seed_free(scn))


def _assembled(scn: Scenario, seed_free: SeedFreeWorld) -> World:
    streams = random_streams(scn.seed)
    strategies, radios = _teams(scn, streams["radio"], seed_free.flow.domain)
    flow = seed_free.flow
    probe = FlowProbe(flow, scn.noise.measurement, scn.control_period, streams["measurement"])
    poses = seed_free.initial_poses
    localizer = _localizer(scn, len(poses), streams["localizer"])
    try:
        simulator = _simulator(scn, flow, len(poses), streams["environmental"])
    except BaseException:
        localizer.close()
        raise
    return World(scn, flow, seed_free.truth, simulator, localizer, probe, strategies, radios,
                 poses, seed_free.start_moves)
