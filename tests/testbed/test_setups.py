"""Bad inputs and impossible set-ups: one line and exit 2 before anything is written, starts
that no run could score refused, runs scored over their valid samples only, and a team that
follows its manifold to the domain's edge (docs/design.md "Faults and statuses")."""

import json

import numpy as np
import pytest

from robots.drive.msrv1 import MSRV1
from testbed.cli import main
from testbed.errors import UsageError
from testbed.run.rundir import execute, summarize
from testbed.run.runner import run_world
from testbed.scoring.verdict import EDGE_REACH
from testbed.settings.scenario import MAX_CONTROL_PERIODS, MAX_ROBOT_PERIODS, load_scenario
from testbed.studies import sweep_cluster

R = MSRV1().circumscribed_radius
ARENA_RIGHT = 4.8


def _positions(*xy):
    return ["start.kind=\"explicit\"", f"start.positions={[list(p) for p in xy]}"]


def _refused(tmp_path, capsys, argv, message):
    """``argv`` exits 2 with one line on stderr holding ``message`` and writes nothing."""
    before = set(tmp_path.rglob("*"))
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
    assert set(tmp_path.rglob("*")) == before


@pytest.mark.parametrize("argv, message", [
    (["run", "star", "--seed", "-1"], "key 'seed' must be greater than or equal to 0"),
    (["run", "star", "--set", "duration=1e300"],
     f"must be at most {MAX_CONTROL_PERIODS:.0e} control periods: <= 1e+06 at control_period"),
    (["run", "star", "--set", "duration=0.05"], "must be at least one control period"),
    (["frames", "arena-star-planar", "--t", "inf"], "--t inf: must be a finite time >= 0 s"),
    (["frames", "arena-star-planar", "--t", "nan"], "--t nan: must be a finite time >= 0 s"),
    (["frames", "arena-star-planar", "--t", "-1"], "must be a finite time >= 0 s"),
    (["frames", "arena-star-planar", "--t", "200"], "--t 200: beyond the scenario's duration "
     "(120 s)"),
    (["frames", "arena-star-planar", "--t", "0.6", "--set", "duration=0.5"],
     "beyond the scenario's duration (0.5 s)"),
    (["ftle", "double-gyre", "--grid", "2001x2000"], "4002000 nodes, more than the largest grid "
     "accepted (4000000 nodes"),
    (["sweep", "radio", "--quiet", "--scheduler", "garbage"],
     "--scheduler 'garbage': not an address"),
    (["sweep", "radio", "--quiet", "--scheduler", "tcp://host:port"],
     "not an address tcp://HOST:PORT"),
    (["sweep", "radio", "--quiet", "--scheduler", "tcp://127.0.0.1:99999"], "not an address"),
    (["compare", "--quiet", "--scheduler", "tcp://127.0.0.1:"], "not an address"),
])
def test_bad_input_is_one_line_and_exit_2_before_anything_is_written(tmp_path, monkeypatch,
                                                                     capsys, argv, message):
    monkeypatch.chdir(tmp_path)  # default output folders would appear here
    _refused(tmp_path, capsys, [*argv, "--out", str(tmp_path / "out")], message)


def test_the_largest_duration_is_ten_million_control_periods_and_its_robot_periods_bounded():
    longest = MAX_ROBOT_PERIODS // 3 * 0.1  # the star's three robots
    assert load_scenario("star", [f"duration={longest}"]).duration == longest
    with pytest.raises(UsageError, match="robot-periods, more than the"):
        load_scenario("star", [f"duration={MAX_CONTROL_PERIODS * 0.1}"])
    with pytest.raises(UsageError, match="at most 1e\\+07 control periods"):
        load_scenario("star", ["duration=1000000.1"])
    with pytest.raises(UsageError, match="<= 100000 at control_period = 0.01"):
        load_scenario("star", ["control_period=0.01", "kinematic.rk4_step=0.01",
                               "duration=100001"])


def test_a_scenario_file_that_is_not_utf8_is_one_line(tmp_path, monkeypatch, capsys):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes('name = "caf\xe9"\nduration = 1.0\n'.encode("latin-1"))
    monkeypatch.chdir(tmp_path)
    _refused(tmp_path, capsys, ["run", str(bad), "--out", str(tmp_path / "out")],
             f"{bad}: not UTF-8 text (byte 11)")


