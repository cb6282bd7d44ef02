"""Ground truth against exact answers: the saddle's closed forms, the sine curve,
the double gyre's separatrix, hand-computed distances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from testbed.flows import Box, FlowError, TimeReversed, make_flow, sample_grid
from testbed.groundtruth import (
    Grid,
    PimError,
    Segments,
    advect,
    distance_to_polyline,
    escape_times,
    ftle,
    ftle_from_flow_map,
    manifold,
    manifold_point,
    project,
    propagate_triple,
    refine_triple,
    ridges,
    rk4_steps,
    side_of_polyline,
    wall_policy,
)

RATE, X0, Y0 = 0.2, 2.4, 2.7
ENGINES = ("numba", "numpy")


@pytest.fixture(scope="module")
def saddle():
    return make_flow("saddle")


@pytest.fixture(scope="module")
def steady_gyre():
    return make_flow("double-gyre", eps=0.0)


def saddle_map(xy, T):
    """The saddle's exact flow map."""
    return np.stack([X0 + (xy[..., 0] - X0) * math.exp(RATE * T),
                     Y0 + (xy[..., 1] - Y0) * math.exp(-RATE * T)], axis=-1)


# --- flow maps -------------------------------------------------------------------------------


def test_rk4_steps_follow_the_error_model(saddle):
    n, h = rk4_steps(saddle, 0.0, 10.0, tol=1e-6)
    expected = (120 * 1e-6 / RATE) ** 0.25 / RATE
    assert n == math.ceil(10.0 / expected)
    assert h == pytest.approx(10.0 / n)
    n_back, h_back = rk4_steps(saddle, 0.0, -10.0, tol=1e-6)
    assert (n_back, h_back) == (n, -h)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("T", [4.0, -4.0])
def test_advect_matches_the_saddle_flow_map(saddle, engine, T):
    xy = np.array([[2.0, 3.0], [3.1, 1.2], [X0, Y0], [0.5, 5.0]])
    got = advect(saddle, xy, 0.0, T, tol=1e-8, engine=engine)
    np.testing.assert_allclose(got, saddle_map(xy, T), rtol=0, atol=1e-6)


@pytest.mark.parametrize("engine", ENGINES)
def test_stop_holds_a_particle_where_it_crosses_the_wall(saddle, engine):
    # x(t) = 2.4 + 1.6 e^(0.2 t) reaches x = 4.8 at t = ln(1.5) / 0.2 = 2.03 and y stays y0.
    got = advect(saddle, [[4.0, Y0], [X0, 3.0]], 0.0, 5.0, boundary="stop", tol=1e-8,
                 engine=engine)
    assert got[0, 0] == pytest.approx(4.8, abs=1e-12)
    assert got[0, 1] == pytest.approx(Y0, abs=1e-12)
    assert got[1, 1] == pytest.approx(Y0 + 0.3 * math.exp(-1.0), abs=1e-6)


@pytest.mark.parametrize("engine", ENGINES)
def test_extend_holds_particles_one_domain_beyond_the_domain(saddle, engine):
    got = advect(saddle, [[4.0, Y0]], 0.0, 20.0, engine=engine)
    assert got[0, 0] == pytest.approx(4.8 + 4.8, abs=1e-12)
    far = advect(saddle, [[4.0, Y0]], 0.0, 5.0, reach=10.0, tol=1e-8, engine=engine)
    assert far[0, 0] == pytest.approx(X0 + 1.6 * math.exp(1.0), abs=1e-5)


def test_gridded_flows_stop_and_analytic_flows_extend(saddle, steady_gyre, tmp_path):
    gridded = make_flow("gridded", path=str(sample_grid(saddle, tmp_path / "saddle", 9, 9)))
    assert wall_policy(gridded) == "stop"
    assert wall_policy(TimeReversed(gridded)) == "stop"
    assert wall_policy(steady_gyre) == "extend"
    assert wall_policy(saddle) == "extend"
    assert wall_policy(saddle, "stop") == "stop"
    with pytest.raises(FlowError, match="boundary must be one of"):
        wall_policy(saddle, "wrap")
    held = advect(gridded, [[4.0, Y0]], 0.0, 5.0)
    assert held[0, 0] == pytest.approx(4.8, abs=1e-12)


