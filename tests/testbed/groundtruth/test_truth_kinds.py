"""The truth kinds (docs/design.md "Ground truth and scores") and the error series of a run.

A closed curve file of the star boundary scores a run as the analytic truth does; the zero level
of gamma sampled on a grid does too, to the grid's interpolation error; a moving curve is
interpolated in time; the PIM truth follows a manifold that crosses a height three times, to the
accuracy its resolution check promises; the FTLE-ridge truth lies on the gyre's manifold;
``run.npz`` holds ``c_error``, ``side``, ``straddle_ok`` and ``estimate_error``, from which the
summary is computed.
"""

import json

import numpy as np
import pytest

from testbed.cli import main
from testbed.errors import UsageError
from testbed.flows import make_flow
from testbed.flows.base import Box
from testbed.groundtruth.manifold import manifold
from testbed.groundtruth.polylines import hausdorff, project
from testbed.groundtruth.truth_analytic import CurveTruth
from testbed.groundtruth.truth_curve import PolylineTruth, read_curve
from testbed.groundtruth.truth_pim import ManifoldTruth
from testbed.groundtruth.truth_ridge import RidgeTruth
from testbed.run.rundir import execute, simulate
from testbed.run.world import build_world, scenario_truth
from testbed.scoring.metrics import ERROR_SERIES, error_series, valid_samples
from testbed.settings.scenario import build_flow, load_scenario

STAR = make_flow("star")
GAMMA = STAR.analytic_boundary(stable=True)


def _star_file(path, samples: int, reverse: bool = False, **extra) -> str:
    line = GAMMA.polyline(samples)
    np.savez(path, points=line[::-1] if reverse else line, **extra)
    return str(path)


def _exact_distance(points: np.ndarray) -> np.ndarray:
    """Distance to gamma = 0 from a polyline of 400001 vertices: its chord error, kappa h^2 / 8,
    is below 1e-9 on the star."""
    return project(GAMMA.polyline(400001), points).distance


def test_a_closed_curve_file_scores_a_run_as_the_exact_star_does(tmp_path):
    # a clockwise file of 4001 vertices: turned counter-clockwise, its inside is gamma < 0
    path = _star_file(tmp_path / "star.npz", 4001, reverse=True)
    scn = load_scenario("star", ['truth.kind="curve"', f'truth.path="{path}"', "duration=30"])
    with build_world(scn) as world:
        assert isinstance(world.truth, PolylineTruth) and world.truth.closed
        record, summary = simulate(world)
        series = record.series
        trackers = world.triples[:, 1]
    xy = series["true_xy"]
    # the polyline's chord error bounds the difference of distances
    chords = GAMMA.polyline(4001)
    sagitta = _exact_distance(0.5 * (chords[1:] + chords[:-1])).max()
    assert 0 < sagitta < 1e-4
    exact_c = _exact_distance(xy[:, trackers])
    np.testing.assert_allclose(series["c_error"], exact_c, rtol=0, atol=sagitta + 1e-9)
    np.testing.assert_allclose(series["estimate_error"], _exact_distance(series["estimate_xy"]),
                               rtol=0, atol=sagitta + 1e-9)
    exact_side = np.sign(GAMMA.gamma(xy)).astype(np.int8)
    clear = _exact_distance(xy) > sagitta
    assert clear[:, [0, 2]].all()  # the straddlers are well off the curve
    np.testing.assert_array_equal(series["side"][clear], exact_side[clear])
    exact_ok = exact_side[:, 0].astype(int) * exact_side[:, 2] < 0
    np.testing.assert_array_equal(series["straddle_ok"][:, 0], exact_ok)
    metrics = summary["metrics"]
    assert metrics["straddle_fraction"] == pytest.approx(exact_ok.mean(), abs=0)
    assert metrics["c_error_mean"] == pytest.approx(exact_c.mean(), abs=sagitta)


