"""Tests of the flow library against closed forms and the properties the paper relies on."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from testbed.errors import UsageError
from testbed.flows import (
    ARENA,
    FLOWS,
    ArenaTransform,
    BoundaryFlow,
    BoundaryParams,
    DoubleGyreFlow,
    DoubleGyreParams,
    Flow,
    FlowError,
    GriddedFlow,
    GriddedParams,
    LineCurve,
    SaddleFlow,
    SaddleParams,
    ScaledFlow,
    SineFlow,
    SineParams,
    StarFlow,
    StarParams,
    TimeReversed,
    WindDoubleGyreFlow,
    WindDoubleGyreParams,
    flow_parameters,
    make_flow,
    sample_grid,
)
from testbed.validation import Origins, build

RNG_SEED = 20120514


def random_points(box, n: int, seed: int = RNG_SEED, margin: float = 0.02) -> np.ndarray:
    """n points (n, 2) uniformly inside ``box`` shrunk by ``margin`` of its size."""
    rng = np.random.default_rng(seed)
    lo = np.array([box.xmin + margin * box.width, box.ymin + margin * box.height])
    hi = np.array([box.xmax - margin * box.width, box.ymax - margin * box.height])
    return rng.uniform(lo, hi, size=(n, 2))


def unit_normals(curve, pts: np.ndarray) -> np.ndarray:
    grad = curve.grad(pts)
    return grad / np.linalg.norm(grad, axis=-1, keepdims=True)


# --- the linear saddle ---------------------------------------------------------------------


def test_saddle_velocity_and_jacobian_are_the_closed_form():
    flow = SaddleFlow(SaddleParams(rate=0.3, x0=1.0, y0=2.0))
    xy = np.array([[2.0, 2.0], [1.0, 4.0], [3.5, -1.0]])
    expected = np.stack([0.3 * (xy[:, 0] - 1.0), -0.3 * (xy[:, 1] - 2.0)], axis=-1)
    np.testing.assert_allclose(flow.velocity(0.0, xy), expected, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(flow.jacobian(5.0, xy), np.broadcast_to(np.diag([0.3, -0.3]),
                                                                          (3, 2, 2)))
    assert flow.steady and flow.domain == ARENA


def test_saddle_manifolds_are_its_analytic_lines():
    flow = SaddleFlow()
    stable, unstable = flow.analytic_boundary(True), flow.analytic_boundary(False)
    on_stable, on_unstable = stable.polyline(50), unstable.polyline(50)
    np.testing.assert_allclose(on_stable[:, 0], 2.4)
    np.testing.assert_allclose(on_unstable[:, 1], 2.7)
    # Polylines span the arena in order along the line.
    assert on_stable[0, 1] == pytest.approx(0.0) and on_stable[-1, 1] == pytest.approx(5.4)
    assert np.all(np.diff(on_stable[:, 1]) > 0)
    # On the stable line the flow points at the saddle point; on the unstable one away from it.
    uv_s = flow.velocity(0.0, on_stable)
    uv_u = flow.velocity(0.0, on_unstable)
    np.testing.assert_allclose(uv_s[:, 0], 0.0, atol=1e-15)
    assert np.all(uv_s[:, 1] * (on_stable[:, 1] - 2.7) <= 0)
    np.testing.assert_allclose(uv_u[:, 1], 0.0, atol=1e-15)
    assert np.all(uv_u[:, 0] * (on_unstable[:, 0] - 2.4) >= 0)
    # Sign convention: stable gamma = x - x0 (> 0 to the right), unstable gamma = y - y0.
    assert stable.gamma([3.0, 1.0]) == pytest.approx(0.6)
    assert unstable.gamma([3.0, 1.0]) == pytest.approx(-1.7)
    np.testing.assert_allclose(stable.grad([[0.0, 0.0]]), [[1.0, 0.0]])


def test_velocity_broadcasts_time_against_points():
    flow = DoubleGyreFlow()
    xy = random_points(flow.domain, 5)
    t = np.linspace(0.0, 3.0, 4)[:, None]
    uv = flow.velocity(t, xy)
    assert uv.shape == (4, 5, 2)
    np.testing.assert_allclose(uv[2], flow.velocity(t[2, 0], xy), rtol=0, atol=1e-15)
    assert flow.jacobian(t, xy).shape == (4, 5, 2, 2)
    assert SaddleFlow().velocity(t, xy).shape == (4, 5, 2)
    with pytest.raises(FlowError, match="broadcast"):
        flow.velocity(np.zeros(3), xy)
    with pytest.raises(FlowError, match=r"\(\.\.\., 2\)"):
        flow.velocity(0.0, np.zeros((4, 3)))


# --- boundary flows (docs/paper-readings.md P10) ------------------------------------------

BOUNDARY_CASES = [
    pytest.param(SineFlow, SineParams, id="sine"),
    pytest.param(StarFlow, StarParams, id="star"),
]


@pytest.mark.parametrize("a", [0.01, 0.1])
@pytest.mark.parametrize(("cls", "params"), BOUNDARY_CASES)
def test_boundary_flow_on_its_curve_is_tangent_with_speed_b_grad(cls, params, a):
    flow = cls(params(a=a))
    curve = flow.analytic_boundary()
    pts = curve.polyline(300)
    np.testing.assert_allclose(curve.gamma(pts), 0.0, atol=1e-13)
    uv = flow.velocity(0.0, pts)
    grad = curve.grad(pts)
    np.testing.assert_allclose(np.sum(uv * grad, axis=-1), 0.0, atol=1e-13)
    np.testing.assert_allclose(np.linalg.norm(uv, axis=-1),
                               flow.params.b * np.linalg.norm(grad, axis=-1), rtol=1e-12)


@pytest.mark.parametrize(("cls", "params"), BOUNDARY_CASES)
def test_boundary_flow_gamma_grows_at_rate_2a_grad_squared(cls, params):
    """d gamma / dt = grad gamma . u = 2 a |grad gamma|^2 gamma everywhere (the repulsion)."""
    flow = cls(params(a=0.05, b=0.3))
    curve = flow.analytic_boundary()
    pts = random_points(ARENA, 500)
    grad = curve.grad(pts)
    lie = np.sum(grad * flow.velocity(0.0, pts), axis=-1)
    expected = 2 * 0.05 * np.sum(grad**2, axis=-1) * curve.gamma(pts)
    np.testing.assert_allclose(lie, expected, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize(("cls", "params"), BOUNDARY_CASES)
def test_boundary_normal_strain_on_curve(cls, params):
    """n^T J n on gamma = 0 is 2 a |grad gamma|^2 plus the circulation's normal strain.

    The circulation b (-gamma_y, gamma_x) adds b (gx gy (gxx - gyy) + gxy (gy^2 - gx^2)) /
    |grad|^2, zero only where |grad gamma| is constant along the curve; with b = 0 the
    normal strain is exactly 2 a |grad gamma|^2.
    """
    pure = cls(params(a=0.1, b=0.0))
    curve = pure.analytic_boundary()
    pts = curve.polyline(200)
    n = unit_normals(curve, pts)
    grad2 = np.sum(curve.grad(pts) ** 2, axis=-1)
    nJn = np.einsum("...i,...ij,...j->...", n, pure.jacobian(0.0, pts), n)
    np.testing.assert_allclose(nJn, 2 * 0.1 * grad2, rtol=1e-12)

    flow = cls(params(a=0.1, b=0.1))
    g, h = curve.grad(pts), curve.hessian(pts)
    gx, gy = g[:, 0], g[:, 1]
    shear = (gx * gy * (h[:, 0, 0] - h[:, 1, 1]) + h[:, 0, 1] * (gy**2 - gx**2)) / grad2
    nJn = np.einsum("...i,...ij,...j->...", n, flow.jacobian(0.0, pts), n)
    np.testing.assert_allclose(nJn, 2 * 0.1 * grad2 + 0.1 * shear, rtol=1e-10, atol=1e-13)
    nJn_fd = np.einsum("...i,...ij,...j->...", n, Flow.jacobian(flow, 0.0, pts), n)
    np.testing.assert_allclose(nJn_fd, nJn, atol=1e-7)


def test_sine_normal_strain_is_exactly_2a_grad_squared_at_crests_and_crossings():
    flow = SineFlow(SineParams(a=0.1))
    x = np.arange(0.0, 4.8, 0.6)  # quarter wavelengths: zero crossings and crests
    pts = np.stack([x, 2.7 + 0.5 * np.sin(2 * np.pi * x / 2.4)], axis=-1)
    curve = flow.analytic_boundary()
    n = unit_normals(curve, pts)
    nJn = np.einsum("...i,...ij,...j->...", n, flow.jacobian(0.0, pts), n)
    np.testing.assert_allclose(nJn, 0.2 * np.sum(curve.grad(pts) ** 2, axis=-1), rtol=1e-9)


def test_boundary_sign_conventions_and_polylines():
    sine = SineFlow().analytic_boundary()
    assert sine.gamma([1.0, 4.5]) > 0 > sine.gamma([1.0, 1.0])
    line = sine.polyline(10)
    assert line[0, 0] == pytest.approx(0.0) and line[-1, 0] == pytest.approx(4.8)
    star = StarFlow().analytic_boundary()
    assert star.gamma([2.4, 2.7]) < 0 < star.gamma([0.2, 0.2])
    closed = star.polyline(101)
    assert closed.shape == (101, 2)
    np.testing.assert_array_equal(closed[0], closed[-1])
    assert np.all(ARENA.contains(closed))
    radius = np.hypot(*(closed - [2.4, 2.7]).T)
    assert radius.min() == pytest.approx(1.35, abs=1e-3)
    assert radius.max() == pytest.approx(1.65, abs=1e-12)
    assert SineFlow().analytic_boundary(stable=False) is None
    with pytest.raises(FlowError, match="n >= 2"):
        star.polyline(1)


def test_star_is_finite_at_its_centre():
    flow = StarFlow()
    centre = np.array([[2.4, 2.7], [2.4 + 1e-12, 2.7], [2.4, 2.7 - 1e-9]])
    for value in (flow.velocity(0.0, centre), flow.jacobian(0.0, centre),
                  flow.analytic_boundary().hessian(centre)):
        assert np.all(np.isfinite(value))
    kernel = flow.compiled()
    assert np.all(np.isfinite(kernel.kernel(0.0, 2.4, 2.7, kernel.params)))
    # Outside the tiny core the formulas are the exact polar ones.
    assert flow.analytic_boundary().gamma([2.4 + 1e-3, 2.7]) == pytest.approx(
        1e-3 - 1.5 * 1.1, abs=1e-15)


def test_general_boundary_flow_takes_any_curve():
    line = LineCurve((1.0, 1.0), (3.0, 4.0), ARENA)
    flow = BoundaryFlow(line, BoundaryParams(a=0.5, b=0.2))
    xy = random_points(ARENA, 20)
    n = np.array([0.6, 0.8])
    gamma = (xy - 1.0) @ n
    expected = 2 * 0.5 * gamma[:, None] * n + 0.2 * np.array([-0.8, 0.6])
    np.testing.assert_allclose(flow.velocity(0.0, xy), expected, atol=1e-14)
    assert flow.analytic_boundary() is line


# --- double gyres --------------------------------------------------------------------------

TIMES = np.linspace(0.0, 10.0, 23)


def test_wind_gyre_walls_are_closed_without_dissipation():
    """f(0) = 0 and f(2s) = 2s for all t (P8): no flow crosses the walls when mu = 0."""
    flow = WindDoubleGyreFlow(WindDoubleGyreParams(mu=0.0, eps=0.25))
    s = flow.params.s
    along = np.linspace(0.0, 2 * s, 41)
    up = np.linspace(0.0, s, 41)
    t = TIMES[:, None]
    for x_wall in (0.0, 2 * s):
        wall = np.stack([np.full_like(up, x_wall), up], axis=-1)
        np.testing.assert_allclose(flow.velocity(t, wall)[..., 0], 0.0, atol=1e-12)
    for y_wall in (0.0, s):
        wall = np.stack([along, np.full_like(along, y_wall)], axis=-1)
        np.testing.assert_allclose(flow.velocity(t, wall)[..., 1], 0.0, atol=1e-12)
    assert flow.domain.as_tuple() == (0.0, 100.0, 0.0, 50.0)


def test_standard_gyre_walls_are_closed():
    flow = DoubleGyreFlow()
    side = np.linspace(0.0, 1.0, 21)
    t = TIMES[:, None]
    for x_wall in (0.0, 2.0):
        wall = np.stack([np.full_like(side, x_wall), side], axis=-1)
        np.testing.assert_allclose(flow.velocity(t, wall)[..., 0], 0.0, atol=1e-15)
    for y_wall in (0.0, 1.0):
        wall = np.stack([2 * side, np.full_like(side, y_wall)], axis=-1)
        np.testing.assert_allclose(flow.velocity(t, wall)[..., 1], 0.0, atol=1e-15)


def test_wind_gyre_dissipation_is_the_linear_drag():
    base = WindDoubleGyreFlow(WindDoubleGyreParams(mu=0.0))
    damped = WindDoubleGyreFlow(WindDoubleGyreParams(mu=0.005))
    xy = random_points(base.domain, 50)
    np.testing.assert_allclose(damped.velocity(1.3, xy) - base.velocity(1.3, xy), -0.005 * xy,
                               atol=1e-12)
    trace = np.trace(damped.jacobian(1.3, xy), axis1=-2, axis2=-1)
    np.testing.assert_allclose(trace, -0.01, atol=1e-12)
    np.testing.assert_allclose(np.trace(base.jacobian(1.3, xy), axis1=-2, axis2=-1), 0.0,
                               atol=1e-12)


def test_standard_gyre_is_the_wind_gyre_at_unit_scale():
    standard = DoubleGyreFlow(DoubleGyreParams(A=0.1, eps=0.25, omega=2 * np.pi / 10))
    wind = WindDoubleGyreFlow(WindDoubleGyreParams(A=0.1, mu=0.0, eps=0.25, psi=0.0, s=1.0))
    xy = random_points(standard.domain, 50)
    t = TIMES[:, None]
    np.testing.assert_array_equal(standard.velocity(t, xy), wind.velocity(t, xy))


def test_standard_gyre_sign_convention_and_period():
    """Shadden et al. 2005: psi = A sin(pi f) sin(pi y), u = -psi_y; left gyre clockwise."""
    flow = DoubleGyreFlow(DoubleGyreParams(eps=0.0))
    assert flow.steady and not DoubleGyreFlow().steady
    top, bottom = flow.velocity(0.0, [[0.5, 0.9], [0.5, 0.1]])
    assert top[0] > 0 > bottom[0]
    right_top = flow.velocity(0.0, [1.5, 0.9])
    assert right_top[0] < 0
    assert flow.velocity(0.0, [0.5, 0.75])[0] == pytest.approx(
        -np.pi * 0.1 * np.cos(0.75 * np.pi))
    moving = DoubleGyreFlow()
    xy = random_points(moving.domain, 30)
    np.testing.assert_allclose(moving.velocity(13.0, xy), moving.velocity(3.0, xy), atol=1e-14)


# --- every flow: analytic Jacobians, compiled kernels ----------------------------------------


def _gridded(tmp_path_factory) -> GriddedFlow:
    path = sample_grid(DoubleGyreFlow(), tmp_path_factory.mktemp("grid") / "dg", 41, 21,
                       np.linspace(0.0, 10.0, 11))
    return GriddedFlow(GriddedParams(str(path)))


FLOW_FACTORIES = {
    "saddle": lambda _: SaddleFlow(),
    "sine": lambda _: SineFlow(SineParams(a=0.1)),
    "star": lambda _: StarFlow(StarParams(a=0.1)),
    "wind-double-gyre": lambda _: WindDoubleGyreFlow(),
    "double-gyre": lambda _: DoubleGyreFlow(),
    "gridded": _gridded,
    "scaled-gyre": lambda _: ScaledFlow(WindDoubleGyreFlow(),
                                        ArenaTransform(0.04, 2.0, (0.4, 1.7), 0.3)),
    "reversed-star": lambda _: TimeReversed(StarFlow()),
    "scaled-reversed-gyre": lambda _: ScaledFlow(TimeReversed(DoubleGyreFlow()),
                                                 ArenaTransform(2.0, 5.0, (0.4, 1.7), -1.0)),
}


@pytest.fixture(params=list(FLOW_FACTORIES), scope="module")
def any_flow(request, tmp_path_factory) -> Flow:
    return FLOW_FACTORIES[request.param](tmp_path_factory)


def test_analytic_jacobian_matches_central_differences(any_flow):
    xy = random_points(any_flow.domain, 200, margin=0.05)
    if isinstance(any_flow, GriddedFlow):
        # Cell slopes are exact away from the cell faces; nudge points off them.
        cell = np.array([0.05, 0.05])
        xy = (np.floor(xy / cell) + 0.5) * cell
    t = np.linspace(0.5, 4.5, len(xy))
    analytic = any_flow.jacobian(t, xy)
    numeric = Flow.jacobian(any_flow, t, xy)
    scale = np.abs(analytic).max()
    np.testing.assert_allclose(analytic, numeric, rtol=0, atol=1e-6 * scale)


# Closed forms written out here, independently of testbed.flows, at the factories' parameters:
# P10 for the boundary flows, the paper's eq. (doubleGyre) with the corrected f of P8
# (docs/paper-readings.md), Shadden et al. (2005, eq. 13) for the benchmark gyre, and the
# scaling X = offset + L R x, tau = T t, U = (L / T) R u of docs/design.md "Scaling" for the
# wrapped flows.


def _saddle(t, x, y):
    return 0.2 * (x - 2.4), -0.2 * (y - 2.7)


def _p10(a, b, g, gx, gy):
    """u = 2 a gamma grad gamma + b (-gamma_y, gamma_x)."""
    return 2 * a * g * gx - b * gy, 2 * a * g * gy + b * gx


def _sine(t, x, y):
    """gamma = (y - 2.7) - 0.5 sin(2 pi x / 2.4), a = 0.1, b = 0.1."""
    k = 2 * np.pi / 2.4
    g = (y - 2.7) - 0.5 * np.sin(k * x)
    return _p10(0.1, 0.1, g, -0.5 * k * np.cos(k * x), 1.0)


def _star(t, x, y, a=0.1):
    """gamma = r - 1.5 (1 + 0.1 cos 5 theta) about (2.4, 2.7), b = 0.1; grad gamma in
    Cartesian form: d r / dx = dx / r, d theta / dx = -dy / r^2 (and d / dy likewise)."""
    dx, dy = x - 2.4, y - 2.7
    r2 = dx * dx + dy * dy
    r, theta = np.sqrt(r2), np.arctan2(dy, dx)
    g = r - 1.5 * (1 + 0.1 * np.cos(5 * theta))
    lobe = 1.5 * 0.1 * 5 * np.sin(5 * theta)
    return _p10(a, 0.1, g, dx / r - lobe * dy / r2, dy / r + lobe * dx / r2)


def _wind_gyre(t, x, y):
    """A = 10, mu = 0.005, eps = 0.1, omega = 2 pi / 10, psi = 0, s = 50."""
    e = 0.1 * np.sin(2 * np.pi / 10 * t)
    f = e * x**2 / 50 + (1 - 2 * e) * x
    dfdx = 2 * e * x / 50 + 1 - 2 * e
    u = -np.pi * 10 * np.sin(np.pi * f / 50) * np.cos(np.pi * y / 50) - 0.005 * x
    v = np.pi * 10 * np.cos(np.pi * f / 50) * np.sin(np.pi * y / 50) * dfdx - 0.005 * y
    return u, v


def _shadden_gyre(t, x, y):
    """psi = A sin(pi f) sin(pi y), u = -dpsi/dy, v = dpsi/dx; A = 0.1, eps = 0.25,
    omega = 2 pi / 10."""
    e = 0.25 * np.sin(2 * np.pi / 10 * t)
    f = e * x**2 + (1 - 2 * e) * x
    u = -np.pi * 0.1 * np.sin(np.pi * f) * np.cos(np.pi * y)
    v = np.pi * 0.1 * np.cos(np.pi * f) * np.sin(np.pi * y) * (2 * e * x + 1 - 2 * e)
    return u, v


def _scaled(inner, length, time, offset, angle):
    c, s = math.cos(angle), math.sin(angle)

    def velocity(t, x, y):
        dx, dy = x - offset[0], y - offset[1]
        u, v = inner(t / time, (c * dx + s * dy) / length, (-s * dx + c * dy) / length)
        return length / time * (c * u - s * v), length / time * (s * u + c * v)

    return velocity


def _reversed(inner):
    def velocity(t, x, y):
        u, v = inner(-t, x, y)
        return -u, -v

    return velocity


def _sampled_shadden_gyre(flow: GriddedFlow):
    """The benchmark gyre at the grid's nodes, interpolated linearly in (t, y, x) by scipy."""
    tt, yy, xx = np.meshgrid(flow.t, flow.y, flow.x, indexing="ij")
    nodes = (flow.t, flow.y, flow.x)
    u, v = (RegularGridInterpolator(nodes, c) for c in _shadden_gyre(tt, xx, yy))
    return lambda t, x, y: (u(np.stack([t, y, x], axis=-1)), v(np.stack([t, y, x], axis=-1)))


