"""The onboard building blocks of the paper strategy, on exact inputs (P1, P4-P7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robots.estimators.history import SampleHistory
from robots.estimators.idw import idw_interpolate
from robots.estimators.lowpass import LowPass
from robots.goto import goto_velocity, saturate
from robots.segment import discretize, lookahead_target, projected_normal, segment_fractions
from robots.tracker import CosineRule, DotRule

RNG_SEED = 20120514


def _samples(rng, count):
    return rng.uniform(-1.0, 1.0, (count, 2)), rng.uniform(-1.0, 1.0, (count, 2))


# --- inverse distance weighting (P5) -------------------------------------------------------


def test_idw_reproduces_each_sample_at_its_own_point():
    rng = np.random.default_rng(RNG_SEED)
    position, flow = _samples(rng, 9)
    assert np.array_equal(idw_interpolate(position, position, flow), flow)


def test_idw_matches_the_closed_form_for_two_samples():
    position = np.array([[0.0, 0.0], [3.0, 0.0]])
    flow = np.array([[1.0, 2.0], [-1.0, 4.0]])
    q = np.array([[1.0, 0.0]])
    w = np.array([1.0 / 1.0, 1.0 / 4.0])
    expected = (w @ flow) / w.sum()
    np.testing.assert_allclose(idw_interpolate(q, position, flow)[0], expected, rtol=1e-15)


def test_idw_is_a_convex_combination_elsewhere():
    rng = np.random.default_rng(RNG_SEED)
    position, flow = _samples(rng, 6)
    q = rng.uniform(-2.0, 2.0, (200, 2))
    u = idw_interpolate(q, position, flow)
    # A point of the convex hull lies between the samples' extremes along every direction.
    for direction in rng.normal(size=(16, 2)):
        values = flow @ direction
        projected = u @ direction
        assert np.all(projected <= values.max() + 1e-12)
        assert np.all(projected >= values.min() - 1e-12)


def test_idw_averages_coincident_samples_and_skips_empty_slots():
    position = np.array([[1.0, 1.0], [1.0, 1.0], [5.0, 5.0], [np.inf, np.inf]])
    flow = np.array([[1.0, 0.0], [3.0, 2.0], [7.0, 7.0], [0.0, 0.0]])
    u = idw_interpolate(np.array([[1.0, 1.0], [5.0, 5.0]]), position, flow)
    assert np.array_equal(u, [[2.0, 1.0], [7.0, 7.0]])
    far = idw_interpolate(np.array([[3.0, 3.0]]), position, flow)
    np.testing.assert_allclose(far[0], [(1 + 3 + 7) / 3, (0 + 2 + 7) / 3], rtol=1e-15)


# --- segments (P4) -------------------------------------------------------------------------


def test_discretization_runs_from_l_to_r():
    x_l, x_r = np.array([1.0, 2.0]), np.array([3.0, -2.0])
    q = discretize(x_l, x_r, segment_fractions(41))
    assert q.shape == (41, 2)
    assert np.array_equal(q[0], x_l) and np.array_equal(q[-1], x_r)
    np.testing.assert_allclose(np.diff(q, axis=0), np.tile((x_r - x_l) / 40, (40, 1)))
    with pytest.raises(ValueError, match="at least 2"):
        segment_fractions(1)


@pytest.mark.parametrize("u_c", [(0.0, 1.0), (0.3, -0.4), (-2.0, 0.1), (1.0, 0.0)])
def test_projected_normal_is_orthogonal_to_the_flow_and_points_from_l_to_r(u_c):
    u_c = np.array(u_c)
    for x_l, x_r in [((-1.0, 0.2), (1.0, -0.1)), ((1.0, 0.5), (-1.0, 0.0)), ((0, -1), (0.1, 1))]:
        x_l, x_r = np.array(x_l, float), np.array(x_r, float)
        n = projected_normal(u_c, x_l, x_r)
        assert math.isclose(np.hypot(*n), 1.0, rel_tol=1e-15)
        assert abs(n @ u_c) <= 1e-15 * np.hypot(*u_c)
        assert n @ (x_r - x_l) >= 0.0


def test_projected_normal_without_flow_is_the_l_to_r_direction():
    n = projected_normal(np.zeros(2), np.array([0.0, 0.0]), np.array([3.0, 4.0]))
    np.testing.assert_allclose(n, [0.6, 0.8], rtol=1e-15)
    with pytest.raises(ValueError, match="degenerate"):
        projected_normal(np.zeros(2), np.ones(2), np.ones(2))


def test_lookahead_target_uses_a_unit_flow_direction():
    p = lookahead_target(np.array([1.0, 1.0]), np.array([0.0, -5.0]), 0.1)
    np.testing.assert_allclose(p, [1.0, 0.9], rtol=1e-15)
    assert np.array_equal(lookahead_target(np.ones(2), np.zeros(2), 0.1), np.ones(2))


# --- tracker rules (P6) --------------------------------------------------------------------


def _collinear_buffer(x_l, x_c, x_r, u_l, u_c, u_r):
    samples = SampleHistory(3, 1, 0.1)
    samples.update(np.array([x_l, x_c, x_r], float), np.array([u_l, u_c, u_r], float), np.zeros(3))
    return samples


def _rule_on_segment(rule, samples, points=41):
    x = samples.position[0]
    segment = discretize(x[0], x[2], segment_fractions(points))
    segment_flow = idw_interpolate(segment, samples.sample_position, samples.sample_flow)
    return rule.select(segment, segment_flow, samples, 1)


def test_cosine_rule_returns_the_tracker_whenever_its_sample_is_on_the_segment():
    """docs/paper-readings.md, "What the literal tracker can and cannot do", as a property."""
    rng = np.random.default_rng(RNG_SEED)
    fractions = segment_fractions(41)
    for _ in range(200):
        x_l, x_r = rng.uniform(-1.0, 1.0, (2, 2))
        k = int(rng.integers(1, 40))
        x_c = discretize(x_l, x_r, fractions)[k]
        flows = rng.uniform(-1.0, 1.0, (3, 2))
        samples = _collinear_buffer(x_l, x_c, x_r, *flows)
        q_b, u_b = _rule_on_segment(CosineRule(), samples)
        assert np.array_equal(q_b, x_c)
        assert np.array_equal(u_b, flows[1])


def test_dot_rule_jumps_to_the_end_with_the_faster_aligned_flow():
    samples = _collinear_buffer(
        (-1.0, 0.0), (0.0, 0.0), (1.0, 0.0), (-0.2, 1.0), (0.0, 1.0), (0.3, 3.0)
    )
    q_dot, u_dot = _rule_on_segment(DotRule(), samples)
    assert np.array_equal(q_dot, [1.0, 0.0]) and np.array_equal(u_dot, [0.3, 3.0])
    q_cos, _ = _rule_on_segment(CosineRule(), samples)
    assert np.array_equal(q_cos, [0.0, 0.0])


def test_alignment_rules_hold_the_tracker_where_it_measures_no_flow():
    samples = _collinear_buffer((-1, 0), (0.5, 0.25), (1, 0), (1, 1), (0, 0), (1, -1))
    for rule in (CosineRule(), DotRule()):
        q_b, u_b = _rule_on_segment(rule, samples)
        assert np.array_equal(q_b, [0.5, 0.25]) and np.array_equal(u_b, [0.0, 0.0])


# --- the go-to command and saturation (P1) -------------------------------------------------


def test_goto_velocity_gives_ground_velocity_gain_times_offset():
    rng = np.random.default_rng(RNG_SEED)
    target, position, flow = rng.uniform(-1.0, 1.0, (3, 5, 2))
    v = goto_velocity(target, position, flow, 2.5)
    np.testing.assert_allclose(v + flow, 2.5 * (target - position), rtol=0, atol=1e-15)


def test_saturation_caps_the_speed_and_keeps_the_heading():
    velocity = np.array([[3.0, 4.0], [0.03, -0.04], [0.0, 0.0], [-0.3, 0.0]])
    speed, heading, saturated = saturate(velocity, 0.3)
    np.testing.assert_allclose(speed, [0.3, 0.05, 0.0, 0.3], rtol=1e-15)
    np.testing.assert_allclose(heading, np.arctan2(velocity[:, 1], velocity[:, 0]), rtol=1e-15)
    assert saturated.tolist() == [True, False, False, False]
    assert heading[2] == 0.0


# --- the low-pass filter (P7) --------------------------------------------------------------


def test_lowpass_matches_its_closed_form_on_a_constant_input():
    tau, dt, x0, x_inf = 1.5, 0.1, np.array([0.0, 2.0]), np.array([1.0, -1.0])
    f = LowPass(tau)
    f.update(0.0, x0)
    for n in range(1, 51):
        f.update(n * dt, x_inf)
        expected = x_inf + (x0 - x_inf) * math.exp(-n * dt / tau)
        np.testing.assert_allclose(f.value, expected, rtol=1e-12, atol=1e-14)


def test_lowpass_ignores_old_stamps_weights_gaps_and_passes_through_at_tau_zero():
    f = LowPass(1.0)
    with pytest.raises(ValueError, match="no sample"):
        f.value  # noqa: B018
    f.update(1.0, np.zeros(2))
    f.update(0.5, np.ones(2))
    assert np.array_equal(f.value, [0.0, 0.0])
    f.update(3.0, np.ones(2))
    np.testing.assert_allclose(f.value, 1.0 - math.exp(-2.0), rtol=1e-14)
    g = LowPass(0.0)
    g.update(0.0, np.zeros(2))
    g.update(0.1, np.array([4.0, 5.0]))
    assert np.array_equal(g.value, [4.0, 5.0])
    with pytest.raises(ValueError, match="tau"):
        LowPass(-1.0)


# --- the sample buffer (P5, stamps) --------------------------------------------------------


def test_history_keeps_samples_every_period_newest_first():
    samples = SampleHistory(1, 3, 0.2)
    for k in range(5):
        t = 0.1 * k
        samples.update(np.array([[t, 0.0]]), np.array([[0.0, t]]), np.array([t]))
    np.testing.assert_allclose(samples.stamp[:, 0], [0.4, 0.2, 0.0])
    np.testing.assert_allclose(samples.position[:, 0, 0], [0.4, 0.2, 0.0])
    np.testing.assert_allclose(samples.flow[:, 0, 1], [0.4, 0.2, 0.0])


def test_history_ignores_old_repeated_and_non_finite_samples():
    samples = SampleHistory(2, 2, 0.1)
    assert not samples.filled
    samples.update(np.zeros((2, 2)), np.ones((2, 2)), np.array([1.0, 1.0]))
    assert samples.filled
    fresh = samples.update(
        np.array([[5.0, 5.0], [np.nan, 0.0]]), np.ones((2, 2)), np.array([0.5, 2.0])
    )
    assert fresh.tolist() == [False, False]
    assert np.array_equal(samples.position[0], np.zeros((2, 2)))
    assert np.array_equal(samples.stamp[0], [1.0, 1.0])
    assert np.isinf(samples.position[1]).all()
    fresh = samples.update(np.full((2, 2), 3.0), np.ones((2, 2)), np.array([1.0, 1.25]))
    assert fresh.tolist() == [False, True]
    assert samples.stamp[:, 1].tolist() == [1.25, 1.0]
    assert samples.stamp[:, 0].tolist() == [1.0, -np.inf]