def test_a_levelset_of_gamma_is_the_star_to_its_grid_error(tmp_path):
    box = STAR.domain
    x, y = np.linspace(box.xmin, box.xmax, 193), np.linspace(box.ymin, box.ymax, 217)
    field = GAMMA.gamma(np.stack(np.meshgrid(x, y), axis=-1))
    np.savez(tmp_path / "gamma.npz", x=x, y=y, field=field)
    scn = load_scenario("star", ['truth.kind="levelset"', f'truth.path="{tmp_path / "gamma.npz"}"',
                                 "duration=1"])
    with build_world(scn) as world:
        truth = world.truth
    exact = CurveTruth(GAMMA, box)
    points = np.random.default_rng(0).uniform([0.3, 0.3], [4.5, 5.1], (1, 4000, 2))
    t = np.zeros(1)
    # bilinear contouring of a smooth field: error ~ h^2 |hessian| / |grad|, h = 0.025 here
    np.testing.assert_allclose(truth.distance(t, points), exact.distance(t, points), atol=2e-3)
    clear = exact.distance(t, points) > 2e-3
    np.testing.assert_array_equal(truth.side(t, points)[clear], exact.side(t, points)[clear])
    assert truth.period == pytest.approx(exact.period, rel=1e-3)
    point, normal = truth.anchor(np.array([4.05, 2.7]))
    assert abs(GAMMA.gamma(point)) < 1e-3 and GAMMA.gamma(point + 0.01 * normal) > 0
    outside = np.array([[[-1.0, 2.0]]])
    assert truth.side(t, outside)[0, 0] == 0


def test_a_moving_open_curve_is_interpolated_in_time_and_has_no_side_past_its_ends(tmp_path):
    # a segment from (0, 0) to (0, 2) at t = 0 that has moved to x = 1 at t = 10
    points = np.array([[[0.0, 0.0], [0.0, 2.0]], [[1.0, 0.0], [1.0, 2.0]]])
    np.savez(tmp_path / "moving.npz", points=points, t=np.array([0.0, 10.0]))
    truth = read_curve(str(tmp_path / "moving.npz"), Box(-5, 5, -5, 5))
    assert not truth.closed and truth.period is None
    t = np.array([0.0, 5.0, 10.0, 20.0])
    probe = np.broadcast_to(np.array([[2.0, 1.0], [0.25, 1.0], [0.5, 3.0]]), (4, 3, 2))
    np.testing.assert_allclose(truth.distance(t, probe)[:, 0], [2.0, 1.5, 1.0, 1.0])
    # right of the upward segment is +1; held after the last time
    np.testing.assert_array_equal(truth.side(t, probe), [[1, 1, 0], [1, -1, 0], [1, -1, 0],
                                                         [1, -1, 0]])
    np.testing.assert_allclose(truth.line(5.0), [[0.5, 0.0], [0.5, 2.0]])


def test_what_testbed_pim_writes_is_a_curve_truth(tmp_path):
    out = tmp_path / "pim"
    assert main(["pim", "saddle", "--segment", "1.9,3.5,2.95,3.6", "--region", "0,4.8,0.5,5.4",
                 "--out", str(out)]) == 0
    with np.load(out / "manifold.npz") as data:
        assert not bool(data["closed"])
    truth = read_curve(str(out / "manifold.npz"), Box(0, 4.8, 0, 5.4))
    assert not truth.closed
    probe = np.array([[[2.5, 3.0], [2.2, 3.0]]])
    np.testing.assert_allclose(truth.distance(np.zeros(1), probe), [[0.1, 0.2]], atol=1e-4)
    assert truth.side(np.zeros(1), probe)[0, 0] == -truth.side(np.zeros(1), probe)[0, 1] != 0


