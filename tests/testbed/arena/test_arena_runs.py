"""Arena scenarios through the same runner, strategy, recorder and metrics (PyBullet backend)."""

import numpy as np

from testbed.run.rundir import execute
from testbed.run.runner import run_world
from testbed.settings.scenario import load_scenario


def _run(tmp_path, name, *overrides, figures=False):
    out = tmp_path / name
    return execute(load_scenario(name, list(overrides)), out, figures=figures), out


def test_arena_star_tracks_like_the_kinematic_model(tmp_path):
    arena, out = _run(tmp_path, "arena-star")
    kinematic, _ = _run(tmp_path, "star")
    a, k = arena["metrics"], kinematic["metrics"]
    assert arena["status"] == "completed" and arena["faults"] == []
    assert a["straddle_fraction"] == 1.0
    assert abs(a["c_error_mean"] - k["c_error_mean"]) < 0.02
    run = np.load(out / "run.npz")
    steps = len(run["t"])
    assert run["wheel_speed"].shape == (steps, 3, 2)
    assert run["motor_torque"].shape == (steps, 3, 2)
    assert np.abs(run["wheel_speed"]).max() > 1.0


def test_arena_runs_repeat_bit_for_bit(tmp_path):
    _, a = _run(tmp_path / "a", "arena-sine", "duration=5", "localizer.position_sigma=0.003")
    _, b = _run(tmp_path / "b", "arena-sine", "duration=5", "localizer.position_sigma=0.003")
    ra, rb = np.load(a / "run.npz"), np.load(b / "run.npz")
    for key in ra.files:
        np.testing.assert_array_equal(ra[key], rb[key])


def test_a_robot_driven_into_a_wall_is_a_fault_and_the_run_finishes(tmp_path):
    summary, out = _run(tmp_path, "arena-saddle", "start.kind=\"explicit\"",
                        "start.positions=[[4.3, 1.0], [4.55, 1.0], [4.72, 1.0]]",
                        "duration=8")
    assert summary["status"] == "completed"
    assert "wall_contact" in {f["kind"] for f in summary["faults"]}
    assert len(np.load(out / "run.npz")["t"]) == 80


def test_several_teams_share_one_arena(tmp_path):
    summary, out = _run(tmp_path, "arena-teams", "duration=15", figures=True)
    run = np.load(out / "run.npz")
    assert run["true_xy"].shape[1:] == (9, 2)
    assert run["estimate_xy"].shape[1:] == (3, 2)
    assert summary["metrics"]["straddle_fraction"] == 1.0
    assert (out / "trajectories.png").stat().st_size > 0


def test_a_robot_leaving_the_arena_is_one_fault_however_many_stages_see_it(make_world):
    """The arena's walls and the flow's domain both see a straddler that is 1.25 m past the
    arena's right wall (put there after the world was built: such a start is refused): the
    runner merges them into one left_domain fault and ends the run after one period."""
    world = make_world("arena-star", "duration=5")
    world.initial_poses = world.initial_poses.copy()
    world.initial_poses[2, :2] = (6.05, 2.7)
    record = run_world(world)
    assert record.status == "diverged" and len(record.series["t"]) == 1
    assert [(f.kind, f.robot) for f in record.faults] == [("left_domain", 2)]
