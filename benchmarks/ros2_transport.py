"""The ros2 transport's speed and timing (docs/hardware.md "Lockstep and real time, measured"):
one node process per robot over Cyclone DDS on the loopback interface.

Prints, each with the load average (the machine is shared):
- lockstep, kinematic ``star`` (3 robots): the real-time factor of the run loop over the bus,
  beside in process (goal: at least 100x real time);
- lockstep, PyBullet ``arena-star``: its speed over the bus as a fraction of in process
  (goal: at least 0.8);
- lockstep, a 9-robot chain on ``star``: whether its metrics over the bus are the in-process
  ones (goal: the same; they are bit for bit);
- real time at 10 Hz, ``star``: the command latency (period published to command received)
  p50 / p99 / max, the jitter p99 / max and the deadlines missed (goal: p99 under 5 ms, none
  missed in 120 s);
- a team copy's step (a node's strategy step) back to back and after a pause: its CPU time
  (why a node's step costs more than the same step in process).

The nodes' start (a Python process each, importing the testbed) is not in the timed loop. Beside
each wall-clock figure, the CPU time the run loop took per control period (``time.process_time``
in the world, the node processes' own, through psutil): on a loaded machine the wall clock
measures the others' jobs too, the CPU time only this run's.

    .venv/bin/python benchmarks/ros2_transport.py [--lockstep-seconds 120] [--arena-seconds 20]
        [--realtime-seconds 120] [--priority 1-99] [--cases star,arena,chain,realtime,cold]
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass

import numpy as np
import psutil

from testbed.run.rundir import summarize
from testbed.run.runner import Stepper, decide, run_world
from testbed.run.world import build_world, onboard_team
from testbed.settings.scenario import load_scenario
from testbed.transport.bus import Bus
from testbed.transport.settings import Ros2Settings

DOMAIN = 200 + os.getpid() % 30
"""A DDS domain of this benchmark alone."""


@dataclass
class Timing:
    """A run loop's wall seconds and CPU seconds per control period: the world's, and all its
    nodes' together (0 in process)."""

    wall: float
    world_cpu: float
    nodes_cpu: float

    def cpu(self) -> str:
        return (f"CPU {1e3 * self.world_cpu:.2f} ms world + {1e3 * self.nodes_cpu:.2f} ms nodes "
                "a period")


def _periods(world) -> int:
    scn = world.scenario
    return round(scn.duration / scn.control_period)


def in_process(name: str, overrides: list[str]) -> tuple[Timing, dict]:
    """(timing, summary) of the run loop in process."""
    with build_world(load_scenario(name, overrides)) as world:
        cpu = time.process_time()
        record = run_world(world)
        used = (time.process_time() - cpu) / _periods(world)
        return Timing(record.wall_seconds, used, 0.0), summarize(world, record)


def _nodes_cpu(bus: Bus) -> float:
    return sum(sum(psutil.Process(n.process.pid).cpu_times()[:2]) for n in bus.nodes)


def over_bus(name: str, overrides: list[str], clock: str = "lockstep",
             priority: int | None = None) -> tuple[Timing, dict, dict]:
    """(timing, summary, series) of the run loop over the bus, the nodes started first;
    ``priority`` as ``testbed run --priority``."""
    launch = (name, *(f"--set={o}" for o in overrides))
    settings = Ros2Settings(domain=DOMAIN, clock=clock, launch=launch, priority=priority)
    with build_world(load_scenario(name, overrides)) as world:
        with Bus(world, settings) as bus:
            cpu, nodes = time.process_time(), _nodes_cpu(bus)
            record = run_world(world, False, bus.decide)
            n = _periods(world)
            timing = Timing(record.wall_seconds, (time.process_time() - cpu) / n,
                            (_nodes_cpu(bus) - nodes) / n)
        summary = summarize(world, record)
        series = dict(record.series)
        bus.annotate(series, summary)
        return timing, summary, series


def round_trip(series: dict) -> str:
    """The median of each period's round trip: published to its last command received."""
    last = np.nanmax(series["command_latency"][1:], axis=1)  # period 0 waits for the boot
    return f"round trip p50 {1e3 * np.median(last):.2f} ms"


def load(before: float) -> str:
    """The load average when the case started (``before``) and now: the machine is shared."""
    return f"load average {before:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"


def lockstep_star(seconds: float) -> float:
    before = os.getloadavg()[0]
    overrides = [f"duration={seconds:g}"]
    in_process("star", ["duration=1"])  # compile first
    local, _ = in_process("star", overrides)
    bus, _, series = over_bus("star", overrides)
    rtf = seconds / bus.wall
    print(f"lockstep star, 3 robots, {seconds:g} s: {rtf:.0f}x real time over the bus "
          f"({bus.wall:.2f} s; {round_trip(series)}; {bus.cpu()}), {seconds / local.wall:.0f}x "
          "in process "
          f"({local.cpu()}); goal >= 100x  [{load(before)}]")
    return rtf


