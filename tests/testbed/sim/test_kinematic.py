"""The kinematic simulator against closed forms (eq. kinematics, P9)."""

import numpy as np
import pytest

from testbed.flows import make_flow
from testbed.flows.base import Box, Flow
from testbed.sim.kinematic import KinematicSimulator
from testbed.sim.settings import KinematicSettings, substeps


class StillWater(Flow):
    """No current at all (a test flow without a compiled kernel)."""

    slug = "still"
    domain = Box(-10.0, 10.0, -10.0, 10.0)
    steady = True

    def velocity(self, t, xy):
        return np.zeros_like(np.asarray(xy, dtype=float))


def _sim(flow, sigma=0.0, seed=0, compiled=True):
    return KinematicSimulator(flow, KinematicSettings(), 0.1, sigma,
                              np.random.default_rng(seed), use_compiled=compiled)


@pytest.mark.parametrize("compiled", [True, False])
def test_drift_in_a_saddle_matches_the_closed_form(compiled):
    flow = make_flow("saddle", rate=0.2, x0=2.4, y0=2.7)
    sim = _sim(flow, compiled=compiled)
    start = np.array([[2.5, 3.7, 0.0], [2.3, 2.0, 0.0]])
    sim.reset(start, 0.0)
    for _ in range(50):
        sim.step(np.zeros(2), np.zeros(2), sim.poses())
    growth, decay = np.exp(0.2 * 5.0), np.exp(-0.2 * 5.0)
    expected = np.column_stack([2.4 + (start[:, 0] - 2.4) * growth,
                                2.7 + (start[:, 1] - 2.7) * decay])
    np.testing.assert_allclose(sim.poses()[:, :2], expected, rtol=0, atol=1e-9)
    assert sim.t == pytest.approx(5.0, abs=1e-12)


def test_command_adds_to_the_current():
    sim = _sim(StillWater())
    sim.reset(np.array([[1.0, 1.0, 0.0]]), 0.0)
    sim.step(np.array([0.2]), np.array([np.pi / 2]), sim.poses())
    np.testing.assert_allclose(sim.poses()[0], [1.0, 1.02, np.pi / 2], atol=1e-12)


def test_compiled_and_numpy_paths_agree_in_a_time_dependent_flow():
    flow = make_flow("wind-double-gyre")
    a, b = (KinematicSimulator(flow, KinematicSettings(rk4_step=0.002), 0.01, 0.0,
                               np.random.default_rng(0), use_compiled=c) for c in (True, False))
    for sim in (a, b):
        sim.reset(np.array([[40.0, 30.0, 0.0], [60.0, 20.0, 1.0]]), 0.3)
        for _ in range(20):
            sim.step(np.array([3.0, 5.0]), np.array([0.5, -2.0]), sim.poses())
    np.testing.assert_allclose(a.poses(), b.poses(), atol=1e-10)


def test_environmental_noise_has_the_euler_maruyama_spread():
    sim = _sim(StillWater(), sigma=0.05, seed=3)
    n = 4000
    sim.reset(np.zeros((n, 3)), 0.0)
    for _ in range(10):
        sim.step(np.zeros(n), np.zeros(n), sim.poses())
    spread = sim.poses()[:, :2].std(axis=0)
    np.testing.assert_allclose(spread, 0.05 * np.sqrt(1.0), rtol=0.05)


def test_control_period_must_be_a_multiple_of_the_step():
    assert substeps(0.1, 0.02) == 5
    with pytest.raises(ValueError, match="0.1 is not a whole multiple of 0.03"):
        substeps(0.1, 0.03)
