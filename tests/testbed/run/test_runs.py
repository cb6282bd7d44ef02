"""Whole runs of the paper's strategy on the kinematic model: the paper's claims as properties.

Where the literal strategy holds (docs/paper-readings.md, "What the literal tracker
can and cannot do"), the claims are asserted; where it fails, the failure is asserted
too, so that the testbed keeps showing it.
"""

import json

import numpy as np
import pytest

from testbed.cli import main
from testbed.groundtruth.truth import TruthRecord
from testbed.run.rundir import execute
from testbed.settings.scenario import load_scenario


def _run(tmp_path, name, *overrides, seed=None):
    out = tmp_path / name
    summary = execute(load_scenario(name, list(overrides), seed), out, figures=False)
    return summary, out


def test_linear_saddle_keeps_the_straddle_with_zero_error(tmp_path):
    summary, _ = _run(tmp_path, "saddle")
    m = summary["metrics"]
    assert summary["status"] == "completed"
    assert m["straddle_fraction"] == 1.0
    assert m["c_error_max"] < 1e-9


def test_unstable_manifold_of_the_saddle_on_the_reversed_flow(tmp_path):
    summary, _ = _run(tmp_path, "saddle-unstable")
    m = summary["metrics"]
    assert m["straddle_fraction"] == 1.0
    assert m["c_error_max"] < 1e-9


def test_weak_star_keeps_the_straddle_for_a_full_lap(tmp_path):
    summary, _ = _run(tmp_path, "star")
    m = summary["metrics"]
    lap = 2 * np.pi * 1.5 * 1.05  # about the star's perimeter in metres
    assert m["arc_speed"] * m["duration"] > lap
    assert m["straddle_fraction"] == 1.0
    assert m["c_error_mean"] < 0.01


def test_strong_star_shows_the_literal_tracker_failing(tmp_path):
    summary, _ = _run(tmp_path, "star-strong")
    assert summary["metrics"]["straddle_fraction"] < 0.9


def test_noisy_periodic_double_gyre_keeps_the_straddle_until_the_bottom_saddle(tmp_path):
    """Fig. 5's run: the straddle holds while the team descends the separatrix and is
    lost near the bottom saddle point (t ~ 3.5), where the flow along the manifold
    vanishes and the literal tracker, like at the linear saddle's point, has
    nothing to follow (docs/paper-readings.md, "What the literal tracker can and cannot do")."""
    summary, out = _run(tmp_path, "double-gyre")
    m = summary["metrics"]
    assert summary["status"] == "completed"
    run = np.load(out / "run.npz")
    assert m["first_straddle_loss_t"] > 3.2
    assert run["true_xy"][np.searchsorted(run["t"], 3.2), 1, 1] < 10.0  # C near the bottom
    assert 0.8 < m["straddle_fraction"] < 1.0


def test_same_seed_same_run_and_another_seed_another_run(tmp_path):
    _, a = _run(tmp_path / "a", "star", "duration=10", "noise.environmental=0.005", seed=3)
    _, b = _run(tmp_path / "b", "star", "duration=10", "noise.environmental=0.005", seed=3)
    _, c = _run(tmp_path / "c", "star", "duration=10", "noise.environmental=0.005", seed=4)
    ra, rb, rc = (np.load(d / "run.npz") for d in (a, b, c))
    assert set(ra.files) == set(rb.files)
    for key in ra.files:
        np.testing.assert_array_equal(ra[key], rb[key])
    assert not np.array_equal(ra["true_xy"], rc["true_xy"])


def test_run_directory_holds_the_documented_files(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "star", "--set", "duration=3", "--out", str(out), "--quiet"]) == 0
    assert {p.name for p in out.iterdir()} == {"scenario.toml", "run.npz", "run.csv", "run.nc",
                                               "summary.json", "trajectories.png", "truth.npz",
                                               "report.html", ".lcs-testbed"}
    truth = TruthRecord.load(out / "truth.npz")
    star = truth.polylines(0.0)[0]
    radius = np.hypot(star[:, 0] - 2.4, star[:, 1] - 2.7)
    theta = np.arctan2(star[:, 1] - 2.7, star[:, 0] - 2.4)
    np.testing.assert_allclose(radius, 1.5 * (1 + 0.1 * np.cos(5 * theta)), atol=1e-9)
    run = np.load(out / "run.npz")
    steps = 30
    assert run["t"].shape == (steps,)
    for key in ("true_xy", "measured_xy", "measured_uv", "command"):
        assert run[key].shape == (steps, 3, 2)
    assert run["mode"].shape == (steps, 3) and run["estimate_xy"].shape == (steps, 1, 2)
    metrics = json.loads((out / "summary.json").read_text())["metrics"]
    for key in ("c_error_mean", "c_error_p95", "c_error_max", "estimate_error_mean",
                "straddle_fraction", "first_straddle_loss_t", "arc_speed", "active_fraction",
                "saturation_fraction", "d_min"):
        assert key in metrics
    rows = (out / "run.csv").read_text().splitlines()
    assert len(rows) == 1 + steps * 3