CLOSED_FORMS = {
    "saddle": lambda _: _saddle,
    "sine": lambda _: _sine,
    "star": lambda _: _star,
    "wind-double-gyre": lambda _: _wind_gyre,
    "double-gyre": lambda _: _shadden_gyre,
    "gridded": _sampled_shadden_gyre,
    "scaled-gyre": lambda _: _scaled(_wind_gyre, 0.04, 2.0, (0.4, 1.7), 0.3),
    "reversed-star": lambda _: _reversed(lambda t, x, y: _star(t, x, y, a=0.01)),
    "scaled-reversed-gyre": lambda _: _scaled(_reversed(_shadden_gyre), 2.0, 5.0, (0.4, 1.7),
                                              -1.0),
}
"""Flow factory name -> (flow -> its velocity (t, x, y) -> (u, v))."""


@pytest.mark.parametrize("name", list(FLOW_FACTORIES))
def test_velocity_and_compiled_kernel_are_the_closed_form(name, tmp_path_factory):
    flow = FLOW_FACTORIES[name](tmp_path_factory)
    xy = random_points(flow.domain, 100)
    t = np.random.default_rng(RNG_SEED).uniform(0.5, 4.5, len(xy))
    u, v = CLOSED_FORMS[name](flow)(t, xy[:, 0], xy[:, 1])
    expected = np.stack(np.broadcast_arrays(u, v), axis=-1)
    compiled = flow.compiled()
    assert compiled is not None and compiled.params.dtype == np.float64
    kernel = np.array([compiled.kernel(t[i], xy[i, 0], xy[i, 1], compiled.params)
                       for i in range(len(xy))])
    atol = 1e-12 * np.abs(expected).max()
    np.testing.assert_allclose(flow.velocity(t, xy), expected, rtol=1e-12, atol=atol)
    np.testing.assert_allclose(kernel, expected, rtol=1e-12, atol=atol)


