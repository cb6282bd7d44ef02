"""The truth localizer: noise, latency, dropouts and lost robots; the flow probe's noise."""

import numpy as np
import pytest

from testbed.flows import make_flow
from testbed.sensors.localizer import TruthLocalizer, TruthLocalizerSettings
from testbed.sensors.probe import FlowProbe


def _poses(t):
    return np.array([[t, 2 * t, 0.1 * t], [1.0, 1.0, 0.0]])


def _localizer(seed: int, **settings) -> TruthLocalizer:
    return TruthLocalizer(TruthLocalizerSettings(**settings), np.random.default_rng(seed))


def test_noise_free_localizer_returns_the_true_pose_now():
    loc = _localizer(0)
    reading = loc.observe(0.3, _poses(0.3))
    np.testing.assert_array_equal(reading.pose, _poses(0.3))
    assert reading.fresh.all() and not reading.lost.any()
    np.testing.assert_array_equal(reading.stamp, [0.3, 0.3])


def test_latency_shifts_the_pose_by_exactly_the_delay():
    loc = _localizer(0, latency=0.3)
    for k in range(20):
        t = 0.1 * k
        reading = loc.observe(t, _poses(t))
    np.testing.assert_allclose(reading.pose, _poses(1.6), atol=1e-12)
    np.testing.assert_allclose(reading.stamp, [1.6, 1.6], atol=1e-12)


def test_dropped_poses_are_held_and_flagged_and_long_gaps_mark_the_robot_lost():
    loc = _localizer(1, dropout=0.9, lost_after=0.5)
    readings = [loc.observe(0.1 * k, _poses(0.1 * k)) for k in range(60)]
    fresh = np.array([r.fresh for r in readings])
    assert 0.05 < fresh[1:].mean() < 0.2
    for before, now in zip(readings, readings[1:], strict=False):
        held = ~now.fresh
        np.testing.assert_array_equal(now.pose[held], before.pose[held])
    lost = np.array([r.lost for r in readings])
    ages = np.array([0.1 * k - r.stamp for k, r in enumerate(readings)])
    np.testing.assert_array_equal(lost, ages > 0.5)
    assert lost.any()


def test_position_and_heading_noise_have_their_standard_deviations():
    loc = _localizer(2, position_sigma=0.01, heading_sigma=0.05)
    true = np.zeros((20000, 3))
    pose = loc.observe(0.0, true).pose
    assert pose[:, :2].std() == pytest.approx(0.01, rel=0.03)
    assert pose[:, 2].std() == pytest.approx(0.05, rel=0.03)


def test_probe_noise_is_white_noise_of_intensity_sigma_over_the_period():
    flow = make_flow("saddle")
    probe = FlowProbe(flow, 0.02, 0.25, np.random.default_rng(3))
    xy = np.full((20000, 2), [3.0, 3.0])
    error = probe.measure(0.0, xy) - flow.velocity(0.0, xy)
    assert error.std() == pytest.approx(0.02 / np.sqrt(0.25), rel=0.03)
    exact = FlowProbe(flow, 0.0, 0.25, np.random.default_rng(3))
    np.testing.assert_allclose(exact.measure(0.0, xy[:3]), flow.velocity(0.0, xy[:3]),
                               rtol=1e-12)
