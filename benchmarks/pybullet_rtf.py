"""Real-time factor of the PyBullet arena (physics + onboard drive) and its unicycle error.

Each configuration runs N mSRV-1 robots on a 0.8 m grid in the arena's sine
flow (a = 0.01, b = 0.1; smooth everywhere, up to ~0.25 m/s) for a fixed
simulated time. Every robot is told to drive a ground circle of 0.2 m radius
at 0.1 m/s, all in phase so that they never meet, while cancelling the
current: the through-water command V (cos theta, sin theta) = c(t) - u(x_hat)
(saturated at the top speed), so the current's emulation is part of the cost.

Figures per configuration:
- rtf: simulated / wall-clock seconds (best of two runs) of the whole ``step`` (flow at the
  localized poses, drive, motors, physics, state reads, contact and fault
  checks), without the strategy, localizer and recorder.
- physics rtf: bare ``stepSimulation`` of the same world, for comparison
  with the anchor (3 robots: 16-38x at 50 solver iterations, 45-71x at 10).
- unicycle error: over every control period, the distance between the true
  pose and the drive's odometry (the exact unicycle of its own wheel
  commands, restarted at the true pose), as % of the distance travelled.
  About omega dt / 2 when turning at omega: PyBullet's explicit integrator
  drifts a turning body outward by (v dt)^2 / (2 R) per physics step.

Last, the whole loop of ``testbed.run.runner`` (localizer, strategy, drive, physics, recorder) on
``arena-star``, each figure beside its goal (docs/performance.md "The benchmarks' history") and the
anchor measured in the same run: bare ``stepSimulation`` of the same world with the robots driving
(wheels held at 8 and 9 rad/s), the most a loop of driving robots can reach, and the same with the
robots standing at their start, motors holding still. The goals are shares of that driving anchor,
so that a loaded machine slows goal and figure alike: 0.85 with the truth localizer for 3, 9 and 30
robots, 0.75 with the analytic camera localizer; planar frames 25x real time with 3 robots. Each
share is given by the wall clock and by this process's CPU time. The load average is printed first:
the machine is shared.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np
import pybullet as p

from testbed.flows import make_flow
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario
from testbed.sim.pybullet_sim import PyBulletSimulator
from testbed.sim.settings import ArenaSettings

ANCHOR = "anchor, bare PyBullet, 3 robots: 16-38x (50 iterations), 45-71x (10)"


@dataclass(frozen=True)
class Figures:
    n_robots: int
    solver_iterations: int
    drive_rate: float
    rtf: float
    physics_rtf: float
    unicycle_error_pct: float
    faults: int


def grid_poses(n: int, spacing: float = 0.8) -> np.ndarray:
    """(n, 3) start poses on a grid centred in the 4.8 x 5.4 m arena, all heading +x."""
    cols = int(np.ceil(np.sqrt(n)))
    rows = int(np.ceil(n / cols))
    k = np.arange(n)
    x = 2.4 + (k % cols - (cols - 1) / 2) * spacing
    y = 2.7 + (k // cols - (rows - 1) / 2) * spacing
    return np.column_stack([x, y, np.zeros(n)])


def measure(n_robots: int, seconds: float = 10.0, solver_iterations: int = 10,
            drive_rate: float = 60.0) -> Figures:
    """Run one configuration once and return its figures."""
    flow = make_flow("sine")
    sim = PyBulletSimulator(flow, n_robots, ArenaSettings(solver_iterations=solver_iterations,
                                                          drive_rate=drive_rate))
    try:
        poses = grid_poses(n_robots)
        sim.reset(poses, 0.0)
        top, ground, turn = sim.robot.top_speed, 0.1, 0.5
        steps = int(round(seconds / sim.control_period))
        miss = travelled = 0.0
        wall = 0.0
        for _ in range(steps):
            x_hat = sim.poses()
            phase = turn * sim.t
            circle = ground * np.array([np.cos(phase), np.sin(phase)])
            cmd = circle - flow.velocity(sim.t, x_hat[:, :2])
            speed = np.minimum(np.linalg.norm(cmd, axis=-1), top)
            heading = np.arctan2(cmd[:, 1], cmd[:, 0])
            started = time.perf_counter()
            sim.step(speed, heading, x_hat)
            wall += time.perf_counter() - started
            true = sim.poses()
            miss += np.linalg.norm(true[:, :2] - sim.drive.odometry[:, :2], axis=-1).sum()
            travelled += np.linalg.norm(sim.drive.odometry[:, :2] - x_hat[:, :2], axis=-1).sum()
        # bare physics of the same world, the motors holding their last command
        physics_steps = int(round(seconds * sim.settings.physics_rate / 4))
        started = time.perf_counter()
        for _ in range(physics_steps):
            p.stepSimulation(physicsClientId=sim.client)
        physics_wall = time.perf_counter() - started
        return Figures(
            n_robots, solver_iterations, drive_rate,
            rtf=seconds / wall,
            physics_rtf=physics_steps / sim.settings.physics_rate / physics_wall,
            unicycle_error_pct=100.0 * miss / travelled,
            faults=len(sim.faults),
        )
    finally:
        sim.close()


def star_points(teams: int) -> list[list[float]]:
    """Start points of ``teams`` teams spread evenly around the arena's star boundary."""
    theta = 2 * np.pi * np.arange(teams) / teams
    r = 1.5 * (1 + 0.1 * np.cos(5 * theta))
    return np.column_stack([2.4 + r * np.cos(theta), 2.7 + r * np.sin(theta)]).round(4).tolist()


