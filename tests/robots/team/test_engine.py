"""The straddle engine (robots/team/engine.py) on exact inputs: the straddlers' switching (P2)
and guard, the shared straddlers of a chain, the estimate (P7), samples from a radio, the
team's settings, and a chain of three against the paper's equations written out here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robots.team import Mode, TeamObservation, TeamSettings
from robots.team.engine import StraddleChain
from robots.team.tracker import Tracker, TrackerCommand
from robots.trackers import make_team
from robots.trackers.paper import PaperSettings

A, P, T = Mode.ACTIVE, Mode.PASSIVE, Mode.TRACKER


def _saddle(xy, lam=0.1, x0=0.0, y0=5.0):
    """The linear saddle x' = lam (x - x0), y' = -lam (y - y0); B_S is the line x = x0."""
    xy = np.asarray(xy, dtype=float)
    return np.stack([lam * (xy[..., 0] - x0), -lam * (xy[..., 1] - y0)], axis=-1)


def _observe(t, x, flow=None, stamp=None):
    x = np.asarray(x, dtype=float)
    flow = _saddle(x) if flow is None else np.asarray(flow, dtype=float)
    stamp = np.full(len(x), float(t)) if stamp is None else np.asarray(stamp, dtype=float)
    return TeamObservation(t=float(t), position=x, flow=flow, stamp=stamp)


class _Holding(Tracker):
    """C stays put (v = 0) and hands its straddlers J_hat through itself along C's flow
    normal (or ``normal`` if given)."""

    def __init__(self, normal=None):
        self.normal = normal

    def command(self, view):
        normal = view.flow_normal if self.normal is None else np.asarray(self.normal, float)
        return TrackerCommand(np.zeros(2), view.position[1].copy(), normal)


def _holding_team(normal=None, **team):
    return StraddleChain(TeamSettings(**team), None, lambda settings, team: _Holding(normal))


# --- straddler switching (P2) --------------------------------------------------------------

_BAND = dict(d_min=0.5, d_max=1.0, arrive_tol=0.3)


def _switching_run(switching):
    """Modes of L and R over a scripted sequence of straddler positions (C stays at 0)."""
    strategy = make_team("paper", TeamSettings(switching=switching, **_BAND),
                         PaperSettings(lookahead=0.25))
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
            x[1] = c
        cmd = strategy.step(_observe(0.1 * k, x))
        modes.append(cmd.mode.tolist())
        far.append(np.hypot(*(strategy.targets[0] - np.asarray(x[0]))))
        assert cmd.mode[1] == T
        for i in (0, 2):
            if cmd.mode[i] == P:
                assert cmd.speed[i] == 0.0 and cmd.heading[i] == 0.0
            else:
                assert cmd.speed[i] > 0.0
    return modes, far


def test_hysteresis_starts_active_goes_passive_on_arrival_and_active_past_d_max():
    modes, far = _switching_run("hysteresis")
    assert far[4] > _BAND["arrive_tol"]
    assert modes == [[A, T, A], [P, T, P], [P, T, P], [A, T, P], [A, T, P], [P, T, P]]


def test_memoryless_is_passive_exactly_inside_the_open_band():
    modes, _ = _switching_run("memoryless")
    assert modes == [[A, T, A], [P, T, P], [P, T, P], [A, T, P], [P, T, P], [P, T, P]]


def test_a_passive_straddler_returns_before_the_current_outruns_it():
    team = _holding_team(return_margin=0.8, top_speed=0.3, d_max=10.0)
    x = np.array([[0.0, -0.3], [0.0, 0.0], [0.0, 0.3]])
    calm = np.array([[0.1, 0.0], [0.1, 0.0], [0.1, 0.0]])
    team.step(_observe(0.0, x, calm))
    assert (team.step(_observe(0.1, x, calm)).mode[[0, 2]] == P).all()
    far = np.array([[0.0, -0.6], [0.0, 0.0], [0.0, 0.35]])
    # L's return command: k (p - x) - u = (0, 0.3) - (0.1, -0.22) = (-0.1, 0.52), above
    # 0.8 x 0.3 = 0.24; R's (0, -0.05) - (0.1, 0) is below it
    strong = np.array([[0.1, -0.22], [0.1, 0.0], [0.1, 0.0]])
    mode = team.step(_observe(0.2, far, strong)).mode
    assert mode[0] == A and mode[2] == P, "inside (d_min, d_max) yet outrun"
    unguarded = _holding_team(top_speed=0.3, d_max=10.0)
    for k, (xy, flow) in enumerate([(x, calm), (x, calm), (far, strong)]):
        mode = unguarded.step(_observe(0.1 * k, xy, flow)).mode
    assert mode[0] == P, "return_margin = 0 is the paper's straddler: no guard"


def test_a_shared_straddler_goes_to_the_mean_of_its_targets_and_measures_from_the_midpoint():
    """Chain of 5 in a uniform flow: both trackers' J_hat normals are (0, 1); S_2 gets
    (C_1 + d n + C_3 + d n) / 2 = (2, 0.3) and sits 0.5 from the midpoint (2, 0) of its
    trackers, inside the band (0.3, 0.6) (it is 1.118 from either tracker, outside)."""
    team = _holding_team(robots=5, switching="memoryless")
    x = np.array([[1.0, -0.3], [1.0, 0.0], [2.0, 0.5], [3.0, 0.0], [3.0, -0.3]])
    flow = np.tile([0.1, 0.0], (5, 1))
    cmd = team.step(_observe(0.0, x, flow))
    np.testing.assert_allclose(team.targets, [[1, -0.3], [1, 0], [2, 0.3], [3, 0], [3, -0.3]],
                               rtol=0, atol=1e-15)
    # the end straddlers sit exactly at d_min (outside the open band): active, at their
    # targets, so they only cancel the current: v = -u
    assert cmd.mode.tolist() == [A, T, P, T, A]
    np.testing.assert_allclose(cmd.speed, [0.1, 0.0, 0.0, 0.0, 0.1], rtol=1e-15)
    np.testing.assert_allclose(cmd.heading[[0, 4]], math.pi, rtol=1e-15)


def test_near_a_stagnation_point_the_straddle_turns_to_the_velocity_difference():
    """C measures no flow; u_R - u_L = (0.08, 0) orients J_hat along x."""
    strategy = make_team("hybrid")
    x = np.array([[-0.2, -0.2], [0.0, 0.0], [0.2, 0.2]])
    flow = np.array([[-0.04, 0.0], [0.0, 0.0], [0.04, 0.0]])
    strategy.step(_observe(0.0, x, flow))
    targets = strategy.targets
    np.testing.assert_allclose(targets[2] - targets[0], [0.6, 0.0], atol=1e-15)


# --- the estimate (P7), radio samples, the contract ----------------------------------------


def test_estimate_is_the_low_pass_of_the_middle_tracker_position():
    tau, dt = 0.5, 0.1
    for robots in (3, 7):
        strategy = make_team("paper", TeamSettings(robots=robots, filter_tau=tau))
        assert strategy.estimator == {3: 1, 7: 3}[robots]
        start, rest = np.array([0.0, 4.0]), np.array([0.1, 3.0])
        for k in range(30):
            x_c = start if k == 0 else rest
            x = x_c + np.column_stack([0.3 * (np.arange(robots) - strategy.estimator),
                                       0.3 * (np.arange(robots) % 2 == 0)])
            strategy.step(_observe(k * dt, x))
            expected = rest + (start - rest) * math.exp(-k * dt / tau)
            np.testing.assert_allclose(strategy.estimate, expected, rtol=1e-12, atol=1e-14)


def test_an_old_sample_from_the_radio_leaves_the_buffer_and_commands_unchanged():
    first = np.array([[-0.3, 1.0], [0.0, 1.0], [0.3, 1.0]])
    moved = first + 0.05
    late, repeated = make_team("paper"), make_team("paper")
    late.step(_observe(1.0, first))
    repeated.step(_observe(1.0, first))
    stale_r = moved.copy()
    stale_r[2] = (9.0, 9.0)
    a = late.step(_observe(1.1, stale_r, _saddle(stale_r), stamp=[1.1, 1.1, 0.9]))
    kept = moved.copy()
    kept[2] = first[2]
    b = repeated.step(_observe(1.1, kept, _saddle(kept), stamp=[1.1, 1.1, 1.0]))
    assert np.array_equal(late.samples.position[0, 2], first[2])
    for field in ("speed", "heading", "mode", "saturated"):
        assert np.array_equal(getattr(a, field), getattr(b, field))


def test_the_team_refuses_observations_it_cannot_steer():
    strategy = make_team("paper")
    x = np.array([[-0.3, 1.0], [0.0, 1.0], [0.3, 1.0]])
    with pytest.raises(ValueError, match=r"robots \[2\]"):
        strategy.step(_observe(0.0, x, stamp=[0.0, 0.0, np.nan]))
    with pytest.raises(ValueError, match=r"a chain of 3 needs .* shapes"):
        strategy.step(TeamObservation(0.0, np.zeros((4, 2)), np.zeros((4, 2)), np.zeros(4)))


def test_the_team_says_what_it_is():
    strategy = make_team("paper", TeamSettings(robots=5, d_min=0.4, d_max=0.9))
    assert strategy.settings == TeamSettings(robots=5, d_min=0.4, d_max=0.9)
    assert strategy.tracker_settings == PaperSettings()
    assert strategy.size == 5 and strategy.roles == ("L", "C", "R", "C", "L")
    assert strategy.trackers == (1, 3) and strategy.straddlers == (0, 2, 4)
    assert strategy.triples == ((0, 1, 2), (4, 3, 2)) and strategy.estimator == 1
    assert list(Mode) == [Mode.PASSIVE, Mode.ACTIVE, Mode.TRACKER, Mode.HOLD]
    assert [int(m) for m in Mode] == [0, 1, 2, 3]


def test_settings_report_every_broken_relation():
    assert TeamSettings().violations() == []
    assert TeamSettings(robots=4, d_min=0.5, d_max=0.5).violations() == [
        ("robots", "must be odd (straddler, tracker, ..., straddler)"),
        ("d_max", "must be greater than d_min (0.5)"),
    ]
    with pytest.raises(ValueError, match="d_max must be greater than d_min"):
        make_team("paper", TeamSettings(d_max=0.2))


# --- a chain of three is the paper's triple ------------------------------------------------


def _paper_triple(x, u, active, d_min, d_max, gain, top_speed, b, m, tol):
    """One period of the paper's strategy for L, C, R written out from its equations as the
    docs read them (P1-P6, cosine rule, J_t through C, hysteresis), for whole-team samples."""
    half = (m - 1) // 2
    f_left, f_right = np.linspace(0, 1, half + 1)[:-1], np.linspace(0, 1, m - half)[1:]
    q = np.concatenate([x[0] + f_left[:, None] * (x[1] - x[0]), x[1][None],
                        x[1] + f_right[:, None] * (x[2] - x[1])])
    d2 = ((q[:, None, :] - x[None, :, :]) ** 2).sum(-1)
    on = d2 <= 1e-24
    w = np.where(on.any(1, keepdims=True), on, 1 / np.maximum(d2, 1e-24))
    uq = (w @ u) / w.sum(1)[:, None]
    score = (uq @ u[1]) / np.maximum(np.hypot(uq[:, 0], uq[:, 1]), np.finfo(float).tiny)
    k = int(score.argmax())
    p_c = q[k] + b / np.hypot(*uq[k]) * uq[k]
    n = np.array([-u[1, 1], u[1, 0]]) / np.hypot(*u[1])
    n = n if n @ (x[2] - x[0]) >= 0 else -n
    p = np.array([p_c - d_min * n, p_c, p_c + d_min * n])
    v = gain * (p - x) - u
    modes = [0, 2, 0]
    for side, i in enumerate((0, 2)):
        to_c, to_p = np.hypot(*(x[i] - x[1])), np.hypot(*(p[i] - x[i]))
        band = d_min * (1 + 1e-9) < to_c < d_max * (1 - 1e-9)
        active[side] = to_p > tol if active[side] else not band
        v[i] = v[i] if active[side] else 0.0
        modes[i] = 1 if active[side] else 0
    speed = np.hypot(v[:, 0], v[:, 1])
    return np.minimum(speed, top_speed), np.arctan2(v[:, 1], v[:, 0]), modes


def test_a_chain_of_three_commands_as_the_papers_equations():
    """Sixty periods in a linear saddle, the team moved by its own commands: the engine and
    the equations written out above agree to rounding, mode for mode."""
    settings = TeamSettings(gain=1.0, top_speed=0.3)
    team = make_team("paper", settings, PaperSettings(lookahead=0.1, segment_points=41))
    x = np.array([[-0.3, 7.0], [0.02, 7.0], [0.3, 7.1]])
    active = [False, False]
    for k in range(60):
        u = _saddle(x, lam=0.04, y0=0.0)
        cmd = team.step(_observe(0.1 * k, x, u))
        speed, heading, modes = _paper_triple(x, u, active, 0.3, 0.6, 1.0, 0.3, 0.1, 41, 0.15)
        assert cmd.mode.tolist() == modes
        np.testing.assert_allclose(cmd.speed, speed, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(cmd.heading[speed > 0], heading[speed > 0], atol=1e-12)
        x = x + 0.1 * (cmd.velocity + u)