# --- FTLE ------------------------------------------------------------------------------------


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("backward", [False, True])
def test_saddle_ftle_is_its_rate_everywhere(saddle, engine, backward):
    grid = Grid.covering(saddle.domain, 21)
    field = ftle(saddle, grid, 0.0, 5.0, backward=backward, tol=1e-7, engine=engine)
    assert field.shape == (grid.ny, grid.nx)
    assert np.max(np.abs(field - RATE)) < 1e-6


def test_ftle_error_follows_tol(saddle):
    grid = Grid.covering(saddle.domain, 11)
    for tol in (1e-3, 1e-5):
        assert np.max(np.abs(ftle(saddle, grid, 0.0, 5.0, tol=tol) - RATE)) <= tol


def test_ftle_of_a_shear_map_is_its_largest_singular_value():
    x, y = np.linspace(0, 1, 7), np.linspace(0, 2, 9)
    gx, gy = np.meshgrid(x, y)
    s, T = 3.0, 2.0
    phi = np.stack([gx + s * gy, gy], axis=-1)
    sigma_max = (s + math.sqrt(s * s + 4)) / 2
    np.testing.assert_allclose(ftle_from_flow_map(phi, x, y, T), math.log(sigma_max) / T,
                               rtol=1e-12)


def test_steady_gyre_forward_ridge_is_the_separatrix(steady_gyre):
    grid = Grid(steady_gyre.domain, 201, 101)
    field = ftle(steady_gyre, grid, 0.0, 15.0)
    main = max(ridges(field, grid.x, grid.y), key=len)
    assert np.median(np.abs(main[:, 0] - 1.0)) < 0.005
    assert np.max(np.abs(main[:, 0] - 1.0)) < 0.02
    assert np.ptp(main[:, 1]) > 0.8


def test_grid_validation_and_covering():
    with pytest.raises(FlowError, match="'nx' must be an integer >= 3"):
        Grid(Box(0, 1, 0, 1), 2, 10)
    grid = Grid.covering(Box(0, 2, 0, 1), 201)
    assert (grid.nx, grid.ny) == (201, 101)
    assert grid.points().shape == (101, 201, 2)


# --- ridges ----------------------------------------------------------------------------------


def test_ridge_of_an_oblique_crest_lies_on_it():
    x, y = np.linspace(0, 1, 61), np.linspace(0, 1, 51)
    gx, gy = np.meshgrid(x, y)
    distance = (gy - 0.3 - 0.4 * gx) / math.hypot(1, 0.4)
    field = np.exp(-(distance / 0.05) ** 2)
    lines = ridges(field, x, y)
    assert len(lines) == 1
    off = (lines[0][:, 1] - 0.3 - 0.4 * lines[0][:, 0]) / math.hypot(1, 0.4)
    assert np.max(np.abs(off)) < 0.1 * (x[1] - x[0])
    assert np.ptp(lines[0][:, 0]) > 0.9


def test_ridge_of_a_ring_is_closed():
    x = y = np.linspace(-1, 1, 81)
    gx, gy = np.meshgrid(x, y)
    field = np.exp(-((np.hypot(gx, gy) - 0.5) / 0.08) ** 2)
    (ring,) = ridges(field, x, y)
    np.testing.assert_array_equal(ring[0], ring[-1])
    assert np.max(np.abs(np.hypot(ring[:, 0], ring[:, 1]) - 0.5)) < 0.2 * (x[1] - x[0])


def test_flat_field_has_no_ridges():
    x, y = np.linspace(0, 1, 11), np.linspace(0, 1, 12)
    assert ridges(np.full((12, 11), 0.2) + 1e-14 * np.random.default_rng(0).random((12, 11)),
                  x, y) == []