def test_registry_builds_every_registered_flow_with_defaults(tmp_path):
    path = sample_grid(SaddleFlow(), tmp_path / "saddle.npz", 5, 6)
    for slug in FLOWS.names():
        flow = make_flow(slug, path=str(path)) if slug == "gridded" else make_flow(slug)
        assert flow.slug == slug
        defaults = flow_parameters(slug)
        assert list(defaults) == [f for f in vars(flow.params)]
    assert flow_parameters("star")["lobes"] == 5
    assert flow_parameters("gridded") == {
        "path": None, "extrapolate": "error", "format": "auto", "region": None,
        "time_window": None, "u_var": "", "v_var": "", "depth": None, "origin_lon": None,
        "origin_lat": None, "epoch": "", "frame_interval": None}
    assert make_flow("sine", a=1).params.a == 1.0


# --- gridded flows ---------------------------------------------------------------------------


def test_gridded_reproduces_nodes_exactly(tmp_path):
    truth = DoubleGyreFlow()
    times = np.linspace(0.0, 5.0, 6)
    flow = GriddedFlow(GriddedParams(str(sample_grid(truth, tmp_path / "g", 21, 11, times))))
    tt, yy, xx = np.meshgrid(times, flow.y, flow.x, indexing="ij")
    nodes = np.stack([xx, yy], axis=-1)
    np.testing.assert_allclose(flow.velocity(tt, nodes), truth.velocity(tt, nodes),
                               rtol=0, atol=1e-15)
    assert not flow.steady and flow.time_span == (0.0, 5.0)
    assert flow.domain.as_tuple() == (0.0, 2.0, 0.0, 1.0)