@pytest.mark.parametrize("content, message", [
    ({"x": np.zeros(3)}, "no array 'points'"),
    ({"points": np.zeros((4, 3))}, "'points' must be (n, 2) or (nt, n, 2)"),
    ({"points": np.zeros((2, 4, 2))}, "no array 't'"),
    ({"points": np.zeros((2, 4, 2)), "t": np.array([1.0, 0.0])}, "'t' must be 2 increasing"),
])
def test_bad_curve_files_are_one_line_errors(tmp_path, content, message):
    np.savez(tmp_path / "bad.npz", **content)
    with pytest.raises(UsageError, match="truth") as err:
        read_curve(str(tmp_path / "bad.npz"), Box(0, 1, 0, 1))
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_pim_truth_follows_a_manifold_that_crosses_a_height_three_times_to_its_accuracy():
    # the sine boundary, strongly repelling (a = 1): its stable manifold is y = y0 + A sin(k x)
    flow, d_min = make_flow("sine", a=1.0), 0.3
    curve = flow.analytic_boundary(stable=True)
    truth = ManifoldTruth(flow, Box(0.3, 4.5, 1.9, 3.5), [1.2, 2.7], 0.3, every=1.0,
                          duration=0.5, horizon=5.0, levels=6, window=flow.domain, d_min=d_min)
    line = truth.line(0.0)
    # the resolution check's promise: within 0.01 d_min of the converged (exact) curve
    assert truth.converged_by < 0.01 * d_min
    assert hausdorff(line, curve.polyline(20001), common=True) < 0.01 * d_min
    assert np.count_nonzero(np.diff(np.sign(line[:, 1] - 2.7))) >= 3
    # one height, both sides, each as the sign of gamma
    probe = np.array([[[0.6, 3.0], [1.8, 3.0], [3.0, 3.0], [1.8, 2.4]]])
    np.testing.assert_array_equal(truth.side(np.zeros(1), probe), np.sign(curve.gamma(probe)))
    np.testing.assert_array_equal(np.sign(curve.gamma(probe)), [[-1, 1, -1, 1]])
    point, normal = truth.anchor(np.array([1.2, 2.7]))
    assert abs(curve.gamma(point)) < 1e-3 and normal @ curve.grad(point) > 0


def test_the_pim_truth_closes_a_loop_around_a_no_go_island(tmp_path):
    # a repelling unit circle on a grid, with land (NaN cells) inside: inside points escape to
    # the island, outside ones to D's walls, so the stable manifold is the closed circle
    x = y = np.linspace(-2.0, 2.0, 81)
    gx, gy = np.meshgrid(x, y)
    r = np.hypot(gx, gy)
    u, v = (r - 1) * gx, (r - 1) * gy
    u[r < 0.3] = v[r < 0.3] = np.nan
    np.savez(tmp_path / "island.npz", t=np.zeros(1), x=x, y=y, u=u[None], v=v[None])
    flow, d_min = make_flow("gridded", path=str(tmp_path / "island.npz")), 0.2
    truth = ManifoldTruth(flow, Box(-1.9, 1.9, -1.9, 1.9), [1.0, 0.0], 0.4, every=1.0,
                          duration=0.5, horizon=20.0, levels=6, window=flow.domain, d_min=d_min)
    assert truth.closed and truth.period == pytest.approx(2 * np.pi, rel=0.01)
    line = truth.line(0.0)
    assert np.array_equal(line[0], line[-1])
    assert np.abs(np.hypot(*line.T) - 1).max() < 0.01 * d_min
    probe = np.array([[[0.0, 0.5], [0.0, 1.5], [0.5, 0.0], [-1.5, 0.2]]])
    np.testing.assert_array_equal(truth.side(np.zeros(1), probe), [[-1, 1, -1, 1]])


def test_the_ftle_ridge_truth_lies_on_the_gyre_manifold_within_one_and_a_half_grid_spacings():
    scn = load_scenario("double-gyre", ['truth.kind="ftle-ridge"', "truth.horizon=8.0",
                                        "duration=0.3"])
    flow = build_flow(scn)
    truth = scenario_truth(scn, flow)
    assert isinstance(truth, RidgeTruth) and len(truth.times) == 3
    spacing = truth.grid.x[1] - truth.grid.x[0]
    # PIM points of the same manifold, exact to 1e-6 of D, away from the walls of D (whose FTLE
    # is high too: the ridge bends into the bottom wall within a few spacings of it)
    (pim,) = manifold(flow, [[38.0, 40.0], [62.0, 40.0]], Box(30, 70, 0, 50), 0.0,
                      spacing=2.0, t_max=10.0, tol=4e-5)
    inner = pim[(pim[:, 1] > 2.0) & (pim[:, 1] < 45.0)]
    assert len(inner) > 15
    gap = truth.distance(np.zeros(1), inner[None])
    assert gap.max() < 1.5 * spacing
    assert np.median(gap) < 0.5 * spacing


