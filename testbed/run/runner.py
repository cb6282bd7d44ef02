"""The control loop of one run, the same for every backend, as a stepper with two callers.

Each control period (docs/design.md "Data flow of one control period"): the
localizer and the flow probe observe the true state, the radio (where a team has
one) carries each robot's samples to its teammates, each team's strategy turns
what its robots know into (V, theta) commands, the simulator advances one
period holding them, and everything is recorded. Faults (each episode's onset)
end nothing except a robot leaving the flow's domain (one not disabled by then,
``testbed.run.robot_loss``), which ends the run as
``diverged``, or as ``reached_edge`` when the team followed the truth to where
it meets the domain's boundary (``testbed.scoring.verdict``): the manifold ends there, and
so does the task.

``Stepper`` is that loop one period at a time; what decides the commands is the caller's.
``run_world`` steps it with the teams' onboard software (``decide``); the learning
environments (``testbed.envs``) step it with an agent's actions. The API::

    stepper = Stepper(world)
    sensing = stepper.reset()            # robots placed, the first period sensed
    while sensing is not None:           # None once the run has ended
        sensing = stepper.step(*decide(world, sensing))   # or an agent's (V, theta)
    record = stepper.record()            # RunRecord, as run.npz holds it

``step`` records the period it ends in ``stepper.last`` (one row of every ``run.npz`` array)
and ``stepper.new_faults`` (the faults of that period); ``stepper.status`` and
``stepper.faults`` are the run's so far. A period is sensed only when the run goes on, so
the random streams are drawn exactly as many times as there are recorded periods.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from robots.team import TeamCommand, TeamObservation, step_teams
from testbed.run.world import World
from testbed.scoring.verdict import exit_status
from testbed.sensors.localizer import LocalizerReading
from testbed.settings.scenario import Scenario
from testbed.sim.base import Fault
from testbed.sim.faults import all_inside

__all__ = ["Decision", "RunRecord", "Sensing", "Stepper", "control_periods", "decide", "decide_all",
           "run_world"]


@dataclass
class RunRecord:
    """Time series keyed as in ``run.npz``, and the verdict.

    Per robot (T, N, ...): ``true_xy``, ``true_heading``, ``measured_xy``, ``measured_uv``,
    ``command`` (V, theta), ``mode`` (``robots.team.Mode`` values), ``saturated`` and
    ``localizer_fresh`` (bool), and the backend's own series with the dtype it gives them
    (``drive_saturated`` is bool). Per team: ``estimate_xy`` (T, teams, 2), whatever the number
    of teams. ``t`` is (T,).
    """

    series: dict[str, np.ndarray]
    faults: list[Fault]
    status: str
    wall_seconds: float
    engine: str = "stepper"
    """What ran it: "stepper" (``Stepper``, alone or in lockstep), "compiled"
    (``testbed.run.compiled_batch``), or the stepper with the reason the compiled engine did
    not take or keep the run."""


@dataclass(frozen=True)
class Sensing:
    """What the robots have at time ``t``, before they decide: the localizer's ``reading``
    (pose (N, 3), stamp, fresh, lost, for all robots, team after team), the measured ``flow``
    (N, 2), and per team what its radio delivered (``heard``: position, flow (n, n, 2) and
    stamp (n, n) indexed [receiver, sender], ``RadioChannel.exchange``), None for a team whose
    radio is perfect (it hears every sample at once)."""

    t: float
    reading: LocalizerReading
    flow: np.ndarray
    heard: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None]

    def observation(self, team: slice) -> TeamObservation:
        """The team's observation with a perfect radio: its robots' own samples."""
        return TeamObservation(self.t, self.reading.pose[team, :2], self.flow[team],
                               self.reading.stamp[team])


def control_periods(scn: Scenario) -> int:
    """The number of control periods (recorded samples) of the scenario's duration."""
    return int(round(scn.duration / scn.control_period))