def test_gridded_error_shrinks_as_h_squared(tmp_path):
    truth = DoubleGyreFlow()
    times = np.linspace(0.0, 4.0, 161)  # fine in time: the spatial error dominates
    xy = random_points(truth.domain, 400)
    t = np.random.default_rng(3).uniform(0.0, 4.0, len(xy))
    errors = []
    for n in (11, 21, 41):
        path = sample_grid(truth, tmp_path / f"g{n}", 2 * n - 1, n, times)
        flow = GriddedFlow(GriddedParams(str(path)))
        errors.append(np.abs(flow.velocity(t, xy) - truth.velocity(t, xy)).max())
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 3.0) & (ratios < 5.5)), (errors, ratios)


def test_gridded_steady_field_ignores_time_and_is_bilinear_exact(tmp_path):
    saddle = SaddleFlow()
    flow = GriddedFlow(GriddedParams(str(sample_grid(saddle, tmp_path / "s", 5, 7))))
    xy = random_points(ARENA, 50)
    assert flow.steady
    # A linear field is reproduced exactly by (bi)linear interpolation, at any time.
    np.testing.assert_allclose(flow.velocity(1e6, xy), saddle.velocity(0.0, xy), atol=1e-14)
    np.testing.assert_allclose(flow.jacobian(-3.0, xy), saddle.jacobian(0.0, xy), atol=1e-14)


