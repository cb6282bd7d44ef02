"""The paper's saddle-straddle strategy (Sec. III-B, P1-P7) on exact inputs and in a saddle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robots.estimators.idw import idw_interpolate
from robots.goto import goto_velocity
from robots.paper_params import SaddleStraddleParams, StrategyParameterError
from robots.paper_strategy import C, L, R, SaddleStraddleStrategy
from robots.strategies import STRATEGIES, make_strategy
from robots.team import ACTIVE, PASSIVE, TRACKER, TeamObservation
from robots.tracker import TrackerRule

RNG_SEED = 20120514


def _saddle(xy, lam=0.1, x0=0.0, y0=5.0):
    """The linear saddle x' = lam (x - x0), y' = -lam (y - y0); B_S is the line x = x0."""
    xy = np.asarray(xy, dtype=float)
    return np.stack([lam * (xy[..., 0] - x0), -lam * (xy[..., 1] - y0)], axis=-1)


def _observe(t, x, flow=None, stamp=None):
    x = np.asarray(x, dtype=float)
    flow = _saddle(x) if flow is None else np.asarray(flow, dtype=float)
    stamp = np.full(3, float(t)) if stamp is None else np.asarray(stamp, dtype=float)
    return TeamObservation(t=float(t), position=x, flow=flow, stamp=stamp)


# --- straddler switching (P2) --------------------------------------------------------------

_BAND = dict(d_min=0.5, d_max=1.0, lookahead=0.25, arrive_tol=0.3)


def _switching_run(switching):
    """Modes of L and R over a scripted sequence of straddler positions (C stays at 0)."""
    strategy = make_strategy("paper", dict(_BAND, switching=switching))
    c = (0.0, 0.0)
    script = [
        [(-0.5, 0.0), c, (0.5, 0.0)],  # Assumption 1: exactly d_min
        None,  # both at the targets of the previous period
        [(-0.75, 0.25), c, (0.5, 0.25)],  # inside the band
        [(-1.0, 0.0), c, (0.5, 0.25)],  # L exactly at d_max
        [(-0.75, 0.0), c, (0.5, 0.25)],  # L back inside the band, not at its target
        None,  # at the targets again
    ]
    modes, far = [], []
    for k, x in enumerate(script):
        if x is None:
            x = strategy.targets
            x[C] = c
        cmd = strategy.step(_observe(0.1 * k, x))
        modes.append(cmd.mode.tolist())
        far.append(np.hypot(*(strategy.targets[L] - np.asarray(x[L]))))
        assert cmd.mode[C] == TRACKER
        for i in (L, R):
            if cmd.mode[i] == PASSIVE:
                assert cmd.speed[i] == 0.0 and cmd.heading[i] == 0.0
            else:
                assert cmd.speed[i] > 0.0
    return modes, far


def test_hysteresis_starts_active_goes_passive_on_arrival_and_active_past_d_max():
    modes, far = _switching_run("hysteresis")
    a, p, t = ACTIVE, PASSIVE, TRACKER
    assert far[4] > _BAND["arrive_tol"]
    assert modes == [[a, t, a], [p, t, p], [p, t, p], [a, t, p], [a, t, p], [p, t, p]]


def test_memoryless_is_passive_exactly_inside_the_open_band():
    modes, _ = _switching_run("memoryless")
    a, p, t = ACTIVE, PASSIVE, TRACKER
    assert modes == [[a, t, a], [p, t, p], [p, t, p], [a, t, p], [p, t, p], [p, t, p]]


# --- the projected segment and the commands (P1, P3, P4) -----------------------------------


def _random_team(rng):
    x_c = rng.uniform(-1.0, 1.0, 2)
    x = np.array([x_c + rng.normal(0.0, 0.4, 2), x_c, x_c + rng.normal(0.0, 0.4, 2)])
    return x, rng.uniform(-0.2, 0.2, (3, 2))


def test_projected_segment_is_orthogonal_to_the_tracker_flow_and_oriented_l_to_r():
    rng = np.random.default_rng(RNG_SEED)
    params = SaddleStraddleParams()
    signs = set()
    for _ in range(100):
        x, u = _random_team(rng)
        strategy = SaddleStraddleStrategy(params)
        strategy.step(_observe(0.0, x, u))
        p_l, p_c, p_r = strategy.targets
        across = p_r - p_l
        np.testing.assert_allclose(p_l + p_r, 2.0 * p_c, atol=1e-14)
        assert math.isclose(np.hypot(*across), 2.0 * params.d_min, rel_tol=1e-12)
        assert abs(across @ u[C]) <= 1e-12 * np.hypot(*u[C])
        assert across @ (x[R] - x[L]) > 0.0
        q_b = strategy.q_b
        u_b = idw_interpolate(q_b[None], x, u)[0]
        np.testing.assert_allclose(p_c, q_b + params.lookahead * u_b / np.hypot(*u_b), atol=1e-14)
        turn = u[C, 0] * across[1] - u[C, 1] * across[0]
        signs.add(bool(turn > 0))
    assert signs == {True, False}, "both orientations of L and R relative to the flow"


def test_p1_command_gives_ground_velocity_gain_times_offset_with_the_true_flow():
    rng = np.random.default_rng(RNG_SEED)
    params = SaddleStraddleParams(gain=2.0, top_speed=100.0, switching="memoryless")
    for _ in range(50):
        x, u = _random_team(rng)
        strategy = SaddleStraddleStrategy(params)
        cmd = strategy.step(_observe(0.0, x, u))
        assert not cmd.saturated.any()
        moving = cmd.mode != PASSIVE
        ground = cmd.velocity + u
        expected = params.gain * (strategy.targets - x)
        np.testing.assert_allclose(ground[moving], expected[moving], rtol=0, atol=1e-14)
        np.testing.assert_allclose(ground[~moving], u[~moving], rtol=0, atol=0)


def test_saturated_commands_keep_the_heading_of_the_p1_vector():
    rng = np.random.default_rng(RNG_SEED)
    params = SaddleStraddleParams(top_speed=1e-3, switching="memoryless")
    x = np.array([[-0.3, 0.0], [0.0, 0.0], [0.3, 0.0]])
    u = rng.uniform(-0.2, 0.2, (3, 2))
    strategy = SaddleStraddleStrategy(params)
    cmd = strategy.step(_observe(0.0, x, u))
    wanted = goto_velocity(strategy.targets, x, u, params.gain)
    assert cmd.saturated.all() and (cmd.mode == [ACTIVE, TRACKER, ACTIVE]).all()
    np.testing.assert_allclose(cmd.speed, params.top_speed, rtol=1e-15)
    np.testing.assert_allclose(cmd.heading, np.arctan2(wanted[:, 1], wanted[:, 0]), rtol=1e-15)


def test_the_tracker_rule_is_pluggable():
    class Midpoint(TrackerRule):
        def select(self, segment, segment_flow, samples, tracker):
            middle = len(segment) // 2
            return segment[middle], segment_flow[middle]

    x = np.array([[-0.5, 1.0], [0.2, 0.0], [0.5, 1.0]])
    chord = SaddleStraddleStrategy(SaddleStraddleParams(segment_path="straddlers"),
                                   rule=Midpoint())
    chord.step(_observe(0.0, x))
    assert np.array_equal(chord.q_b, [0.0, 1.0])
    through = SaddleStraddleStrategy(SaddleStraddleParams(), rule=Midpoint())
    through.step(_observe(0.0, x))
    assert np.array_equal(through.q_b, x[1])


def test_the_segment_through_the_tracker_holds_its_sample_so_cosine_picks_c():
    """Along J through C the flow most parallel to C's own is C's own (docs/paper-readings.md,
    "What the literal tracker can and cannot do")."""
    x = np.array([[-0.3, 0.05], [0.0, 0.0], [0.3, -0.02]])
    flow = np.array([[0.0, 1.0], [0.1, 1.0], [0.3, 1.0]])
    strategy = make_strategy("paper", {})
    strategy.step(TeamObservation(0.0, x, flow, np.zeros(3)))
    assert np.array_equal(strategy.q_b, x[1])


# --- the boundary estimate (P7) and radio samples ------------------------------------------


def test_estimate_is_the_low_pass_of_the_tracker_position():
    tau, dt = 0.5, 0.1
    strategy = make_strategy("paper", {"filter_tau": tau})
    start, rest = np.array([0.0, 4.0]), np.array([0.1, 3.0])
    for k in range(30):
        x_c = start if k == 0 else rest
        strategy.step(_observe(k * dt, [x_c - (0.3, 0.0), x_c, x_c + (0.3, 0.0)]))
        expected = rest + (start - rest) * math.exp(-k * dt / tau)
        np.testing.assert_allclose(strategy.estimate, expected, rtol=1e-12, atol=1e-14)


def test_an_old_sample_from_the_radio_leaves_the_buffer_and_commands_unchanged():
    first = np.array([[-0.3, 1.0], [0.0, 1.0], [0.3, 1.0]])
    moved = first + 0.05
    late = make_strategy("paper", {})
    repeated = make_strategy("paper", {})
    late.step(_observe(1.0, first))
    repeated.step(_observe(1.0, first))
    stale_r = moved.copy()
    stale_r[R] = (9.0, 9.0)
    a = late.step(_observe(1.1, stale_r, _saddle(stale_r), stamp=[1.1, 1.1, 0.9]))
    kept = moved.copy()
    kept[R] = first[R]
    b = repeated.step(_observe(1.1, kept, _saddle(kept), stamp=[1.1, 1.1, 1.0]))
    assert np.array_equal(late.samples.position[0, R], first[R])
    for field in ("speed", "heading", "mode", "saturated"):
        assert np.array_equal(getattr(a, field), getattr(b, field))


def test_the_strategy_refuses_a_team_it_cannot_steer():
    strategy = make_strategy("paper", {})
    x = np.array([[-0.3, 1.0], [0.0, 1.0], [0.3, 1.0]])
    with pytest.raises(ValueError, match=r"robots \[2\]"):
        strategy.step(_observe(0.0, x, stamp=[0.0, 0.0, np.nan]))
    with pytest.raises(ValueError, match="shapes"):
        strategy.step(TeamObservation(0.0, np.zeros((4, 2)), np.zeros((4, 2)), np.zeros(4)))


# --- parameters and registry ---------------------------------------------------------------


def test_registry_builds_the_paper_strategy_with_overrides():
    assert "paper" in STRATEGIES
    strategy = make_strategy("paper", {"d_min": 2, "d_max": 4, "qb_rule": "dot", "history": 3})
    assert isinstance(strategy, SaddleStraddleStrategy)
    assert strategy.params.d_min == 2.0 and isinstance(strategy.params.d_min, float)
    assert strategy.params == SaddleStraddleParams(d_min=2.0, d_max=4.0, qb_rule="dot", history=3)
    assert strategy.samples.depth == 3


def test_registry_errors_list_the_allowed_names_and_keys():
    with pytest.raises(ValueError, match="unknown strategy 'nope'; allowed: 'paper'"):
        make_strategy("nope", {})
    with pytest.raises(StrategyParameterError, match=r"unknown parameter\(s\) dmin .*d_min"):
        make_strategy("paper", {"dmin": 0.3})


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("d_min", 0.0, r"d_min must be a finite number > 0"),
        ("d_max", 0.3, r"d_max must be a finite number > d_min = 0.3"),
        ("lookahead", -0.1, r"lookahead must be a finite number >= 0"),
        ("gain", math.inf, r"gain must be a finite number > 0"),
        ("top_speed", "fast", r"top_speed must be a finite number > 0 \(got 'fast'\)"),
        ("segment_points", 2, r"segment_points must be an integer >= 3"),
        ("segment_points", 4.0, r"segment_points must be an integer >= 3"),
        ("segment_path", "curved", r"segment_path must be one of"),
        ("switching", "sticky", r"switching must be one of 'hysteresis', 'memoryless'"),
        ("qb_rule", "max", r"qb_rule must be one of 'cosine', 'dot'"),
        ("history", True, r"history must be an integer >= 1"),
        ("history_period", 0.0, r"history_period must be a finite number > 0"),
        ("filter_tau", -1.0, r"filter_tau must be a finite number >= 0"),
        ("arrive_tol", 0.0, r"arrive_tol must be a finite number > 0"),
    ],
)
def test_parameter_errors_name_the_field_and_its_range(field, value, message):
    with pytest.raises(StrategyParameterError, match=r"SaddleStraddleParams\." + message):
        SaddleStraddleParams(**{field: value})


# --- end to end: the team in an exact linear saddle ----------------------------------------


def _saddle_run(params, offset=0.0, lam=0.04, height=7.0, duration=60.0, period=0.1):
    """(T, 3, 2) true positions of the team in x' = V (cos, sin) + u(x), RK4, commands held.

    Assumption 1: C on B_S (x = 0) at y = height above the saddle point, L and R
    at d_min on either side along the normal; ``offset`` shifts C off B_S.
    """
    strategy = make_strategy("paper", params)
    d = strategy.params.d_min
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
    trajectory = _saddle_run({"switching": switching})
    assert np.all(np.sign(trajectory[:, L, 0]) != np.sign(trajectory[:, R, 0]))
    assert np.abs(trajectory[:, C, 0]).max() < 1e-9
    # The team travels toward the saddle point along B_S rather than sitting still.
    assert trajectory[-1, C, 1] < 0.5 * trajectory[0, C, 1]


@pytest.mark.parametrize("offset", [-0.02, 0.01, 0.05])
def test_hysteresis_keeps_the_straddle_from_an_eps_close_start_under_weak_repulsion(offset):
    """Assumption 1 with d(x_C, B_S) = eps, repulsion 0.02: the regime where the literal
    tracker works (docs/paper-readings.md, "What the literal tracker can and cannot do")."""
    trajectory = _saddle_run({"switching": "hysteresis"}, offset=offset, lam=0.02, height=10.0)
    assert np.all(np.sign(trajectory[:, L, 0]) != np.sign(trajectory[:, R, 0]))
    assert np.abs(trajectory[:, C, 0]).max() < 0.5 * 0.3
