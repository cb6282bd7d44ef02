"""The one integrator (``testbed.flows.steppers``, docs/design.md "One integrator"): its steps
on a linear saddle, where each step is a known polynomial, and its compiled and numpy steps
giving the same bits where the velocity is computed the same way."""

import math

import numba
import numpy as np
import pytest

from testbed.flows.steppers import (
    dop853_step,
    dop853_step_numpy,
    rk4_held_step,
    rk4_step,
    rk4_step_numpy,
)

RATE = 0.7


@numba.njit
def _saddle(t, x, y, p):
    return p[0] * x, -(p[0] * y)


def _saddle_numpy(t, xy):
    return np.column_stack([RATE * xy[:, 0], -(RATE * xy[:, 1])])


@numba.njit
def _steps(p, x, y, h, vx, vy):
    return (rk4_step(_saddle, p, 0.0, x, y, h), dop853_step(_saddle, p, 0.0, x, y, h),
            rk4_held_step(_saddle, p, 0.0, x, y, h, vx, vy))


@pytest.fixture(scope="module")
def points():
    return np.random.default_rng(0).uniform(-1.0, 1.0, (16, 2))


@pytest.mark.parametrize("h", [0.3, -0.2])
def test_steps_of_a_linear_saddle_are_its_polynomials(points, h):
    z = RATE * h
    growth = np.array([1.0 + z + z**2 / 2 + z**3 / 6 + z**4 / 24,
                       1.0 - z + z**2 / 2 - z**3 / 6 + z**4 / 24])
    p = np.array([RATE])
    for x, y in points:
        rk4, dop853, _ = _steps(p, x, y, h, 0.0, 0.0)
        np.testing.assert_allclose(rk4, (x, y) * growth, rtol=1e-14, atol=1e-16)
        np.testing.assert_allclose(dop853, (x * math.exp(z), y * math.exp(-z)), rtol=1e-9)
    np.testing.assert_allclose(rk4_step_numpy(_saddle_numpy, 0.0, points, h), points * growth,
                               rtol=1e-14, atol=1e-16)


def test_compiled_and_numpy_steps_give_the_same_bits(points):
    p = np.array([RATE])
    compiled = np.array([_steps(p, x, y, 0.3, 0.0, 0.0)[:2] for x, y in points])
    assert np.array_equal(compiled[:, 0], rk4_step_numpy(_saddle_numpy, 0.0, points, 0.3))
    assert np.array_equal(compiled[:, 1], dop853_step_numpy(_saddle_numpy, 0.0, points, 0.3))
    per_point = np.full(len(points), 0.3)  # one step per point, as the wall crossing takes
    assert np.array_equal(rk4_step_numpy(_saddle_numpy, 0.0, points, per_point), compiled[:, 0])


def test_a_held_velocity_in_still_water_moves_by_exactly_h_v():
    _, _, held = _steps(np.array([0.0]), 0.25, -0.5, 0.125, 2.0, -4.0)
    assert held == (0.25 + 0.125 * 2.0, -0.5 - 0.125 * 4.0)