def test_gridded_outside_the_grid(tmp_path):
    path = sample_grid(DoubleGyreFlow(), tmp_path / "g", 21, 11, np.linspace(0.0, 5.0, 6))
    flow = GriddedFlow(GriddedParams(str(path)))
    with pytest.raises(FlowError, match=r"x = 2\.1 is outside the grid's x span \[0, 2\]"):
        flow.velocity(1.0, [[1.0, 0.5], [2.1, 0.5]])
    with pytest.raises(FlowError, match=r"y = -0\.5 is outside .* y span \[0, 1\]"):
        flow.velocity(1.0, [1.0, -0.5])
    with pytest.raises(FlowError, match=r"t = 6 is outside .* t span \[0, 5\]"):
        flow.jacobian(6.0, [1.0, 0.5])
    edge = flow.velocity(5.0, [2.0, 1.0 + 1e-12])
    clamped = GriddedFlow(GriddedParams(str(path), extrapolate="clamp"))
    np.testing.assert_allclose(clamped.velocity(7.0, [2.5, 1.4]), edge, atol=1e-15)
    kernel = flow.compiled()
    np.testing.assert_allclose(kernel.kernel(7.0, 2.5, 1.4, kernel.params), edge, atol=1e-15)
    assert np.all(np.isnan(kernel.kernel(1.0, np.nan, 0.5, kernel.params)))


