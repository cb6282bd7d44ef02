"""The model trackers' estimators on exact inputs: the local affine model, the local PIM split
point, the gradient-normal zero and the kick meter (docs/trackers.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robots.estimators.flow_fit import AffineFlow, fit_affine
from robots.estimators.kick_meter import KickMeter, RunningMean
from robots.estimators.normal_flow import normal_flow_zero
from robots.estimators.split_point import split_point

RNG_SEED = 20120514
L, C, R = 0, 1, 2


# --- the local affine model ---------------------------------------------------------------


def test_affine_fit_recovers_a_known_affine_field_exactly():
    rng = np.random.default_rng(RNG_SEED)
    u0, jac, centre = np.array([0.3, -0.1]), np.array([[0.2, -0.7], [0.4, -0.05]]), np.ones(2)
    points = centre + rng.normal(0.0, 0.5, (12, 2))
    flows = u0 + (points - centre) @ jac.T
    model = fit_affine(points, flows, rng.uniform(0.5, 2.0, 12), centre)
    np.testing.assert_allclose(model.u0, u0, atol=1e-13)
    np.testing.assert_allclose(model.jacobian, jac, atol=1e-13)


def test_affine_fit_ignores_empty_slots_and_refuses_collinear_samples_without_ridge():
    points = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [np.inf, np.inf]])
    flows = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 2.0], [0.0, 0.0]])
    with pytest.raises(ValueError, match="collinear"):
        fit_affine(points, flows, np.ones(4), np.zeros(2))
    ridged = fit_affine(points, flows, np.ones(4), np.zeros(2), ridge=0.01)
    assert np.isfinite(ridged.jacobian).all()
    assert ridged.jacobian[1, 0] > 0.9 and abs(ridged.jacobian[1, 1]) < 1e-12


def test_affine_saddle_invariant_line_is_the_stable_manifold_of_a_rotated_saddle():
    lam, angle, point = 0.3, 0.4, np.array([2.0, -1.0])
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    jac = rot @ np.diag([lam, -2 * lam]) @ rot.T
    centre = np.array([0.5, 0.5])
    model = AffineFlow(centre, jac @ (centre - point), jac)
    saddle = model.saddle()
    np.testing.assert_allclose(saddle.point, point, atol=1e-13)
    assert math.isclose(saddle.rate, lam, rel_tol=1e-12)
    assert math.isclose(saddle.contraction, -2 * lam, rel_tol=1e-12)
    assert abs(abs(saddle.stable @ rot[:, 1]) - 1) < 1e-12
    on_line = point + 3.0 * rot[:, 1]
    off_line = on_line + 0.25 * rot[:, 0]
    assert abs(saddle.offset(on_line)) < 1e-12
    assert math.isclose(abs(saddle.offset(off_line)), 0.25, rel_tol=1e-12)
    assert AffineFlow(centre, np.ones(2), rot @ np.diag([1.0, 2.0]) @ rot.T).saddle() is None


def test_affine_flow_map_is_the_closed_form_even_for_a_singular_jacobian():
    lam = 0.2
    saddle = AffineFlow(np.zeros(2), np.zeros(2), np.diag([lam, -lam]))
    x = np.array([[0.3, 2.0], [-0.1, 1.0]])
    expected = x * np.array([math.exp(lam * 5.0), math.exp(-lam * 5.0)])
    np.testing.assert_allclose(saddle.flow_map(x, 5.0), expected, rtol=1e-12)
    shear = AffineFlow(np.zeros(2), np.array([1.0, 0.0]), np.array([[0.0, 0.5], [0.0, 0.0]]))
    np.testing.assert_allclose(shear.flow_map(np.array([[0.0, 2.0]]), 3.0), [[6.0, 2.0]],
                               atol=1e-12)


# --- the local PIM ------------------------------------------------------------------------


def _linear_saddle(lam=0.2, x0=2.4, y0=2.7) -> AffineFlow:
    """x' = lam (x - x0), y' = -lam (y - y0): B_S is the line x = x0."""
    return AffineFlow(np.array([x0, y0]), np.zeros(2), np.diag([lam, -lam]))


def test_local_pim_on_an_exact_linear_saddle_finds_its_manifold():
    saddle = _linear_saddle()
    left, right = np.array([2.4 - 0.37, 4.0]), np.array([2.4 + 0.23, 4.0])
    fraction, point = split_point(saddle.flow_map, left, right, horizon=1.0, tol=1e-9)
    assert abs(point[0] - 2.4) < 1e-8 and point[1] == 4.0
    assert math.isclose(fraction, 0.37 / 0.6, rel_tol=1e-7)


def test_local_pim_converges_to_the_manifold_across_an_oblique_segment():
    saddle = _linear_saddle()
    left, right = np.array([2.0, 4.1]), np.array([2.9, 3.9])
    errors = [abs(split_point(saddle.flow_map, left, right, horizon=t, tol=1e-10)[1][0] - 2.4)
              for t in (1.0, 5.0, 10.0, 20.0)]
    assert errors[0] > 1e-3
    assert all(b < a for a, b in zip(errors, errors[1:], strict=False))
    assert errors[-1] < 0.05 * errors[0]


def test_local_pim_beyond_the_segment_returns_the_end_it_lies_past():
    saddle = _linear_saddle()
    left, right = np.array([2.5, 4.0]), np.array([2.9, 4.0])
    assert split_point(saddle.flow_map, left, right, 1.0, 1e-6) == (0.0, pytest.approx(left))
    assert split_point(saddle.flow_map, np.array([1.9, 4.0]), np.array([2.3, 4.0]), 1.0,
                       1e-6)[0] == 1.0
    sink = AffineFlow(np.array([2.4, 4.0]), np.zeros(2), -np.eye(2))
    assert split_point(sink.flow_map, left - 0.2, right, 1.0, 1e-6) is None


# --- the gradient-normal estimate ---------------------------------------------------------


def _team_on(x_c, normal, d=0.3):
    return np.array([x_c - d * normal, x_c, x_c + d * normal])


def test_gradient_normal_zero_is_exact_on_a_linear_saddle():
    lam, x0, y0 = 0.2, 2.4, 2.7
    x = _team_on(np.array([2.47, 4.1]), np.array([1.0, 0.0]))
    flow = np.column_stack([lam * (x[:, 0] - x0), -lam * (x[:, 1] - y0)])
    estimate = normal_flow_zero(x, flow, x[C])
    np.testing.assert_allclose(estimate.point, [x0, 4.1], atol=1e-14)
    assert math.isclose(estimate.rate, lam, rel_tol=1e-12)


def test_gradient_normal_zero_on_a_sheared_boundary_is_off_by_the_predicted_bias():
    """u = (-b + sigma y, lam y): the zero sits at y = b sigma / (sigma^2 + lam^2), the
    u_t sigma / lam^2 of docs/paper-readings.md for small shear, and exactly 0 without shear."""
    b, lam = 0.1, 0.2
    for sigma in (0.0, 0.05, 0.1):
        # the straddlers on the estimate's own normal, (sigma, lam) / |(sigma, lam)|
        x = _team_on(np.array([1.0, 0.02]), np.array([sigma, lam]) / math.hypot(sigma, lam))
        flow = np.column_stack([-b + sigma * x[:, 1], lam * x[:, 1]])
        estimate = normal_flow_zero(x, flow, x[C])
        assert estimate.inside
        assert math.isclose(estimate.point[1], b * sigma / (sigma**2 + lam**2), abs_tol=1e-15)


def test_gradient_normal_zero_beyond_a_straddler_is_held_at_that_straddler():
    x = _team_on(np.array([0.0, 0.5]), np.array([0.0, 1.0]))
    flow = np.column_stack([-0.1 * np.ones(3), 0.2 * x[:, 1]])
    estimate = normal_flow_zero(x, flow, x[C])
    assert not estimate.inside and estimate.offset == -0.3
    np.testing.assert_allclose(estimate.point, x[L], atol=1e-15)
    assert normal_flow_zero(x, np.tile([0.1, 0.0], (3, 1)), x[C]) is None


# --- the kick meter -----------------------------------------------------------------------


def test_kick_meter_measures_a_kick_across_the_stream_and_nothing_along_a_clean_drift():
    meter = KickMeter(memory=10)
    u, n = np.array([0.1, 0.0]), np.array([0.0, 1.0])
    x = np.array([0.0, 0.0])
    assert meter.update(0.0, x, u, n, np.zeros(2)) is None
    for k in range(1, 4):
        x = x + 0.1 * u
        step = meter.update(0.1 * k, x, u, n, np.zeros(2))
        assert step.increment == 0.0 and step.variance == 0.0
    x = x + 0.1 * u + np.array([0.003, 0.002])
    step = meter.update(0.4, x, u, n, np.zeros(2))
    assert step.gain == 1.0, "a kick with no measurement noise is taken whole"
    assert math.isclose(step.increment, 0.002, rel_tol=1e-9)
    x = x + 0.1 * u + 0.1 * np.array([0.0, 0.05])
    step = meter.update(0.5, x, u, n, 0.1 * np.array([0.0, 0.05]))
    assert math.isclose(step.increment, 0.005, rel_tol=1e-9), "a command is counted whole"


def test_kick_meter_tells_kicks_from_measurement_noise_by_their_correlation():
    """White kicks of variance Q, flow noise n with s^2 = Var(n dt): K -> Q / (Q + s^2)."""
    rng = np.random.default_rng(RNG_SEED)
    dt, u, n = 0.1, np.array([0.1, 0.0]), np.array([0.0, 1.0])
    kick_sigma, flow_sigma = 0.002, 0.03
    meter = KickMeter(memory=20000)
    x, step = np.zeros(2), None
    for k in range(20000):
        noisy = u + flow_sigma * rng.standard_normal(2)
        step = meter.update(k * dt, x, noisy, n, np.zeros(2)) or step
        x = x + dt * u + kick_sigma * rng.standard_normal(2)
    q, s2 = kick_sigma**2, (flow_sigma * dt) ** 2
    assert math.isclose(step.kick_variance, q, rel_tol=0.1)
    assert math.isclose(step.flow_variance, flow_sigma**2, rel_tol=0.1)
    assert math.isclose(step.gain, q / (q + s2), rel_tol=0.1)


def test_running_mean_is_unbiased_from_the_first_value():
    mean = RunningMean(5.0)
    mean.add(2.0)
    assert mean.value == 2.0
    for _ in range(200):
        mean.add(4.0)
    assert math.isclose(mean.value, 4.0, rel_tol=1e-12)