def test_the_resolved_scenario_repeats_the_run_bit_for_bit(tmp_path):
    first = tmp_path / "first"
    assert main(["run", "sine", "--set", "duration=4", "--set", "noise.measurement=0.01",
                 "--seed", "11", "--out", str(first), "--quiet"]) == 0
    again = tmp_path / "again"
    assert main(["run", str(first / "scenario.toml"), "--out", str(again), "--quiet"]) == 0
    a, b = np.load(first / "run.npz"), np.load(again / "run.npz")
    for key in a.files:
        np.testing.assert_array_equal(a[key], b[key])


@pytest.mark.parametrize("argv, message", [
    (["run", "nope"], "unknown scenario"),
    (["run", "star", "--set", "strategy.qb_rule=sideways"], "qb_rule"),
    (["run", "star", "--set", "flow.lobes=0"], "lobes"),
    (["run", "star", "--set", "nonsense"], "expected key=value"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "never"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()
    assert not list(tmp_path.iterdir())


def test_a_team_that_leaves_the_flow_domain_ends_the_run_with_its_metrics(tmp_path):
    """All three robots start right of the saddle's stable manifold x = x0, so the straddle
    never holds. Over a control period h each robot holds its command (V, theta) and moves by
    x' = lam (x - x0) + V cos theta, y' = -lam (y - y0) + V sin theta, solved exactly:
    x(h) = x0 - c / lam + (x - x0 + c / lam) e^(lam h) with c = V cos theta, and y likewise
    with -lam. The run ends after the first period whose exact end leaves the 4.8 x 5.4 m
    domain, with one left_domain fault per robot outside, and is scored up to there."""
    summary, out = _run(tmp_path, "saddle", "start.kind=\"explicit\"",
                        "start.positions=[[4.2, 2.0], [4.5, 2.0], [4.7, 2.0]]", "duration=20")
    run = np.load(out / "run.npz")
    lam, x0, y0, h = 0.2, 2.4, 2.7, 0.1
    x, y = run["true_xy"][..., 0], run["true_xy"][..., 1]
    speed, heading = run["command"][..., 0], run["command"][..., 1]
    cx, cy = speed * np.cos(heading), speed * np.sin(heading)
    end_x = x0 - cx / lam + (x - x0 + cx / lam) * np.exp(lam * h)
    end_y = y0 + cy / lam + (y - y0 - cy / lam) * np.exp(-lam * h)
    np.testing.assert_allclose(x[1:], end_x[:-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(y[1:], end_y[:-1], rtol=0, atol=1e-12)
    inside = (end_x >= 0) & (end_x <= 4.8) & (end_y >= 0) & (end_y <= 5.4)
    assert inside[:-1].all() and not inside[-1].all()
    steps = len(run["t"])
    assert summary["status"] == "diverged"
    assert [(f["kind"], f["robot"]) for f in summary["faults"]] == \
        [("left_domain", int(i)) for i in np.flatnonzero(~inside[-1])]
    assert summary["faults"][0]["t"] == pytest.approx(steps * h)
    m = summary["metrics"]
    straddle = np.sign(x[:, 0] - x0) != np.sign(x[:, 2] - x0)
    assert m["straddle_fraction"] == straddle.mean() == 0.0
    assert m["first_straddle_loss_t"] == 0.0
    assert m["c_error_mean"] == pytest.approx(np.abs(x[:, 1] - x0).mean(), rel=1e-9)
    assert m["c_error_max"] == pytest.approx(np.abs(x[:, 1] - x0).max(), rel=1e-9)
    assert m["duration"] == pytest.approx((steps - 1) * h)