def _write(path, **arrays):
    good = {
        "t": np.array([0.0, 1.0]),
        "x": np.linspace(0.0, 1.0, 3),
        "y": np.linspace(0.0, 2.0, 4),
        "u": np.zeros((2, 4, 3)),
        "v": np.zeros((2, 4, 3)),
    }
    good.update(arrays)
    np.savez(path, **{k: v for k, v in good.items() if v is not None})
    return str(path)


@pytest.mark.parametrize(
    ("arrays", "message"),
    [
        ({"v": None}, r"missing array\(s\) v"),
        ({"u": np.zeros((2, 3, 4))}, r"'u' must be numeric of shape \(nt, ny, nx\) = \(2, 4, 3\)"),
        ({"x": np.array([0.0, 0.5, 0.4])}, "'x' must be strictly increasing"),
        ({"y": np.array([0.0, 0.5, 1.0, 2.0])}, "'y' must be uniformly spaced"),
        ({"t": np.zeros((2, 1))}, "'t' must be a 1-D numeric array"),
        ({"x": np.array([0.0])}, "'x' must be a 1-D numeric array of at least 2"),
        ({"v": np.full((2, 4, 3), np.inf)}, "'v' has infinite values"),
    ],
)
def test_malformed_grid_files_name_the_file_and_key(tmp_path, arrays, message):
    path = _write(tmp_path / "bad.npz", **arrays)
    with pytest.raises(FlowError, match=message) as err:
        make_flow("gridded", path=path)
    assert "bad.npz" in str(err.value)


