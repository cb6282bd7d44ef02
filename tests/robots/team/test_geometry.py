"""The team's geometry and commands on exact inputs: J_t and J_hat (P4), the go-to command and
its saturation (P1), the chain formation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robots.team.formation import chain, straddler_side
from robots.team.goto import goto_velocity, saturate
from robots.team.segment import (
    SEGMENT_PATHS,
    discretize,
    lookahead_target,
    projected_normal,
    segment_fractions,
)

RNG_SEED = 20120514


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


def test_segment_paths_lay_the_chord_or_the_path_through_the_tracker():
    x_l, x_c, x_r = np.array([-1.0, 0.0]), np.array([0.0, 1.0]), np.array([1.0, 0.0])
    chord = SEGMENT_PATHS["straddlers"](5)(x_l, x_c, x_r)
    np.testing.assert_allclose(chord, [[-1, 0], [-0.5, 0], [0, 0], [0.5, 0], [1, 0]], atol=0)
    through = SEGMENT_PATHS["through_tracker"](5)(x_l, x_c, x_r)
    np.testing.assert_allclose(through, [[-1, 0], [-0.5, 0.5], [0, 1], [0.5, 0.5], [1, 0]],
                               atol=0)
    assert np.array_equal(through[2], x_c)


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


# --- the chain formation --------------------------------------------------------------------


def test_a_chain_of_three_is_the_papers_triple():
    f = chain(3)
    assert f.roles == ("L", "C", "R") and f.trackers == (1,) and f.straddlers == (0, 2)
    assert f.triples == ((0, 1, 2),) and f.served == ((1,), (1,)) and f.estimator == 1


def test_a_chain_alternates_its_straddlers_and_shares_the_inner_ones():
    f = chain(7)
    assert [straddler_side(i) for i in (0, 2, 4, 6)] == [-1, 1, -1, 1]
    assert f.roles == ("L", "C", "R", "C", "L", "C", "R")
    assert f.trackers == (1, 3, 5) and f.straddlers == (0, 2, 4, 6)
    assert f.triples == ((0, 1, 2), (4, 3, 2), (4, 5, 6))
    assert f.served == ((1,), (1, 3), (3, 5), (5,))
    assert f.estimator == 3
    assert chain(5).estimator == 1
    for bad in (1, 4):
        with pytest.raises(ValueError, match="odd number of robots >= 3"):
            chain(bad)
