"""The paper tracker (robots/trackers/paper.py): its q_B rules (P6), J_hat (P3, P4) and the
team around it in an exact linear saddle (Theorem 1's regime)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robots.estimators.history import SampleHistory
from robots.estimators.idw import idw_interpolate
from robots.team import Mode, TeamObservation, TeamSettings
from robots.team.segment import discretize, segment_fractions
from robots.trackers import make_team
from robots.trackers.paper import PaperSettings, select_q_b

RNG_SEED = 20120514
L, C, R = 0, 1, 2


def _saddle(xy, lam=0.1, x0=0.0, y0=5.0):
    """The linear saddle x' = lam (x - x0), y' = -lam (y - y0); B_S is the line x = x0."""
    xy = np.asarray(xy, dtype=float)
    return np.stack([lam * (xy[..., 0] - x0), -lam * (xy[..., 1] - y0)], axis=-1)


def _observe(t, x, flow=None):
    x = np.asarray(x, dtype=float)
    flow = _saddle(x) if flow is None else np.asarray(flow, dtype=float)
    return TeamObservation(t=float(t), position=x, flow=flow, stamp=np.full(3, float(t)))


# --- the q_B rules (P6) --------------------------------------------------------------------


def _collinear_buffer(x_l, x_c, x_r, u_l, u_c, u_r):
    samples = SampleHistory(3, 1, 0.1)
    samples.update(np.array([x_l, x_c, x_r], float), np.array([u_l, u_c, u_r], float), np.zeros(3))
    return samples


def _rule_on_segment(rule, samples, points=41):
    x, u = samples.position[0], samples.flow[0]
    segment = discretize(x[0], x[2], segment_fractions(points))
    segment_flow = idw_interpolate(segment, samples.sample_position, samples.sample_flow)
    (picked,) = select_q_b(segment[None], segment_flow[None], x[1:2], u[1:2], rule)
    return picked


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
        q_b, u_b = _rule_on_segment("cosine", samples)
        assert np.array_equal(q_b, x_c)
        assert np.array_equal(u_b, flows[1])


def test_dot_rule_jumps_to_the_end_with_the_faster_aligned_flow():
    samples = _collinear_buffer(
        (-1.0, 0.0), (0.0, 0.0), (1.0, 0.0), (-0.2, 1.0), (0.0, 1.0), (0.3, 3.0)
    )
    q_dot, u_dot = _rule_on_segment("dot", samples)
    assert np.array_equal(q_dot, [1.0, 0.0]) and np.array_equal(u_dot, [0.3, 3.0])
    q_cos, _ = _rule_on_segment("cosine", samples)
    assert np.array_equal(q_cos, [0.0, 0.0])


def test_alignment_rules_hold_the_tracker_where_it_measures_no_flow():
    samples = _collinear_buffer((-1, 0), (0.5, 0.25), (1, 0), (1, 1), (0, 0), (1, -1))
    for rule in ("cosine", "dot"):
        q_b, u_b = _rule_on_segment(rule, samples)
        assert np.array_equal(q_b, [0.5, 0.25]) and np.array_equal(u_b, [0.0, 0.0])


# --- J_hat and the commands (P1, P3, P4) ---------------------------------------------------


def _random_team(rng):
    x_c = rng.uniform(-1.0, 1.0, 2)
    x = np.array([x_c + rng.normal(0.0, 0.4, 2), x_c, x_c + rng.normal(0.0, 0.4, 2)])
    return x, rng.uniform(-0.2, 0.2, (3, 2))


def test_j_hat_is_orthogonal_to_the_tracker_flow_oriented_l_to_r_and_ahead_of_c():
    """Through C the cosine rule picks q_B = x_C (docs/paper-readings.md), so p_C is
    x_C + b u_C / |u_C| (P3) and the straddlers' targets are p_C -/+ d_min n (P4)."""
    rng = np.random.default_rng(RNG_SEED)
    team, tracker = TeamSettings(), PaperSettings()
    signs = set()
    for _ in range(100):
        x, u = _random_team(rng)
        strategy = make_team("paper", team, tracker)
        strategy.step(_observe(0.0, x, u))
        p_l, p_c, p_r = strategy.targets
        across = p_r - p_l
        assert np.array_equal(strategy.tracker_for[C].q_b, x[C])
        np.testing.assert_allclose(p_c, x[C] + tracker.lookahead * u[C] / np.hypot(*u[C]),
                                   atol=1e-15)
        np.testing.assert_allclose(p_l + p_r, 2.0 * p_c, atol=1e-14)
        assert math.isclose(np.hypot(*across), 2.0 * team.d_min, rel_tol=1e-12)
        assert abs(across @ u[C]) <= 1e-12 * np.hypot(*u[C])
        assert across @ (x[R] - x[L]) > 0.0
        turn = u[C, 0] * across[1] - u[C, 1] * across[0]
        signs.add(bool(turn > 0))
    assert signs == {True, False}, "both orientations of L and R relative to the flow"


def test_p1_command_gives_ground_velocity_gain_times_offset_with_the_true_flow():
    rng = np.random.default_rng(RNG_SEED)
    team = TeamSettings(gain=2.0, top_speed=100.0, switching="memoryless")
    for _ in range(50):
        x, u = _random_team(rng)
        strategy = make_team("paper", team)
        cmd = strategy.step(_observe(0.0, x, u))
        assert not cmd.saturated.any()
        moving = cmd.mode != Mode.PASSIVE
        ground = cmd.velocity + u
        expected = team.gain * (strategy.targets - x)
        np.testing.assert_allclose(ground[moving], expected[moving], rtol=0, atol=1e-14)
        np.testing.assert_allclose(ground[~moving], u[~moving], rtol=0, atol=0)