def test_unreadable_grid_files(tmp_path):
    with pytest.raises(FlowError, match="cannot read the file"):
        make_flow("gridded", path=str(tmp_path / "missing.npz"))
    text = tmp_path / "text.npz"
    text.write_text("not numpy")
    with pytest.raises(FlowError, match="text.npz: cannot read"):
        make_flow("gridded", path=str(text))
    single = tmp_path / "single.npy"
    np.save(single, np.zeros(3))
    with pytest.raises(FlowError, match="not an .npz archive"):
        make_flow("gridded", path=str(single))
    with pytest.raises(FlowError, match="unsteady: sample_grid needs sample times"):
        sample_grid(DoubleGyreFlow(), tmp_path / "g", 5, 5)


# --- transforms ------------------------------------------------------------------------------


def test_scaled_velocity_is_L_over_T_times_rotated():
    inner = DoubleGyreFlow()
    tr = ArenaTransform(length_scale=2.0, time_scale=5.0, offset=(0.4, 1.7), angle=0.7)
    flow = ScaledFlow(inner, tr)
    x = random_points(inner.domain, 40)
    t = np.linspace(0.0, 9.0, 40)
    rot = np.array([[math.cos(0.7), -math.sin(0.7)], [math.sin(0.7), math.cos(0.7)]])
    expected = (2.0 / 5.0) * inner.velocity(t, x) @ rot.T
    np.testing.assert_allclose(flow.velocity(5.0 * t, tr.to_arena(x)), expected, atol=1e-15)
    np.testing.assert_allclose(tr.to_flow(tr.to_arena(x)), x, atol=1e-14)
    np.testing.assert_allclose(tr.to_arena(x), (0.4, 1.7) + 2.0 * x @ rot.T, atol=1e-14)
    assert np.all(flow.domain.contains(tr.to_arena(x)))
    assert flow.steady == inner.steady


def test_scaled_flow_moves_points_along_mapped_trajectories():
    """X(tau) = offset + L R x(tau / T) solves dX/dtau = U(X, tau) (saddle closed form)."""
    inner = SaddleFlow(SaddleParams(rate=0.5, x0=1.0, y0=2.0))
    tr = ArenaTransform(3.0, 4.0, (1.0, -2.0), 2.0)
    flow = ScaledFlow(inner, tr)
    start = np.array([1.3, 2.9])

    def path(tau):
        t = tau / 4.0
        x = np.array([1.0 + 0.3 * math.exp(0.5 * t), 2.0 + 0.9 * math.exp(-0.5 * t)])
        return tr.to_arena(x)

    np.testing.assert_allclose(path(0.0), tr.to_arena(start))
    for tau in (0.0, 1.0, 6.0):
        dX = (path(tau + 1e-5) - path(tau - 1e-5)) / 2e-5
        np.testing.assert_allclose(flow.velocity(tau, path(tau)), dX, rtol=1e-8)


def test_scaled_boundary_is_the_mapped_curve():
    tr = ArenaTransform(0.5, 2.0, (0.3, 0.2), 0.4)
    flow = ScaledFlow(StarFlow(StarParams(cx=2.6, cy=3.0)), tr)
    curve = flow.analytic_boundary()
    pts = curve.polyline(120)
    np.testing.assert_allclose(curve.gamma(pts), 0.0, atol=1e-13)
    np.testing.assert_array_equal(pts[0], pts[-1])
    assert np.all(flow.domain.contains(pts))
    uv = flow.velocity(0.0, pts)
    np.testing.assert_allclose(np.sum(uv * curve.grad(pts), axis=-1), 0.0, atol=1e-13)
    xy = random_points(flow.domain, 30, margin=0.2)
    h = 1e-6
    for j in range(2):
        step = np.zeros(2)
        step[j] = h
        fd = (curve.gamma(xy + step) - curve.gamma(xy - step)) / (2 * h)
        np.testing.assert_allclose(curve.grad(xy)[:, j], fd, atol=1e-7)
        fd_h = (curve.grad(xy + step) - curve.grad(xy - step)) / (2 * h)
        np.testing.assert_allclose(curve.hessian(xy)[..., j], fd_h, atol=1e-6)
    assert ScaledFlow(DoubleGyreFlow(), tr).analytic_boundary() is None


