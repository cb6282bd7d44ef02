"""Stream-function odometry (robots/estimators/stream_function.py, robots/trackers/psi_odometry.py):
the trapezoid integral is the exact stream function of a steady incompressible affine flow, the
level point along L-C-R, the loop closer, and the team on a weak star and a conservative flow."""

from __future__ import annotations

import numpy as np
import pytest

from robots.estimators.stream_function import across, increment, level_point
from robots.team import TeamObservation
from robots.trackers import make_team
from robots.trackers.psi_odometry import LoopCloser

RNG_SEED = 20261217
L, C, R = 0, 1, 2


def _affine(jacobian, u0):
    def flow(xy):
        return u0 + np.asarray(xy, float) @ np.asarray(jacobian).T
    return flow


def test_trapezoid_psi_is_the_exact_stream_function_of_an_incompressible_affine_flow():
    """u = u0 + J x with tr J = 0 has psi = v0 x - u0 y + c x^2 / 2 - a x y - b y^2 / 2
    (J = [[a, b], [c, -a]], v dx - u dy = d psi); a random path's summed increments are it."""
    rng = np.random.default_rng(RNG_SEED)
    a, b, c = rng.normal(size=3)
    u0 = rng.normal(size=2)
    flow = _affine([[a, b], [c, -a]], u0)

    def psi(p):
        x, y = p
        return u0[1] * x - u0[0] * y + 0.5 * c * x * x - a * x * y - 0.5 * b * y * y

    path = np.cumsum(rng.normal(size=(200, 2)), axis=0)
    total = sum(increment(p, flow(p), q, flow(q)) for p, q in zip(path[:-1], path[1:], strict=True))
    assert total == pytest.approx(psi(path[-1]) - psi(path[0]), rel=1e-12, abs=1e-9)
    triple = path[:3]
    assert across(triple, flow(triple)) == pytest.approx(
        [psi(triple[0]) - psi(triple[1]), 0.0, psi(triple[2]) - psi(triple[1])], abs=1e-9)


def test_level_point_is_linear_on_each_leg_and_clamps_to_the_nearer_end():
    position = np.array([[-1.0, 0.0], [0.0, 0.0], [0.0, 2.0]])
    psi = np.array([-1.0, 0.0, 4.0])
    np.testing.assert_allclose(level_point(position, psi, -0.25), [-0.25, 0.0])
    np.testing.assert_allclose(level_point(position, psi, 1.0), [0.0, 0.5])
    np.testing.assert_allclose(level_point(position, psi, 9.0), position[2])
    np.testing.assert_allclose(level_point(position, psi, -3.0), position[0])
    assert level_point(position, np.zeros(3), 0.1) is None


def test_level_point_is_c_itself_where_both_legs_read_one_side_and_the_level_the_other():
    """star0's wrong-sign leg (docs/trackers.md "Why every tracker loses the held-out chain
    star0"): both legs above C's psi, the level a round-off below it; C's value is the nearest,
    so the point is C, not the end nearest in value 0.6 m off."""
    position = np.array([[-0.3, 0.1], [0.0, 0.0], [0.6, 0.0]])
    psi = np.array([0.042, 0.0, 1.4e-4])
    point = level_point(position, psi, -3.2e-12)
    assert np.array_equal(point, position[C])
    np.testing.assert_allclose(level_point(position, psi, 0.05), position[L])


def test_loop_closer_fires_once_per_lap_near_its_start():
    closer = LoopCloser(reach=0.5)
    angles = np.linspace(0.0, 4.2 * np.pi, 841)
    fired = [a for a in angles if closer.passes(np.array([3 * np.cos(a), 3 * np.sin(a)]),
                                                 np.array([-np.sin(a), np.cos(a)]))]
    assert len(fired) == 2
    np.testing.assert_allclose(np.cos(fired), 1.0, atol=1e-3)


def _star(a, b=0.1, radius=1.5, amplitude=0.1, lobes=5):
    """The paper's boundary flow u = 2 a gamma grad gamma + b (-gamma_y, gamma_x) of the star
    gamma = r - R (1 + c cos(n theta)) (docs/paper-readings.md P10), centred at the origin."""
    def flow(xy):
        x, y = xy[..., 0], xy[..., 1]
        r, th = np.hypot(x, y), np.arctan2(y, x)
        gamma = r - radius * (1 + amplitude * np.cos(lobes * th))
        g_r, g_th = 1.0, radius * amplitude * lobes * np.sin(lobes * th) / r
        gx = g_r * np.cos(th) - g_th * np.sin(th)
        gy = g_r * np.sin(th) + g_th * np.cos(th)
        return np.stack([2 * a * gamma * gx - b * gy, 2 * a * gamma * gy + b * gx], axis=-1)
    return flow, (lambda xy: np.hypot(*xy.T) - radius * (1 + amplitude * np.cos(
        lobes * np.arctan2(xy[:, 1], xy[:, 0]))))


def _run(name, flow, start, duration, period=0.1, substeps=5):
    """(T, 3, 2) true positions of a team in x' = v + u(x) (RK4, commands held per period)."""
    strategy = make_team(name)
    d = strategy.settings.d_min
    x = np.array([start - [d, 0.0], start, start + [d, 0.0]])
    h = period / substeps
    trajectory = []
    for k in range(round(duration / period)):
        t = k * period
        trajectory.append(x)
        command = strategy.step(TeamObservation(t, x, flow(x), np.full(3, t)))
        v = command.speed[:, None] * np.stack([np.cos(command.heading),
                                               np.sin(command.heading)], axis=-1)
        for _ in range(substeps):
            k1 = v + flow(x)
            k2 = v + flow(x + h / 2 * k1)
            k3 = v + flow(x + h / 2 * k2)
            k4 = v + flow(x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(trajectory)


@pytest.mark.parametrize("a", [0.0, 0.01])
def test_the_team_straddles_a_weak_star_and_c_stays_on_it(a):
    """Without noise C stays on the star (a = 0: a conservative flow, the boundary a closed
    streamline) and L and R stay on either side of it, over 60 s."""
    flow, gamma = _star(a)
    trajectory = _run("psi-odometry", flow, np.array([1.65, 0.0]), 60.0)
    sides = np.stack([gamma(trajectory[:, i]) for i in (L, R)])
    assert np.all(np.sign(sides[0]) != np.sign(sides[1]))
    assert np.abs(gamma(trajectory[:, C])).max() < 0.01 * 0.3