def lockstep_arena(seconds: float) -> float:
    before = os.getloadavg()[0]
    overrides = [f"duration={seconds:g}"]
    local, _ = in_process("arena-star", overrides)
    bus, _, series = over_bus("arena-star", overrides)
    print(f"lockstep arena-star, 3 robots, {seconds:g} s: {seconds / bus.wall:.1f}x real time "
          f"over the bus ({round_trip(series)}; {bus.cpu()}), {seconds / local.wall:.1f}x in "
          f"process ({local.cpu()}): "
          f"{local.wall / bus.wall:.2f} of in-process speed; goal >= 0.8  [{load(before)}]")
    return local.wall / bus.wall


def chain_of_nine(seconds: float) -> bool:
    before = os.getloadavg()[0]
    overrides = [f"duration={seconds:g}", "strategy.robots=9"]
    _, local = in_process("star", overrides)
    _, bus, _ = over_bus("star", overrides)
    keys = ("straddle_fraction", "c_error_mean", "c_error_p95", "first_straddle_loss_t")
    same = all(local["metrics"][k] == bus["metrics"][k] for k in keys)
    print(f"lockstep star, 9-robot chain, {seconds:g} s: metrics over the bus "
          f"{'the same as' if same else 'DIFFERENT from'} in process: "
          + ", ".join(f"{k} {bus['metrics'][k]}" for k in keys) + f"  [{load(before)}]")
    return same


def realtime_star(seconds: float, priority: int | None = None) -> dict:
    before = os.getloadavg()[0]
    timing, summary, series = over_bus("star", [f"duration={seconds:g}"], "realtime", priority)
    tr = summary["transport"]
    latency = series["command_latency"]
    print(f"realtime star, 10 Hz, {seconds:g} s ({timing.wall:.1f} s wall): command latency p50 "
          f"{1e3 * tr['latency_p50']:.2f} ms, p99 {1e3 * tr['latency_p99']:.2f} ms, max "
          f"{1e3 * tr['latency_max']:.2f} ms over {np.isfinite(latency).sum()} commands; jitter "
          f"p99 {1e3 * tr['jitter_p99']:.2f} ms, max {1e3 * tr['jitter_max']:.2f} ms; "
          f"{tr['deadline_misses']} deadline(s) missed; {timing.cpu()}; {tr['scheduling']}; goal "
          f"p99 < 5 ms, none missed  [{load(before)}]")
    return tr


def cold_step(seconds: float) -> list[float]:
    """The median CPU time of one team copy's step on a ``star`` run's observations, back to
    back and with a pause before each step: what a node's waits cost its step."""
    before = os.getloadavg()[0]
    scn = load_scenario("star", [f"duration={seconds:g}"])
    with build_world(scn) as world:
        stepper, observations = Stepper(world), []
        sensing = stepper.reset()
        while sensing is not None:
            observations.append(sensing.observation(world.teams[0]))
            sensing = stepper.step(*decide(world, sensing))
    medians = []
    for pause in PAUSES:
        team, used = onboard_team(scn), []
        for obs in observations:
            if pause:
                time.sleep(pause)
            cpu = time.thread_time()
            team.step(obs)
            used.append(time.thread_time() - cpu)
        medians.append(float(np.median(used)))
    print(f"a team copy's step on star, {len(observations)} periods: CPU p50 "
          + ", ".join(f"{1e3 * m:.3f} ms after {1e3 * p:g} ms"
                      for m, p in zip(medians, PAUSES, strict=True))
          + f" of pause  [{load(before)}]")
    return medians


PAUSES = (0.0, 0.001, 0.003)
"""Wall seconds of sleep before each step in ``cold_step``."""
CASES = {"star": lockstep_star, "arena": lockstep_arena, "chain": chain_of_nine,
         "realtime": realtime_star, "cold": cold_step}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lockstep-seconds", type=float, default=120.0)
    parser.add_argument("--arena-seconds", type=float, default=20.0)
    parser.add_argument("--realtime-seconds", type=float, default=120.0)
    parser.add_argument("--priority", type=int, metavar="1-99",
                        help="realtime: the world and its nodes at this SCHED_FIFO priority, "
                             "if permitted (testbed run --priority)")
    parser.add_argument("--cases", default=",".join(CASES),
                        help=f"the cases to run, comma-separated, of {', '.join(CASES)}")
    args = parser.parse_args()
    cases = args.cases.split(",")
    unknown = sorted(set(cases) - set(CASES))
    if unknown:
        parser.error(f"--cases: no case {', '.join(unknown)}; the cases are {', '.join(CASES)}")
    started = time.perf_counter()
    seconds = {"star": args.lockstep_seconds, "arena": args.arena_seconds,
               "chain": min(args.lockstep_seconds, 30.0), "realtime": args.realtime_seconds,
               "cold": 30.0}
    for case in cases:
        if case == "realtime":
            realtime_star(seconds[case], args.priority)
        else:
            CASES[case](seconds[case])
    print(f"total {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