# --- escape times and PIM triples ---------------------------------------------------------------


@pytest.mark.parametrize("engine", ENGINES)
def test_saddle_escape_times_are_exact(saddle, engine):
    # On y = y0 a point at x leaves D = [1, 4] x [1, 4] at x = 4 after ln(1.6 / (x - 2.4)) / rate.
    region = Box(1.0, 4.0, 1.0, 4.0)
    for xs in (np.array([2.5, 3.0, 3.9]), np.linspace(2.45, 3.95, 300)):  # serial, parallel
        times, walls = escape_times(saddle, np.stack([xs, np.full(len(xs), Y0)], -1), 0.0,
                                    region, 100.0, tol=1e-8, engine=engine)
        np.testing.assert_allclose(times, np.log(1.6 / (xs - X0)) / RATE, atol=1e-6)
        assert np.all(walls == 1)
    times, walls = escape_times(saddle, [[X0, 3.0], [0.0, 0.0]], 0.0, region, 50.0)
    np.testing.assert_array_equal(walls, [-1, 0])
    assert times[0] == pytest.approx(50.0) and times[1] == 0.0


@pytest.mark.parametrize("engine", ENGINES)
def test_pim_lands_on_the_saddle_stable_manifold(saddle, engine):
    triple = refine_triple(saddle, [[1.9, 3.5], [2.95, 3.6]], engine=engine, tol=1e-6)
    assert triple.converged and triple.reason == "converged"
    assert triple.width <= 1e-6
    assert abs(triple.centre[0] - X0) < 1e-6
    assert triple.points[0, 0] < X0 < triple.points[2, 0]
    assert triple.escape[1] > max(triple.escape[0], triple.escape[2])


def test_backward_pim_is_the_unstable_manifold_and_equals_time_reversal(saddle):
    segment = [[1.0, 2.2], [1.1, 3.1]]
    point = manifold_point(saddle, segment, backward=True)
    assert abs(point[1] - Y0) < 1e-5
    reversed_point = manifold_point(TimeReversed(saddle), segment)
    np.testing.assert_allclose(point, reversed_point, atol=1e-12)


def test_segment_that_does_not_straddle_is_refused(saddle):
    with pytest.raises(PimError, match="both ends leave D through its xmax wall"):
        refine_triple(saddle, [[2.5, 3.5], [2.95, 3.6]])
    with pytest.raises(PimError, match="does not leave D"):
        refine_triple(make_flow("double-gyre", eps=0.0), [[0.8, 0.5], [1.2, 0.5]])


def test_pim_lands_on_the_sine_curve():
    flow = make_flow("sine", a=0.1)
    curve = flow.analytic_boundary()
    region = Box(-20.0, 4.8, 2.0, 3.4)
    for x in (0.3, 2.0, 4.0):
        point = manifold_point(flow, [[x, 2.0], [x, 3.4]], 0.0, region)
        assert abs(curve.gamma(point)) / np.linalg.norm(curve.grad(point)) < 1e-4


def test_weak_sine_near_the_exit_is_reported_not_guessed():
    # a = 0.01: near the curve points reach the xmin wall before they separate.
    triple = refine_triple(make_flow("sine"), [[2.0, 2.0], [2.0, 3.4]], 0.0,
                           Box(-20.0, 4.8, 2.0, 3.4))
    assert not triple.converged
    assert "xmin wall before they separate" in triple.reason


def test_propagated_triple_follows_the_stable_manifold(saddle):
    triple = refine_triple(saddle, [[1.9, 3.5], [2.95, 3.6]], tol=1e-6)
    path = propagate_triple(saddle, triple, dt=1.0, steps=8, tol=1e-6)
    assert path.stopped == "done 8 steps" and len(path.times) == 9
    assert np.max(np.abs(path.centres[:, 0] - X0)) < 1e-5
    expected = Y0 + (triple.centre[1] - Y0) * np.exp(-RATE * path.times)
    assert np.max(np.abs(path.centres[:, 1] - expected)) < 1e-4