def test_a_closed_truth_has_its_winding_inside_and_its_perimeter():
    theta = np.linspace(0, 2 * np.pi, 721)[:-1]
    circle = np.column_stack([np.cos(theta), np.sin(theta)])
    truth = PolylineTruth(Box(-2, 2, -2, 2), np.zeros(1), circle[::-1][None], closed=True)
    assert truth.period == pytest.approx(2 * np.pi, rel=1e-5)
    probe = np.array([[[0.0, 0.0], [0.5, 0.5], [1.5, 0.0], [0.0, -1.2]]])
    np.testing.assert_array_equal(truth.side(np.zeros(1), probe), [[-1, -1, 1, 1]])
    np.testing.assert_allclose(truth.distance(np.zeros(1), probe), [[1.0, 1 - np.sqrt(0.5), 0.5,
                                                                     0.2]], atol=1e-5)
    point, normal = truth.anchor(np.array([2.0, 0.0]))
    np.testing.assert_allclose(point, [1.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(normal, [1.0, 0.0], atol=1e-2)
    record = truth.record()
    assert np.array_equal(record.points[0, 0], record.points[0, -1])


def test_run_npz_holds_the_error_series_the_summary_is_computed_from(tmp_path):
    # two chains of five (two trackers each): per tracker, per robot, per team
    out = tmp_path / "run"
    scn = load_scenario("star", ["duration=8", "strategy.robots=5",
                                 "start.points=[[4.05, 2.7], [0.75, 2.7]]"])
    summary = execute(scn, out, figures=False)
    with np.load(out / "run.npz") as data:
        run = {key: data[key] for key in data.files}
    n_t = len(run["t"])
    assert run["c_error"].shape == (n_t, 4) and run["c_error"].dtype == np.float64
    assert run["side"].shape == (n_t, 10) and run["side"].dtype == np.int8
    assert run["straddle_ok"].shape == (n_t, 2) and run["straddle_ok"].dtype == np.bool_
    assert run["estimate_error"].shape == (n_t, 2) and run["estimate_error"].dtype == np.float64
    assert set(ERROR_SERIES) <= set(run)
    # the star's truth is defined everywhere: a side is 0 only on the curve (the trackers' start)
    zero = run["side"] == 0
    assert (np.abs(GAMMA.gamma(run["true_xy"][zero])) < 1e-12).all() and not zero[1:].any()
    with build_world(scn) as world:
        triples, teams, truth = world.triples, world.teams, world.truth
        valid = valid_samples(run, world.flow.domain)
    again = error_series(run, truth, triples, teams)
    for key in ERROR_SERIES:
        np.testing.assert_array_equal(again[key], run[key])
    held = run["side"][:, triples[:, 0]].astype(int) * run["side"][:, triples[:, 2]] < 0
    for team in range(2):
        np.testing.assert_array_equal(run["straddle_ok"][:, team],
                                      held[:, 2 * team:2 * team + 2].all(axis=1))
    metrics = json.loads((out / "summary.json").read_text())["metrics"]
    assert metrics == summary["metrics"]
    assert metrics["c_error_mean"] == pytest.approx(run["c_error"][valid].mean(), rel=1e-12)
    assert metrics["c_error_max"] == run["c_error"][valid].max()
    assert metrics["estimate_error_mean"] == pytest.approx(run["estimate_error"][valid].mean(),
                                                           rel=1e-12)
    assert metrics["straddle_fraction"] == pytest.approx(held[valid].mean(), rel=1e-12)


def test_a_team_of_three_scores_its_straddle_fraction_as_the_mean_of_straddle_ok(tmp_path):
    out, scn = tmp_path / "run", load_scenario("saddle", ["duration=3"])
    summary = execute(scn, out, figures=False)
    with np.load(out / "run.npz") as data:
        run = {key: data[key] for key in data.files}
    ok, c_error = run["straddle_ok"][:, 0], run["c_error"][:, 0]
    valid = valid_samples(run, build_flow(scn).domain)
    assert valid.any()
    metrics = summary["metrics"]
    assert metrics["straddle_fraction"] == pytest.approx(ok[valid].mean(), rel=1e-12)
    assert metrics["c_error_p95"] == pytest.approx(np.percentile(c_error[valid], 95), rel=1e-12)
