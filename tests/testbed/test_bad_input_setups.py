"""Bad set-ups tried as a new user would: starts the team cannot have, starts on no-go cells of
gridded data, PIV frames as text files round them, and sizes no run could afford. Each is one
line naming where it came from, the key and what is allowed, exit 2, nothing written
(docs/design.md "Settings", README "Gridded data")."""

import json

import numpy as np
import pytest

from testbed.cli import main
from testbed.flows.data import grid as grid_module
from testbed.flows.data.grid import UNIFORM_TOLERANCE
from testbed.flows.data.piv import read_piv
from testbed.run.start import FAR
from testbed.settings.scenario import MAX_ROBOT_PERIODS, MAX_ROBOTS
from testbed.settings.seeds import MAX_SEEDS
from testbed.sim.settings import MAX_STEPS_PER_PERIOD
from testbed.studies.sweep_spec import MAX_SWEEP_RUNS


def _refused(tmp_path, capsys, argv, *parts):
    """``argv`` exits 2 with one line on stderr holding every one of ``parts``, writing
    nothing."""
    before = set(tmp_path.rglob("*"))
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for part in parts:
        assert part in err, err
    assert set(tmp_path.rglob("*")) == before


# --- starts ------------------------------------------------------------------------------------

def test_a_start_point_outside_the_flow_domain_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    arg = "start.points=[[100.0, 100.0]]"
    _refused(tmp_path, capsys, ["run", "star", "--set", arg, "--set", "duration=2"],
             f"--set {arg}: key 'start.points': point 0 (100, 100) is outside the flow's "
             "domain [0, 4.8] x [0, 5.4]")


def test_an_arena_start_point_in_a_wall_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    arg = "start.points=[[4.75, 2.7]]"
    _refused(tmp_path, capsys, ["check", "arena-star", "--set", arg],
             f"--set {arg}: key 'start.points': point 0 (4.75, 2.7) is inside a wall")


def test_a_start_point_far_from_the_truth_is_refused_naming_the_file(tmp_path, monkeypatch,
                                                                     capsys):
    """The star's boundary is 1.7 m from the arena's corner: more than FAR d_min."""
    monkeypatch.chdir(tmp_path)
    scenario = tmp_path / "corner.toml"
    scenario.write_text('name = "corner"\n[flow]\nslug = "star"\n'
                        '[start]\npoints = [[0.2, 0.2]]\n')
    _refused(tmp_path, capsys, ["run", str(scenario), "--set", "duration=2"],
             f"{scenario}: key 'start.points': point 0 (0.2, 0.2) is ",
             f"allowed at most {FAR:g} d_min")


def test_a_start_point_moved_onto_the_truth_is_reported_in_the_summary(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "star", "--set", "start.points=[[3.5, 2.7]]", "--set", "duration=2",
                 "--quiet", "--out", "moved"]) == 0
    (move,) = json.loads((tmp_path / "moved" / "summary.json").read_text())["start"]
    assert move["requested"] == [3.5, 2.7]
    assert move["distance"] == np.hypot(*np.subtract(move["used"], move["requested"])) > 0.4
    assert move["distance_d_min"] == move["distance"] / 0.3
    with np.load(tmp_path / "moved" / "run.npz") as run:
        assert np.allclose(run["true_xy"][0, 1], move["used"])  # C, the chain's centre


# --- gridded data: no-go cells -----------------------------------------------------------------

GRIDDED = """
name = "saddle-grid"
duration = {duration}

[flow]
slug = "gridded"
path = "{path}"

[truth]
kind = "curve"
path = "manifold.npz"

[strategy]
d_min = 0.5
d_max = 1.0

[start]
points = [[2.4, {y}]]
"""


def _saddle_grid(tmp_path, nan_from: float, nan_to: float = 5.4, half_width: float = 0.4):
    """A saddle on a 0.2 m grid of 25 x 28 nodes (stable manifold x = 2.4, drawn as the truth),
    with NaN (no-go) nodes y in [``nan_from``, ``nan_to``], x within ``half_width`` of 2.4."""
    x, y = np.arange(25) * 0.2, np.arange(28) * 0.2
    xx, yy = np.meshgrid(x, y)
    u, v = 0.2 * (xx - 2.4), -0.2 * (yy - 2.7)
    land = ((np.abs(xx - 2.4) < half_width + 0.01) & (yy > nan_from - 0.01)
            & (yy < nan_to + 0.01))
    u[land], v[land] = np.nan, np.nan
    np.savez(tmp_path / "saddle.npz", t=np.zeros(1), x=x, y=y, u=u[None], v=v[None])
    np.savez(tmp_path / "manifold.npz", points=np.array([[2.4, 0.0], [2.4, 5.4]]))