def test_fit_places_the_paper_gyre_in_the_arena():
    gyre = WindDoubleGyreFlow()
    tr = ArenaTransform.fit(gyre.domain, ARENA, time_scale=3.0)
    box = ScaledFlow(gyre, tr).domain
    assert box.width == pytest.approx(4.8) and box.height == pytest.approx(2.4)
    assert (box.ymin + box.ymax) / 2 == pytest.approx(2.7)


@pytest.mark.parametrize(("table", "message"), [
    ({"length_scale": 0.0}, "key 'transform.length_scale' must be greater than 0"),
    ({"time_scale": float("inf")}, "key 'transform.time_scale' must be a finite number"),
    ({"offset": [1.0, 2.0, 3.0]}, "key 'transform.offset' must be a list of 2 values"),
    ({"angle": "north"}, "key 'transform.angle' must be a valid number"),
])
def test_bad_transforms_are_refused(table, message):
    with pytest.raises(UsageError, match=message):
        build(ArenaTransform, table, "transform", Origins("t.toml"))


def test_time_reversal_negates_and_reverses_time():
    inner = WindDoubleGyreFlow()
    flow = TimeReversed(inner)
    xy = random_points(inner.domain, 40)
    t = np.linspace(-3.0, 7.0, 40)
    np.testing.assert_array_equal(flow.velocity(t, xy), -inner.velocity(-t, xy))
    np.testing.assert_array_equal(flow.jacobian(t, xy), -inner.jacobian(-t, xy))
    np.testing.assert_array_equal(TimeReversed(flow).velocity(t, xy), inner.velocity(t, xy))
    assert flow.domain == inner.domain and flow.steady == inner.steady


def test_time_reversal_swaps_the_saddle_manifolds():
    flow = TimeReversed(SaddleFlow())
    stable = flow.analytic_boundary(stable=True)
    assert stable.gamma([1.0, 2.7]) == 0.0 and stable.gamma([2.4, 1.0]) != 0.0
    on_it = stable.polyline(20)
    uv = flow.velocity(0.0, on_it)
    # The old unstable line y = y0 now flows into the saddle point: it is B_S.
    np.testing.assert_allclose(uv[:, 1], 0.0, atol=1e-15)
    assert np.all(uv[:, 0] * (on_it[:, 0] - 2.4) <= 0)
    np.testing.assert_allclose(flow.jacobian(0.0, [1.0, 1.0]), np.diag([-0.2, 0.2]))
    assert TimeReversed(StarFlow()).analytic_boundary(stable=True) is None
    assert TimeReversed(StarFlow()).analytic_boundary(stable=False) is not None


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("slug", "params", "message"),
    [
        ("vortex", {}, "unknown flow 'vortex'; allowed: saddle, sine, star"),
        ("saddle", {"lam": 0.2}, "flow 'saddle': key 'lam' is not a setting; allowed keys: rate, "
                                 "x0, y0$"),
        ("saddle", {"rat": 0.2}, "key 'rat' is not a setting.*; did you mean 'rate'[?]$"),
        ("saddle", {"rate": 0.0}, r"flow 'saddle': key 'rate' must be greater than 0 \(got 0.0\)"),
        ("sine", {"wavelength": -1}, "key 'wavelength' must be greater than 0 \\(got -1\\)"),
        ("sine", {"a": "fast"}, "key 'a' must be a valid number \\(got 'fast'\\)"),
        ("sine", {"a": "0.1"}, "key 'a' must be a valid number \\(got '0.1'\\)"),
        ("star", {"amplitude": 1.0}, "key 'amplitude' must be less than 1 \\(got 1.0\\)"),
        ("star", {"lobes": 2.5}, "key 'lobes' must be a valid integer \\(got 2.5\\)"),
        ("star", {"b": float("nan")}, "key 'b' must be a finite number \\(got nan\\)"),
        ("wind-double-gyre", {"mu": -0.1}, "key 'mu' must be greater than or equal to 0"),
        ("double-gyre", {"eps": 0.5}, "key 'eps' must be less than 0.5"),
        ("double-gyre", {"A": True}, "key 'A' must be a valid number \\(got True\\)"),
        ("gridded", {}, "flow 'gridded': key 'path' is required"),
        ("gridded", {"path": "x.npz", "extrapolate": "wrap"},
         r"key 'extrapolate' must be one of 'error' or 'clamp' \(got 'wrap'\)"),
    ],
)
def test_bad_flow_requests_give_clear_errors(slug, params, message):
    with pytest.raises((FlowError, UsageError), match=message):
        make_flow(slug, **params)


def test_flow_parameters_of_unknown_flow():
    with pytest.raises(FlowError, match="unknown flow 'nope'"):
        flow_parameters("nope")