def test_saturated_commands_keep_the_heading_of_the_p1_vector():
    """By hand: u_L, u_C, u_R = (0.05, 0.1), (0, 0.1), (-0.05, 0.1); only at C is the
    interpolated flow parallel to u_C, so q_B = x_C = 0 and p_C = (0, 0.2) (b = 0.2); n = (1, 0),
    p_L, p_R = (-0.3, 0.2), (0.3, 0.2); v = p - x - u = (-0.05, 0.1), (0, 0.1), (0.05, 0.1)."""
    x = np.array([[-0.3, 0.0], [0.0, 0.0], [0.3, 0.0]])
    u = np.array([[0.05, 0.1], [0.0, 0.1], [-0.05, 0.1]])
    strategy = make_team("paper", TeamSettings(top_speed=1e-3, switching="memoryless"),
                         PaperSettings(lookahead=0.2))
    cmd = strategy.step(_observe(0.0, x, u))
    assert cmd.saturated.all() and cmd.mode.tolist() == [Mode.ACTIVE, Mode.TRACKER, Mode.ACTIVE]
    np.testing.assert_allclose(cmd.speed, 1e-3, rtol=1e-15)
    np.testing.assert_allclose(cmd.heading, [math.pi - math.atan(2.0), math.pi / 2,
                                             math.atan(2.0)], rtol=1e-15)


def test_the_chord_reading_lays_j_t_between_the_straddlers():
    """segment_path = "straddlers" (P6 as printed): with C off the chord y = 1 q_B lies on
    the chord, where the path through C puts it at C."""
    x = np.array([[-0.5, 1.0], [0.2, 0.0], [0.5, 1.0]])
    chord = make_team("paper", tracker_settings=PaperSettings(segment_path="straddlers"))
    chord.step(_observe(0.0, x))
    assert chord.tracker_for[C].q_b[1] == 1.0
    through = make_team("paper")
    through.step(_observe(0.0, x))
    assert np.array_equal(through.tracker_for[C].q_b, x[C])


def test_a_chain_runs_one_paper_tracker_per_triple():
    """Each tracker's own sample is on its J_t, and only there is the flow parallel to its
    own, so each picks q_B = its own position."""
    strategy = make_team("paper", TeamSettings(robots=5))
    x = np.array([[1.0, -0.3], [1.0, 0.0], [1.5, 0.3], [2.0, 0.0], [2.0, -0.3]])
    u = np.array([[0.1, 0.03], [0.1, 0.0], [0.1, -0.03], [0.1, 0.0], [0.1, 0.03]])
    strategy.step(TeamObservation(0.0, x, u, np.zeros(5)))
    trackers = strategy.tracker_for
    assert sorted(trackers) == [1, 3] and trackers[1] is not trackers[3]
    assert np.array_equal(trackers[1].q_b, x[1]) and np.array_equal(trackers[3].q_b, x[3])


# --- end to end: the team in an exact linear saddle ----------------------------------------


def _saddle_run(switching, offset=0.0, lam=0.04, height=7.0, duration=60.0, period=0.1):
    """(T, 3, 2) true positions of the team in x' = V (cos, sin) + u(x), RK4, commands held.

    Assumption 1: C on B_S (x = 0) at y = height above the saddle point, L and R
    at d_min on either side along the normal; ``offset`` shifts C off B_S.
    """
    strategy = make_team("paper", TeamSettings(switching=switching))
    d = strategy.settings.d_min
    x = np.array([[-d, height], [offset, height], [d, height]])

    def rate(z, v):
        return v + _saddle(z, lam=lam, x0=0.0, y0=0.0)

    h = period / 2
    trajectory = []
    for k in range(round(duration / period)):
        t = k * period
        trajectory.append(x)
        v = strategy.step(_observe(t, x, _saddle(x, lam=lam, x0=0.0, y0=0.0))).velocity
        for _ in range(2):
            k1 = rate(x, v)
            k2 = rate(x + h / 2 * k1, v)
            k3 = rate(x + h / 2 * k2, v)
            k4 = rate(x + h * k3, v)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(trajectory)


@pytest.mark.parametrize("switching", ["hysteresis", "memoryless"])
def test_the_team_straddles_the_stable_manifold_of_a_saddle(switching):
    """Theorem 1 started per Assumption 1: 100% straddle, C stays on x = x0 for 60 s."""
    trajectory = _saddle_run(switching)
    assert np.all(np.sign(trajectory[:, L, 0]) != np.sign(trajectory[:, R, 0]))
    assert np.abs(trajectory[:, C, 0]).max() < 1e-9
    # The team travels toward the saddle point along B_S rather than sitting still.
    assert trajectory[-1, C, 1] < 0.5 * trajectory[0, C, 1]


@pytest.mark.parametrize("offset", [-0.02, 0.01, 0.05])
def test_hysteresis_keeps_the_straddle_from_an_eps_close_start_under_weak_repulsion(offset):
    """Assumption 1 with d(x_C, B_S) = eps, repulsion 0.02: the regime where the literal
    tracker works (docs/paper-readings.md, "What the literal tracker can and cannot do")."""
    trajectory = _saddle_run("hysteresis", offset=offset, lam=0.02, height=10.0)
    assert np.all(np.sign(trajectory[:, L, 0]) != np.sign(trajectory[:, R, 0]))
    assert np.abs(trajectory[:, C, 0]).max() < 0.5 * 0.3