Decision = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""speed, heading, mode, saturated (N,) and each team's estimate (teams, 2), as ``Stepper.step``
takes them."""


def decide(world: World, sensing: Sensing) -> Decision:
    """The onboard software's turn: every team's strategy on what it knows."""
    return decide_all([world], [sensing])[0]


def decide_all(worlds: Sequence[World], sensings: Sequence[Sensing]) -> list[Decision]:
    """``decide`` for many worlds at once (the batch engine): the teams of all of them that hear
    their robots directly step together, those of one class as one (``robots.team.step_teams``);
    a team behind a radio steps on what it heard. Each decision is bit for bit the world's own."""
    runs = [(world, sensing, world.teams) for world, sensing in zip(worlds, sensings, strict=True)]
    direct = [(strategy, sensing.observation(team)) for world, sensing, teams in runs
              for team, strategy, heard in zip(teams, world.strategies, sensing.heard,
                                               strict=True) if heard is None]
    stepped = iter(step_teams(*zip(*direct, strict=True)) if direct else ())
    return [_decision(world, teams, [next(stepped) if heard is None else
                                     strategy.step_views(sensing.t, *heard)
                                     for strategy, heard in zip(world.strategies, sensing.heard,
                                                                strict=True)])
            for world, sensing, teams in runs]


def _decision(world: World, teams: list[slice], commands: list[TeamCommand]) -> Decision:
    n = len(world.initial_poses)
    speed, heading = np.zeros(n), np.zeros(n)
    mode, saturated = np.zeros(n, dtype=np.int8), np.zeros(n, dtype=bool)
    estimate = np.zeros((len(world.strategies), 2))
    for i, (team, strategy, cmd) in enumerate(zip(teams, world.strategies, commands,
                                                  strict=True)):
        speed[team], heading[team] = cmd.speed, cmd.heading
        mode[team], saturated[team] = cmd.mode, cmd.saturated
        estimate[i] = strategy.estimate
    return speed, heading, mode, saturated, estimate


