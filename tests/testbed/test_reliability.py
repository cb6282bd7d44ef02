"""The reliability suite: faults injected into whole runs are recorded once per episode and
end nothing but the run that left the domain, radio loss shows in the radio metrics, a full
disk leaves no partial run directory, and a Dask worker killed mid-sweep loses no point
(docs/design.md "Faults and statuses", "The run directory").

The faults are provoked with real parts: the PyBullet world of ``arena-star`` is changed
through its own client (a robot teleported into a wall, onto a teammate, onto its side or out
of the arena) or commanded against a wall, and the localizer drops almost every fix.
"""

from __future__ import annotations

import csv
import errno
import math
import os
import signal

import numpy as np
import psutil
import pybullet as p
import pytest

from robots.drive.msrv1 import MSRV1
from testbed.cli import main
from testbed.figures.quantities import read_rows
from testbed.run import rundir
from testbed.run.rundir import summarize
from testbed.run.runner import control_periods, run_world
from testbed.run.world import build_world
from testbed.sensors.localizer import TruthLocalizer
from testbed.settings.scenario import load_scenario
from testbed.studies.sweep import run_sweep
from testbed.studies.sweep_spec import load_spec
from testbed.studies.sweep_table import LEADING, TRAILING

ROBOT = MSRV1()
EAST_WALL = 4.8
"""The arena's east wall (x, m): the floor spans [0, 4.8] x [0, 5.4]."""


def _run(overrides=(), before_first_step=None, command=None):
    """Run ``arena-star`` for 5 s: its summary, its record and the planned number of periods.

    ``before_first_step(sim)`` changes the built world once, just before the first control
    period; ``command(speed, heading)`` rewrites every period's commands in place.
    """
    scn = load_scenario("arena-star", ["duration=5", *overrides])
    with build_world(scn) as world:
        sim = world.simulator
        step, first = sim.step, [True]

        def injected(speed, heading, localized):
            if first[0] and before_first_step is not None:
                before_first_step(sim)
            first[0] = False
            speed, heading = np.array(speed, dtype=float), np.array(heading, dtype=float)
            if command is not None:
                command(speed, heading)
            step(speed, heading, localized)

        sim.step = injected
        record = run_world(world)
        return summarize(world, record), record, control_periods(scn)


def _teleport(sim, robot, x, y, yaw, roll=0.0, z=ROBOT.axle_height):
    p.resetBasePositionAndOrientation(sim.bodies[robot], [x, y, z],
                                      p.getQuaternionFromEuler([roll, 0.0, yaw]),
                                      physicsClientId=sim.client)


def _kinds(summary):
    return [(f["robot"], f["kind"]) for f in summary["faults"]]


def test_no_fault_without_an_injection():
    """The reference: the unchanged 5 s run completes with no fault, so every fault below is
    the injected one."""
    summary, record, planned = _run()
    assert summary["status"] == "completed" and summary["faults"] == []
    assert len(record.series["t"]) == planned


def test_a_robot_pushed_into_a_wall_is_one_wall_contact():
    def into_the_wall(sim):  # robot 2's nose 1 cm inside the east wall
        y = sim.poses()[2, 1]
        _teleport(sim, 2, EAST_WALL - ROBOT.chassis_length / 2 + 0.01, y, 0.0)

    summary, record, planned = _run(before_first_step=into_the_wall)
    assert summary["status"] == "completed" and len(record.series["t"]) == planned
    assert _kinds(summary) == [(2, "wall_contact")]
    assert summary["faults"][0]["t"] == pytest.approx(0.1)  # the first period


def test_a_robot_driven_against_a_wall_is_stuck_once():
    def east(speed, heading):  # robot 2, 0.45 m from the wall, drives at it throughout
        speed[2], heading[2] = 0.2, 0.0

    summary, record, planned = _run(command=east)
    assert summary["status"] == "completed" and len(record.series["t"]) == planned
    assert _kinds(summary) == [(2, "wall_contact"), (2, "stuck")]
    wall, stuck = (f["t"] for f in summary["faults"])
    # stuck once the stall has lasted FaultLimits.stuck_time = 1 s after the contact
    assert stuck - wall == pytest.approx(1.0, abs=0.25)
    assert record.series["true_xy"][-1, 2, 0] == pytest.approx(
        EAST_WALL - ROBOT.chassis_length / 2, abs=0.005)


def test_a_robot_driven_into_a_teammate_is_one_contact_each():
    """Robot 1, 0.2 m west of robot 2 and facing it, drives east at 0.1 m/s while robot 2
    only drifts: the 9 cm gap between their wheels closes after about 0.9 s."""
    def beside_robot_2(sim):
        x, y = sim.poses()[2, :2]
        _teleport(sim, 1, x - 0.2, y, 0.0)

    def push(speed, heading):
        speed[1], heading[1], speed[2] = 0.1, 0.0, 0.0

    summary, record, planned = _run(before_first_step=beside_robot_2, command=push)
    assert summary["status"] == "completed" and len(record.series["t"]) == planned
    assert sorted(_kinds(summary)) == [(1, "robot_contact"), (2, "robot_contact")]
    assert {f["detail"] for f in summary["faults"]} == {"with robot 1", "with robot 2"}
    assert all(0.7 <= f["t"] <= 1.2 for f in summary["faults"])


def test_a_robot_on_its_side_is_tipped_once_and_the_run_goes_on():
    def on_its_side(sim):
        x, y, yaw = sim.poses()[0]
        _teleport(sim, 0, x, y, yaw, roll=math.pi / 2, z=0.06)

    summary, record, planned = _run(before_first_step=on_its_side)
    assert summary["status"] == "completed" and len(record.series["t"]) == planned
    kinds = _kinds(summary)
    assert kinds.count((0, "tipped")) == 1
    assert {robot for robot, _ in kinds} == {0}
    assert set(kinds) <= {(0, "tipped"), (0, "stuck")}  # its wheels spin in the air