def test_manifold_builder_traces_both_saddle_manifolds(saddle):
    (stable,) = manifold(saddle, [[1.9, 3.5], [2.95, 3.6]], spacing=0.2)
    assert np.max(np.abs(stable[:, 0] - X0)) < 1e-5
    assert stable[:, 1].min() < 0.3 and stable[:, 1].max() > 5.1
    (unstable,) = manifold(saddle, [[1.0, 2.2], [1.1, 3.1]], spacing=0.2, backward=True)
    assert np.max(np.abs(unstable[:, 1] - Y0)) < 1e-5
    assert unstable[:, 0].min() < 0.3 and unstable[:, 0].max() > 4.5


def test_unsteady_gyre_pim_manifold_lies_on_the_forward_ftle_ridge():
    flow = make_flow("double-gyre")
    grid = Grid(flow.domain, 201, 101)
    lines = ridges(ftle(flow, grid, 0.0, 15.0), grid.x, grid.y)
    (curve,) = manifold(flow, [[0.8, 0.5], [1.3, 0.5]], Box(0.5, 1.5, 0.0, 1.0), 0.0,
                        spacing=0.05)
    inner = curve[(curve[:, 1] > 0.1) & (curve[:, 1] < 0.8)]
    gap = np.min([distance_to_polyline(line, inner) for line in lines], axis=0)
    assert len(inner) > 10
    assert np.max(gap) < 2 * (grid.x[1] - grid.x[0])


# --- distances and sides -------------------------------------------------------------------


ELBOW = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])


def test_projection_on_hand_computed_cases():
    points = np.array([[0.3, -0.2], [2.0, 2.0], [-1.0, 1.0], [0.5, 0.5], [1.5, 0.5]])
    proj = project(ELBOW, points)
    np.testing.assert_allclose(proj.distance, [0.2, math.sqrt(2), math.sqrt(2), 0.5, 0.5])
    np.testing.assert_allclose(proj.point, [[0.3, 0], [1, 1], [0, 0], [0.5, 0], [1, 0.5]])
    np.testing.assert_array_equal(proj.segment, [0, 1, 0, 0, 1])
    np.testing.assert_allclose(proj.arclength, [0.3, 2.0, 0.0, 0.5, 1.5])
    assert proj.distance.shape == (5,)


def test_tree_and_brute_force_agree_exactly():
    rng = np.random.default_rng(3)
    line = np.cumsum(rng.normal(size=(400, 2)), axis=0)
    line[50] = line[49] + [30.0, 0.0]  # one long segment, the tree's worst case
    points = rng.uniform(line.min(0) - 5, line.max(0) + 5, size=(3000, 2))
    brute, tree = project(line, points, method="brute"), project(line, points, method="tree")
    np.testing.assert_array_equal(brute.distance, tree.distance)
    np.testing.assert_array_equal(brute.segment, tree.segment)


def test_prepared_segments_answer_as_one_shot_projections_bit_for_bit_ties_included():
    # a truth's Segments keep their tree across calls; ties (the square's centre, points
    # beside a vertex) must still go to the lower segment, as the brute force's argmin does
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [0.0, 0.0]])
    ties = np.array([[1.0, 1.0], [2.5, -0.5], [1.0, -1.0], [-0.5, 2.5], [1.0, 3.0]])
    rng = np.random.default_rng(4)
    points = np.concatenate([ties, rng.uniform(-1, 3, size=(500, 2))])
    segments = Segments(square)
    for _ in range(2):  # the second call reuses the tree
        kept = segments.project(points, method="tree")
        brute = project(square, points, method="brute")
        for name in ("distance", "point", "segment", "t", "arclength"):
            np.testing.assert_array_equal(getattr(kept, name), getattr(brute, name))
    assert kept.segment[:5].tolist() == [0, 0, 0, 2, 2]