def _scenario(name: str, teams: int, seconds: float):
    return load_scenario(name, [f"duration={seconds}", f"start.points={star_points(teams)}"])


def measure_run(name: str, teams: int, seconds: float = 30.0) -> tuple[float, float, str]:
    """(real-time factor by the wall clock, by this process's CPU time, status) of a whole run
    of scenario ``name`` with ``teams`` teams of 3."""
    with build_world(_scenario(name, teams, seconds)) as world:
        cpu = time.process_time()
        record = run_world(world)
        cpu = time.process_time() - cpu
    return seconds / record.wall_seconds, seconds / cpu, record.status


def physics_alone(teams: int, seconds: float = 10.0) -> tuple[float, float, float, float]:
    """Real-time factors of bare ``stepSimulation`` in the ``arena-star`` world of ``teams``
    teams of 3, by the wall clock and by CPU time: the robots standing, then driving with their
    wheels held at 8 and 9 rad/s (a curve), which costs PyBullet more (the contacts roll): the
    most a loop of driving robots can reach (the anchor of the goals)."""
    with build_world(_scenario("arena-star", teams, seconds)) as world:
        sim = world.simulator
        sim.reset(world.initial_poses, 0.0)
        steps = int(round(seconds * sim.settings.physics_rate))

        def stepped() -> tuple[float, float]:
            started, cpu = time.perf_counter(), time.process_time()
            for _ in range(steps):
                p.stepSimulation(physicsClientId=sim.client)
            return (seconds / (time.perf_counter() - started),
                    seconds / (time.process_time() - cpu))

        standing = stepped()
        sim._apply(np.tile([8.0, 9.0], (sim.n_robots, 1)))
        for _ in range(int(sim.settings.physics_rate)):  # up to speed
            p.stepSimulation(physicsClientId=sim.client)
        return stepped() + standing


WHOLE_LOOP = (("arena-star", 1, "truth localizer", 0.85, None),
              ("arena-star-analytic", 1, "analytic cameras", 0.75, None),
              ("arena-star-planar", 1, "planar frames", None, 25.0),
              ("arena-star", 3, "truth localizer", 0.85, None),
              ("arena-star", 10, "truth localizer", 0.85, None))
"""(scenario, teams of 3, localizer, goal as a share of the driving anchor, goal in x real
time) of each whole-loop figure."""


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared)")
    print(f"PyBullet arena, physics 240 Hz, control period 0.1 s; {ANCHOR}")
    print(f"{'robots':>6} {'iters':>5} {'drive Hz':>8} {'rtf':>7} {'physics rtf':>11} "
          f"{'unicycle err %':>14} {'faults':>6}")
    configs = [(3, 10, 60.0), (9, 10, 60.0), (30, 10, 60.0), (3, 50, 60.0), (3, 10, 240.0)]
    for n, iters, rate in configs:
        # the machine is shared: the faster of two identical runs is the backend's own cost
        runs = [measure(n, solver_iterations=iters, drive_rate=rate) for _ in range(2)]
        f = max(runs, key=lambda r: r.rtf)
        print(f"{f.n_robots:>6} {f.solver_iterations:>5} {f.drive_rate:>8.0f} {f.rtf:>6.1f}x "
              f"{f.physics_rtf:>10.1f}x {f.unicycle_error_pct:>14.3f} {f.faults:>6}")
    print("whole loop (runner: localizer, strategy, drive, physics, recorder), 30 s, best of 2;"
          " anchor = bare physics of the same world, robots driving, this run; x real time and "
          "share of the anchor by the wall clock (by this process's CPU time):")
    anchors = {teams: max(physics_alone(teams) for _ in range(2))
               for teams in sorted({t for _, t, _, _, _ in WHOLE_LOOP})}
    for name, teams, localizer, share_goal, rtf_goal in WHOLE_LOOP:
        rtf, cpu_rtf, status = max(measure_run(name, teams) for _ in range(2))
        driving, cpu_driving, standing, cpu_standing = anchors[teams]
        share, cpu_share = rtf / driving, cpu_rtf / cpu_driving
        if share_goal is not None:
            goal = f"goal {share_goal:g} ({'met' if share >= share_goal else 'not met'})"
        else:
            goal = f"goal {rtf_goal:g}x ({'met' if rtf >= rtf_goal else 'not met'})"
        print(f"  {3 * teams:>2} robots, {localizer:16s} {rtf:6.1f}x ({cpu_rtf:5.1f}x), "
              f"{share:.2f} ({cpu_share:.2f}) of driving physics {driving:.1f}x "
              f"({cpu_driving:.1f}x), {goal}; standing {standing:.1f}x ({cpu_standing:.1f}x), "
              f"{status}")


if __name__ == "__main__":
    main()
