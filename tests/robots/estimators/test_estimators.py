"""The onboard estimators on exact inputs: IDW (P5), the low-pass estimate (P7), the sample
buffer (P5, stamps)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robots.estimators.history import SampleHistory
from robots.estimators.idw import idw_interpolate
from robots.estimators.lowpass import LowPass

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
