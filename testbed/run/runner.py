"""The control loop of one run, the same for every backend.

Each control period (docs/design.md "Data flow of one control period"): the
localizer and the flow probe observe the true state, the radio (where a team has
one) carries each robot's samples to its teammates, each team's strategy turns
what its robots know into (V, theta) commands, the simulator advances one
period holding them, and everything is recorded. Faults (each episode's onset)
end nothing except a robot leaving the flow's domain, which ends the run as
``diverged``, or as ``reached_edge`` when the team followed the truth to where
it meets the domain's boundary (``testbed.scoring.verdict``): the manifold ends there, and
so does the task.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from robots.team import TeamObservation
from testbed.run.world import World
from testbed.scoring.verdict import exit_status
from testbed.settings.scenario import Scenario
from testbed.sim.base import Fault

__all__ = ["RunRecord", "control_periods", "run_world"]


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


def control_periods(scn: Scenario) -> int:
    """The number of control periods (recorded samples) of the scenario's duration."""
    return int(round(scn.duration / scn.control_period))


def run_world(world: World, progress: bool = False) -> RunRecord:
    """Run ``world`` for its scenario's duration; never raises on a fault."""
    scn = world.scenario
    n_steps = control_periods(scn)
    n = len(world.initial_poses)
    teams = world.teams
    n_teams = len(teams)
    buf = {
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
    sim = world.simulator
    sim.reset(world.initial_poses, 0.0)
    status, faults = "completed", []
    was_lost = np.zeros(n, dtype=bool)
    started = time.perf_counter()
    steps = range(n_steps)
    if progress:
        steps = tqdm(steps, desc=scn.name, unit="step", leave=False)
    done = 0
    true = sim.poses()
    for k in steps:
        t = sim.t
        reading = world.localizer.observe(t, true)
        flow_uv = world.probe.measure(t, true[:, :2])
        speed, heading = np.zeros(n), np.zeros(n)
        for team_index, (team, strategy, radio) in enumerate(
                zip(teams, world.strategies, world.radios, strict=True)):
            position, uv, stamp = reading.pose[team, :2], flow_uv[team], reading.stamp[team]
            if radio is None:
                cmd = strategy.step(TeamObservation(t, position, uv, stamp))
            else:  # the radio stage: each robot steers by what reached it
                cmd = strategy.step_views(t, *radio.exchange(t, true[team, :2], position, uv,
                                                             stamp))
            speed[team], heading[team] = cmd.speed, cmd.heading
            buf["mode"][k, team] = cmd.mode
            buf["saturated"][k, team] = cmd.saturated
            buf["estimate_xy"][k, team_index] = strategy.estimate
        buf["t"][k] = t
        buf["true_xy"][k] = true[:, :2]
        buf["true_heading"][k] = true[:, 2]
        buf["measured_xy"][k] = reading.pose[:, :2]
        buf["measured_uv"][k] = flow_uv
        buf["command"][k, :, 0], buf["command"][k, :, 1] = speed, heading
        buf["localizer_fresh"][k] = reading.fresh
        if reading.lost.any():
            for i in np.flatnonzero(reading.lost & ~was_lost):  # the onset of each episode
                sim.faults.append(Fault(t, int(i), "lost", "localizer lost the robot"))
        was_lost = reading.lost
        sim.step(speed, heading, reading.pose)
        for key, value in sim.series().items():
            if key not in buf:
                buf[key] = np.zeros((n_steps, *np.shape(value)), dtype=np.asarray(value).dtype)
            buf[key][k] = value
        true = sim.poses()
        outside = np.flatnonzero(~world.flow.domain.contains(true[:, :2]))
        # one fault per event: a backend that saw the robot leave (the arena's walls) said so
        told = {f.robot for f in sim.faults if f.kind == "left_domain"}
        for i in outside:
            if int(i) not in told:
                sim.faults.append(Fault(sim.t, int(i), "left_domain",
                                        f"at ({true[i, 0]:.3g}, {true[i, 1]:.3g})"))
        faults += sim.faults  # backends record each episode's onset once
        sim.faults.clear()
        done = k + 1
        if len(outside):
            status = exit_status(world.truth, world.flow.domain, world.triples, world.d_min,
                                 t, buf["true_xy"][k], true[:, :2])
            break
    wall = time.perf_counter() - started
    series = {key: value[:done] for key, value in buf.items()}
    return RunRecord(series, faults, status, wall)