def test_a_start_on_no_go_cells_is_refused_before_the_run(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _saddle_grid(tmp_path, nan_from=4.0)
    scenario = tmp_path / "grid.toml"
    scenario.write_text(GRIDDED.format(path="saddle.npz", duration=2.0, y=4.5))
    _refused(tmp_path, capsys, ["run", str(scenario)],
             f"{scenario}: key 'start.points': the start formation does not fit",
             "is on a no-go cell", "start off NaN cells")


def test_a_robot_reaching_no_go_cells_mid_run_is_still_aground(tmp_path, monkeypatch):
    """The saddle carries the chain down its stable manifold from y = 4.5 into a band of NaN
    nodes across the grid at y in [3.2, 3.6]: faults recorded, and the run ends normally."""
    monkeypatch.chdir(tmp_path)
    _saddle_grid(tmp_path, nan_from=3.2, nan_to=3.6, half_width=5.0)
    scenario = tmp_path / "grid.toml"
    scenario.write_text(GRIDDED.format(path="saddle.npz", duration=5.0, y=4.5))
    assert main(["run", str(scenario), "--quiet", "--out", "run"]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    aground = [f for f in summary["faults"] if f["kind"] == "aground"]
    assert aground and all("no-go cell" in f["detail"] and f["t"] > 0 for f in aground)
    with np.load(tmp_path / "run" / "run.npz") as run:
        assert np.all(np.isfinite(run["true_xy"]))


# --- PIV frames --------------------------------------------------------------------------------

def _piv_frames(tmp_path, step: float, fmt: str, frames: int = 3, shift: float = 0.0) -> list:
    """``frames`` PIV frames of 25 x 28 nodes ``step`` apart, written by ``numpy.savetxt`` with
    ``fmt``; node x[3] moved by ``shift`` steps. Returns each frame's rows as written."""
    x, y = np.meshgrid(np.arange(25) * step, np.arange(28) * step)
    x[:, 3] += shift * step
    tables = []
    for k in range(frames):
        path = tmp_path / f"frame_{k:03d}.txt"
        u, v = 0.1 * np.sin(x + k), 0.05 * np.cos(y - k)
        np.savetxt(path, np.column_stack([a.ravel() for a in (x, y, u, v)]), fmt=fmt)
        tables.append(np.loadtxt(path))
    return tables


def _piv_scenario(tmp_path):
    """A scenario on the PIV frames ``frame_*.txt`` of ``tmp_path``, half a second apart."""
    np.savez(tmp_path / "manifold.npz", points=np.array([[2.4, 0.0], [2.4, 5.4]]))
    scenario = tmp_path / "piv.toml"
    scenario.write_text(GRIDDED.format(path="frame_*.txt", duration=2.0, y=4.5)
                        .replace('path = "frame_*.txt"', 'path = "frame_*.txt"\n'
                                 'frame_interval = 0.5'))
    return scenario


@pytest.mark.parametrize("fmt", ["%.18e", "%.4f"])
@pytest.mark.parametrize("step", [0.2, 0.25])
def test_piv_frames_on_an_ordinary_grid_load_as_written(tmp_path, step, fmt):
    tables = _piv_frames(tmp_path, step, fmt)
    grid = read_piv(str(tmp_path / "frame_*.txt"), frame_interval=0.5)
    assert grid.u.shape == (3, 28, 25)
    for axis, written in ((grid.x, tables[0][:, 0]), (grid.y, tables[0][:, 1])):
        nodes = np.unique(written)
        assert np.array_equal(axis, np.linspace(nodes[0], nodes[-1], nodes.size))  # snapped
        assert np.allclose(axis, nodes, rtol=0, atol=1e-12)
    for k, table in enumerate(tables):
        assert np.array_equal(grid.u[k].ravel(), table[:, 2])
        assert np.array_equal(grid.v[k].ravel(), table[:, 3])


def test_piv_frames_off_a_uniform_grid_are_refused_naming_the_file(tmp_path, monkeypatch,
                                                                   capsys):
    monkeypatch.chdir(tmp_path)
    _piv_frames(tmp_path, 0.2, "%.6f", shift=0.3)
    scenario = _piv_scenario(tmp_path)
    _refused(tmp_path, capsys, ["check", str(scenario)], "frame_*.txt",
             "'x' must be uniformly spaced: value 3 (0.66) is 0.3 steps off the uniform axis, "
             f"allowed {UNIFORM_TOLERANCE:g}")


# --- sizes -------------------------------------------------------------------------------------

@pytest.mark.parametrize("scenario, overrides, message", [
    ("star", ["strategy.robots=100001"],
     f"key 'strategy.robots': 100001 robots, more than the {MAX_ROBOTS} a world may hold"),
    ("arena-teams", ["start.spacing=0.05", "strategy.robots=101"],
     f"key 'strategy.robots': 3 teams of 101 robots = 303, more than the {MAX_ROBOTS}"),
    ("star", ["duration=1e5"],
     "key 'duration': 1000000 control periods x 3 robots = 3000000 robot-periods, more than the "
     f"{MAX_ROBOT_PERIODS} a run may record: at most 16666.6 with 3 robots"),
    ("star", ["kinematic.rk4_step=1e-5"],
     f"key 'kinematic.rk4_step' must give at most {MAX_STEPS_PER_PERIOD} steps per control "
     "period, got 10000"),
    ("arena-star", ["arena.physics_rate=24000.0"],
     f"key 'arena.physics_rate' must give at most {MAX_STEPS_PER_PERIOD} steps per control "
     "period, got 2400"),
    ("double-gyre", ["truth.levels=100000"],
     "key 'truth.levels' must be less than or equal to 200"),
    ("double-gyre", ['truth.kind="ftle-ridge"', "truth.nodes=100000"],
     "key 'truth.nodes' must be less than or equal to 2000"),
    ("arena-star-planar", ["cameras.resolution=[100000, 480]"],
     "key 'cameras.resolution[0]' must be less than or equal to 4096"),
    ("arena-star-planar", ["cameras.rate=1e6"], "key 'cameras.rate' must be less than or equal "
     "to 240"),
])
def test_a_size_no_run_could_afford_is_refused_at_once_with_the_limit(tmp_path, monkeypatch,
                                                                      capsys, scenario,
                                                                      overrides, message):
    monkeypatch.chdir(tmp_path)
    argv = ["run", scenario]
    for item in overrides:
        argv += ["--set", item]
    _refused(tmp_path, capsys, argv, f"--set {overrides[-1]}: ", message)


def test_more_seeds_than_a_set_may_name_are_refused_before_any_run(tmp_path, monkeypatch,
                                                                   capsys):
    monkeypatch.chdir(tmp_path)
    _refused(tmp_path, capsys, ["run", "star", "--seeds", "0:20000", "--set", "duration=0.1"],
             f"--seeds '0:20000': 20000 seeds, more than the {MAX_SEEDS} one set may name")


def test_a_sweep_of_more_runs_than_a_sweep_may_hold_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    spec = tmp_path / "big.toml"
    spec.write_text('name = "big"\nscenario = "star"\nseeds = 100\n[grid]\n'
                    f'"strategy.d_min" = {[round(0.1 * k, 1) for k in range(1, 11)]}\n'
                    f'"start.spacing" = {[round(0.5 + 0.1 * k, 1) for k in range(11)]}\n')
    _refused(tmp_path, capsys, ["sweep", str(spec), "--quiet"],
             f"{spec}: keys 'grid', 'random.samples' and 'seeds': 11000 runs (points x 100 "
             f"seeds), more than the {MAX_SWEEP_RUNS} a sweep may hold")


def test_piv_frames_of_more_values_than_a_grid_may_hold_are_refused_before_reading(
        tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(grid_module, "MAX_GRID_VALUES", 2000)  # 3 frames x 28 x 25 = 2100
    _piv_frames(tmp_path, 0.2, "%.6f")
    scenario = _piv_scenario(tmp_path)
    _refused(tmp_path, capsys, ["check", str(scenario)], "frame_*.txt: 3 frames x 28 x 25 nodes "
             "= 2100 values, more than the 2000 a grid may hold")