def test_duplicate_vertices_and_bad_polylines():
    assert distance_to_polyline([[0, 0], [0, 0], [2, 0]], [[1, 1]]) == pytest.approx(1.0)
    with pytest.raises(FlowError, match="two distinct vertices"):
        project([[1, 1], [1, 1]], [[0, 0]])
    with pytest.raises(FlowError, match="finite"):
        project([[0, 0], [np.nan, 1]], [[0, 0]])


def test_side_of_an_oriented_polyline():
    line = np.array([[0.0, 0.0], [1.0, 0.0]])
    sides = side_of_polyline(line, [[0.5, 0.1], [0.5, -0.1], [2.0, 0.1], [-1.0, -0.1],
                                    [0.5, 0.0]])
    np.testing.assert_array_equal(sides, [1, -1, 1, -1, 0])
    assert side_of_polyline(line, [[0.5, 1e-9]], atol=1e-6) == 0


def test_side_at_a_corner_uses_the_pseudo_normal():
    # The elbow turns left at (1, 0): (2, -1) is outside the turn (right), (0.9, 0.1) inside.
    np.testing.assert_array_equal(side_of_polyline(ELBOW, [[2.0, -1.0], [0.9, 0.1], [2.0, 0.5]]),
                                  [-1, 1, -1])


def test_side_of_a_closed_counter_clockwise_square():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=float)
    inside = [[0.5, 0.5], [0.05, 0.05], [0.99, 0.5]]
    outside = [[-0.1, -0.1], [1.2, 1.3], [0.5, -0.01], [-0.5, 0.5]]
    np.testing.assert_array_equal(side_of_polyline(square, inside), [1, 1, 1])
    np.testing.assert_array_equal(side_of_polyline(square, outside), [-1, -1, -1, -1])


@pytest.mark.parametrize("extend", [True, False])
def test_a_moving_truth_scores_all_times_at_once_as_time_by_time(extend):
    from testbed.groundtruth.polylines import project, side_of_polyline
    from testbed.groundtruth.truth_curve import PolylineTruth

    rng = np.random.default_rng(3)
    base = np.column_stack([np.linspace(0.0, 4.0, 30), np.sin(np.linspace(0.0, 6.0, 30))])
    points = np.stack([base + [0.0, 0.1 * k] + rng.normal(0.0, 0.01, base.shape)
                       for k in range(4)])
    truth = PolylineTruth(Box(-1, 5, -2, 2), np.array([0.0, 1.0, 2.0, 3.0]), points,
                          closed=False, extend=extend)
    t = np.concatenate([[-0.5, 0.0, 1.0, 3.0, 3.5], rng.uniform(0.0, 3.0, 40)])
    xy = rng.uniform([-1.0, -1.5], [5.0, 1.5], size=(len(t), 5, 2))
    xy[:5, 0] = truth.line(0.0)[3]  # on a vertex: the pseudo-normal and the ties
    lines = [truth.line(float(tk)) for tk in t]
    assert truth._projection(t, xy) is not None, "all times at once, not the fallback"
    assert np.array_equal(truth.distance(t, xy), [project(ln, p).distance
                                                  for ln, p in zip(lines, xy, strict=True)])
    assert np.array_equal(truth.arc_position(t, xy), [project(ln, p).arclength
                                                      for ln, p in zip(lines, xy, strict=True)])
    sides = [-side_of_polyline(ln, p, extend=extend) for ln, p in zip(lines, xy, strict=True)]
    assert np.array_equal(truth.side(t, xy), sides) and (np.abs(sides) == 1).any()
    assert extend or (np.array(sides) == 0).any(), "past an end, no side without extend"
    one = xy[:, 2]  # one point per time: (T, 2)
    assert np.array_equal(truth.distance(t, one), [project(ln, p).distance
                                                   for ln, p in zip(lines, one, strict=True)])
    assert np.array_equal(truth.side(t, one), [-side_of_polyline(ln, p, extend=extend)
                                               for ln, p in zip(lines, one, strict=True)])