class Stepper:
    """The control loop of ``world``, one period per ``step`` (module docstring). The world is
    the caller's; ``reset`` may be called again only on a fresh world (its sensors, radios and
    teams keep their state)."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.periods = control_periods(world.scenario)
        """The planned periods (the scenario's duration)."""
        self.done = True
        self.status = "completed"
        self.faults: list[Fault] = []
        self.new_faults: list[Fault] = []
        self.k = 0
        """The periods recorded so far."""
        self._buf: dict[str, np.ndarray] = {}

    def reset(self) -> Sensing:
        """Place the robots at the world's start poses at t = 0 and sense the first period."""
        world = self.world
        n, n_teams = len(world.initial_poses), len(world.strategies)
        n_steps = self.periods
        self._buf = {
            "t": np.zeros(n_steps),
            "true_xy": np.zeros((n_steps, n, 2)),
            "true_heading": np.zeros((n_steps, n)),
            "measured_xy": np.zeros((n_steps, n, 2)),
            "measured_uv": np.zeros((n_steps, n, 2)),
            "command": np.zeros((n_steps, n, 2)),
            "mode": np.zeros((n_steps, n), dtype=np.int8),
            "saturated": np.zeros((n_steps, n), dtype=bool),
            "localizer_fresh": np.zeros((n_steps, n), dtype=bool),
            "estimate_xy": np.zeros((n_steps, n_teams, 2)),
        }
        world.simulator.reset(world.initial_poses, 0.0)
        self.status, self.faults, self.new_faults, self.k = "completed", [], [], 0
        self._was_lost = np.zeros(n, dtype=bool)
        self._teams = world.teams
        self._outside: set[int] = set()
        self.done = n_steps == 0
        self._true = world.simulator.poses()
        self._sensing = self._sense()
        return self._sensing

    def _sense(self) -> Sensing:
        world, true = self.world, self._true
        t = world.simulator.t
        reading = world.localizer.observe(t, true)
        flow = world.probe.measure(t, true[:, :2])
        heard = [None if radio is None else
                 radio.exchange(t, true[team, :2], reading.pose[team, :2], flow[team],
                                reading.stamp[team])
                 for team, radio in zip(self._teams, world.radios, strict=True)]
        return Sensing(t, reading, flow, heard)

    def step(self, speed: np.ndarray, heading: np.ndarray, mode: np.ndarray | None = None,
             saturated: np.ndarray | None = None, estimate: np.ndarray | None = None
             ) -> Sensing | None:
        """Record the sensed period with these commands (V, theta per robot; ``mode``,
        ``saturated`` and each team's ``estimate`` as the onboard software says them, else -1,
        False and NaN), advance the simulator one period holding them, and sense the next
        period; None when the run has ended (its duration, or a robot left the domain, unless it
        was disabled before: it is out of its chain)."""
        if self.done:
            raise RuntimeError("the run has ended; reset a fresh world")
        world, sim, buf, k, sensing = self.world, self.world.simulator, self._buf, self.k, \
            self._sensing
        t, reading, true = sensing.t, sensing.reading, self._true
        buf["mode"][k] = -1 if mode is None else mode
        buf["saturated"][k] = False if saturated is None else saturated
        buf["estimate_xy"][k] = np.nan if estimate is None else estimate
        buf["t"][k] = t
        buf["true_xy"][k] = true[:, :2]
        buf["true_heading"][k] = true[:, 2]
        buf["measured_xy"][k] = reading.pose[:, :2]
        buf["measured_uv"][k] = sensing.flow
        buf["command"][k, :, 0], buf["command"][k, :, 1] = speed, heading
        buf["localizer_fresh"][k] = reading.fresh
        if reading.lost.any():
            for i in np.flatnonzero(reading.lost & ~self._was_lost):  # each episode's onset
                sim.faults.append(Fault(t, int(i), "lost", "localizer lost the robot"))
        self._was_lost = reading.lost
        sim.step(speed, heading, reading.pose)
        for key, value in sim.series().items():
            if key not in buf:
                buf[key] = np.zeros((self.periods, *np.shape(value)),
                                    dtype=np.asarray(value).dtype)
            buf[key][k] = value
        true = self._true = sim.poses()
        box = world.flow.domain
        outside = [] if all_inside(box, true[:, :2]) else np.flatnonzero(~box.contains(true[:, :2]))
        # one fault per event: a backend that saw the robot leave (the arena's walls) said so,
        # and a disabled robot that stays out was told of when it left
        told = {f.robot for f in sim.faults if f.kind == "left_domain"} | self._outside
        for i in outside:
            if int(i) not in told:
                sim.faults.append(Fault(sim.t, int(i), "left_domain",
                                        f"at ({true[i, 0]:.3g}, {true[i, 1]:.3g})"))
        self._outside = {int(i) for i in outside}
        self.new_faults = list(sim.faults)  # backends record each episode's onset once
        self.faults += sim.faults
        sim.faults.clear()
        self.k = k + 1
        # a disabled robot that drifts out is out of its chain already: the run goes on
        ending = [i for i in outside if world.disabled_at[i] > t]
        if ending:
            self.status = exit_status(world.truth, world.flow.domain, world.triples,
                                      world.scenario.strategy.team.d_min, t, buf["true_xy"][k],
                                      true[:, :2])
        self.done = bool(ending) or self.k == self.periods
        self._sensing = None if self.done else self._sense()
        return self._sensing

    @property
    def last(self) -> dict[str, np.ndarray]:
        """The last recorded period: one row of every ``run.npz`` array; {} before the first."""
        return {key: value[self.k - 1] for key, value in self._buf.items()} if self.k else {}

    def record(self, wall_seconds: float = 0.0) -> RunRecord:
        """The periods recorded so far as ``run.npz`` arrays, the faults and the status."""
        series = {key: value[:self.k] for key, value in self._buf.items()}
        return RunRecord(series, list(self.faults), self.status, wall_seconds)


def run_world(world: World, progress: bool = False,
              decider: Callable[[World, Sensing], Decision] = decide) -> RunRecord:
    """Run ``world`` for its scenario's duration with its teams' onboard software, reached
    through ``decider`` (``decide`` in process, or a transport's: ``testbed.transport``); never
    raises on a fault."""
    started = time.perf_counter()
    stepper = Stepper(world)
    sensing = stepper.reset()
    bar = tqdm(total=stepper.periods, desc=world.scenario.name, unit="step", leave=False,
               disable=not progress)
    with bar:
        while sensing is not None:
            sensing = stepper.step(*decider(world, sensing))
            bar.update()
    return stepper.record(time.perf_counter() - started)