def test_a_scheduler_without_workers_is_an_error_that_says_so(tmp_path, monkeypatch, capsys):
    from dask.distributed import LocalCluster

    monkeypatch.setattr(sweep_cluster, "WORKER_TIMEOUT", 0.5)
    with LocalCluster(n_workers=0, processes=False, protocol="tcp://", host="127.0.0.1",
                      dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert main(["sweep", "radio", "--scheduler", address, "--quiet", "--out",
                     str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith(f"--scheduler {address}: no worker joined the scheduler within 0.5 s")
    assert len(err.splitlines()) == 1


# -- impossible set-ups ------------------------------------------------------------------------

@pytest.mark.parametrize("overrides, message", [
    (["strategy.d_min=2", "strategy.d_max=3"], "key 'start.points': the start formation does "
     "not fit (strategy.d_min = 2): robot 2 at (6.05, 2.7) is outside the arena [0, 4.8] x "
     "[0, 5.4]"),
    (_positions((5.0, 2.7), (4.0, 2.7), (3.7, 2.7)),
     "key 'start.positions': robot 0 at (5, 2.7) is outside the arena"),
    (_positions((3.4, 2.7), (4.0, 2.7), (ARENA_RIGHT - R + 1e-3, 2.7)),
     f"robot 2 at (4.723, 2.7) is inside a wall: its body (r = {R:.3g} m) crosses the arena's "
     "edge"),
    (_positions((3.4, 2.7), (4.0, 2.7), (4.0 + 2 * R - 1e-3, 2.7)),
     f"robots 1 and 2 overlap: {2 * R - 1e-3:.3g} m apart, less than two body radii 2 r = "
     f"{2 * R:.3g} m"),
])
def test_an_arena_start_that_cannot_be_run_is_refused_before_the_run(tmp_path, monkeypatch,
                                                                     capsys, overrides, message):
    monkeypatch.chdir(tmp_path)
    argv = ["run", "arena-star", "--out", str(tmp_path / "out")]
    for item in overrides:
        argv += ["--set", item]
    _refused(tmp_path, capsys, argv, message)


def test_bodies_just_clear_of_the_wall_and_of_each_other_start(make_world):
    gap = 2 * R + 1e-6
    right = ARENA_RIGHT - R - 1e-6
    world = make_world("arena-star", *_positions((3.4, 2.7), (right - gap, 2.7), (right, 2.7)))
    assert np.hypot(*np.diff(world.initial_poses[1:, :2], axis=0)[0]) == pytest.approx(gap)


def test_kinematic_robots_are_points_checked_against_the_domain_only(make_world, tmp_path,
                                                                     monkeypatch, capsys):
    world = make_world("star", *_positions((4.0, 2.7), (4.0, 2.7), (4.8, 2.7)))
    assert world.initial_poses[0, 0] == world.initial_poses[1, 0] == 4.0
    monkeypatch.chdir(tmp_path)
    argv = ["run", "star", "--out", str(tmp_path / "out")]
    for item in _positions((4.0, 2.7), (4.0, 2.7), (4.81, 2.7)):
        argv += ["--set", item]
    _refused(tmp_path, capsys, argv, "robot 2 at (4.81, 2.7) is outside the flow's domain "
             "[0, 4.8] x [0, 5.4]")
    with pytest.raises(UsageError, match="the start formation does not fit \\(strategy.d_min = "
                       "20\\): robot 0 at \\(-15.95, 2.7\\)"):
        make_world("star", "strategy.d_min=20", "strategy.d_max=30")


# -- scores over the valid samples -------------------------------------------------------------

def test_a_run_that_ends_early_reports_the_share_of_its_duration_it_scored(tmp_path):
    """The diverging saddle run (tests/testbed/run/test_runs.py): every recorded sample is in the
    domain, and they are a fraction of the 200 periods of its 20 s."""
    scn = load_scenario("saddle", [*_positions((4.2, 2.0), (4.5, 2.0), (4.7, 2.0)),
                                   "duration=20"])
    summary = execute(scn, tmp_path / "run", figures=False)
    steps = len(np.load(tmp_path / "run" / "run.npz")["t"])
    assert summary["status"] == "diverged" and steps < 200
    assert summary["metrics"]["valid_fraction"] == steps / 200
    assert summary["metrics"]["straddle_fraction"] == 0.0


def test_a_completed_run_is_valid_throughout(tmp_path):
    summary = execute(load_scenario("star", ["duration=2"]), tmp_path / "run", figures=False)
    assert summary["status"] == "completed" and summary["metrics"]["valid_fraction"] == 1.0


def test_a_run_with_no_valid_sample_has_no_straddle_fraction(make_world):
    """A robot put outside the domain after the world was built (such a start is refused): its
    one sample is invalid, so no score is reported, never a straddle of 100 %."""
    world = make_world("star", "duration=5")
    world.initial_poses = world.initial_poses.copy()
    world.initial_poses[2, :2] = (5.0, 2.7)
    record = run_world(world)
    assert record.status == "diverged" and len(record.series["t"]) == 1
    m = summarize(world, record)["metrics"]
    assert m["valid_fraction"] == 0.0
    assert m["straddle_fraction"] is None and m["c_error_mean"] is None
    assert m["c_error_mean_dmin"] is None and m["first_straddle_loss_t"] is None


# -- the manifold's end ------------------------------------------------------------------------

def test_the_static_gyre_team_reaches_the_edge_where_its_separatrix_meets_the_wall(tmp_path):
    """The separatrix of the steady gyre meets the bottom wall y = 0 near x = 50; the team,
    started on it at y = 40, descends it, straddling, and its L leaves the domain there just
    after t = 4 (the shipped run ends at t = 4, so it is run a little longer)."""
    out = tmp_path / "run"
    assert main(["run", "double-gyre-static", "--set", "duration=4.5", "--quiet", "--no-report",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "reached_edge"
    fault = summary["faults"][0]
    assert [(f["kind"], f["robot"]) for f in summary["faults"]] == [("left_domain", 0)]
    assert 4.0 < fault["t"] < 4.1
    x, y = (float(v) for v in fault["detail"].split(")")[0].strip("at (").split(","))
    assert y < 0 and np.hypot(x - 50.0, y) < EDGE_REACH * 2.0
    m = summary["metrics"]
    assert m["valid_fraction"] == pytest.approx(4.02 / 4.5, abs=0.01)
    assert m["straddle_fraction"] == 1.0