def test_a_robot_outside_the_arena_ends_the_run_with_one_left_domain():
    def outside(sim):  # beyond the east wall
        _teleport(sim, 0, 5.2, 1.0, 0.0)

    summary, record, _ = _run(before_first_step=outside)
    assert summary["status"] == "diverged"
    assert len(record.series["t"]) == 1  # the run ends in the period the robot left
    (fault,) = summary["faults"]  # the backend told it; the runner did not add a second
    assert (fault["robot"], fault["kind"]) == (0, "left_domain")
    assert "left the arena" in fault["detail"]


def test_each_lost_episode_of_the_localizer_is_recorded_once(monkeypatch):
    """With 99% of the fixes dropped and lost after 0.3 s, every robot is lost, found and lost
    again; the recorded onsets are the rising edges of the localizer's own ``lost`` flags."""
    flags = []
    observe = TruthLocalizer.observe

    def watched(self, t, true_poses):
        reading = observe(self, t, true_poses)
        flags.append((t, reading.lost.copy()))
        return reading

    monkeypatch.setattr(TruthLocalizer, "observe", watched)
    summary, _, _ = _run(["localizer.dropout=0.99", "localizer.lost_after=0.3"])
    times = np.array([t for t, _ in flags])
    lost = np.array([f for _, f in flags])
    before = np.vstack([np.zeros((1, lost.shape[1]), dtype=bool), lost[:-1]])
    expected = sorted((round(float(times[k]), 9), int(i))
                      for k, i in zip(*np.nonzero(lost & ~before), strict=True))
    recorded = sorted((round(f["t"], 9), f["robot"]) for f in summary["faults"]
                      if f["kind"] == "lost")
    assert recorded == expected
    assert {i for _, i in recorded} == {0, 1, 2}
    assert lost.sum() > len(recorded)  # episodes last several periods: onsets only


@pytest.mark.parametrize("drop", [0.5, 0.0])
def test_radio_loss_shows_in_the_delivered_fraction(drop):
    """Each message on each link is lost with probability ``drop`` (testbed.sensors.radio):
    the delivered fraction of n messages is within 5 binomial standard deviations of
    1 - drop. A finite range makes the loss-free radio a real channel (not the perfect
    radio, which keeps no statistics)."""
    scn = load_scenario("star", ["duration=20", f"radio.drop={drop}", "radio.range=100"])
    with build_world(scn) as world:
        summary = summarize(world, run_world(world))
        (radio,) = world.radios
        n = radio.attempted
    fraction = summary["metrics"]["radio_delivered_fraction"]
    assert n >= 6 * 100  # six links, at least 100 periods
    if drop == 0:
        assert fraction == 1.0
    else:
        assert abs(fraction - (1 - drop)) <= 5 * math.sqrt(drop * (1 - drop) / n)
        assert fraction != 1.0


def test_a_full_disk_leaves_no_partial_run_directory(tmp_path, monkeypatch, capsys):
    def full(path, series):  # half the file written, then the disk is full
        with open(path, "wb") as handle:
            handle.write(b"\0" * 4096)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(rundir, "write_series", full)
    out = tmp_path / "run1"
    code = main(["run", "star", "--set", "duration=1", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "No space left on device" in lines[0]
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # neither run1 nor a .run1.* temporary


SWEEP = """
name = "killed"
seeds = 6
scenario = "star"
set = ["duration=8"]
[grid]
"strategy.d_min" = [0.3, 0.25]
"""


def _table(path):
    """A results table's rows by point, keyed by its columns' keys (their headings carry units)."""
    return {row["point_id"]: row for row in read_rows(path)}


def _workers():
    """The pids of this process's Dask worker processes."""
    return [child.pid for child in psutil.Process().children(recursive=True)
            if any("multiprocessing" in part for part in child.cmdline())
            and not any("resource_tracker" in part or "forkserver" in part
                        for part in child.cmdline())]


def test_a_worker_killed_mid_sweep_loses_no_point(tmp_path):
    spec_file = tmp_path / "killed.toml"
    spec_file.write_text(SWEEP)
    spec = load_spec(spec_file)
    assert len(spec.points) == 12
    killed = []

    def kill_one(row):
        if not killed:
            pids = _workers()
            assert len(pids) == 2
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    hit = run_sweep(spec, tmp_path / "hit", workers=2, progress=False, figures=False,
                    on_row=kill_one)
    clean = run_sweep(spec, tmp_path / "clean", workers=1, progress=False, figures=False)
    assert killed and not psutil.pid_exists(killed[0])
    assert hit.ran == clean.ran == 12 and hit.errored == 0
    with open(tmp_path / "hit" / "results.csv", newline="") as handle:
        ids = [row["point_id"] for row in csv.DictReader(handle)]
    assert sorted(ids) == sorted(p.point_id for p in spec.points)  # each point once
    a, b = _table(tmp_path / "hit" / "results.csv"), _table(tmp_path / "clean" / "results.csv")
    skip = {"wall_seconds", "error"}
    metrics = [c for c in next(iter(b.values())) if c not in skip and c not in LEADING[:1]]
    assert set(TRAILING) - skip <= set(metrics) and len(metrics) > 6
    for point_id, row in b.items():
        assert {c: a[point_id][c] for c in metrics} == {c: row[c] for c in metrics}, point_id
