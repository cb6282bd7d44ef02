"""The radio (testbed.sensors.radio) and the robots' decentralized copies
(robots.team.decentralized).

Exact answers where the channel has one (latency, message period, range, the
perfect radio), the long-run statistics of loss and bursts within binomial
bounds, and the paper's claims as properties of whole runs.
"""

import math

import numpy as np
import pytest

from robots.team import Mode, TeamCommand, TeamObservation, TeamSettings, TeamStrategy
from robots.team.decentralized import DecentralizedTeam, StaleHandling
from robots.trackers import make_team
from testbed.cli import main
from testbed.errors import UsageError
from testbed.run.rundir import summarize
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.sensors.radio import RadioChannel, RadioSpec
from testbed.settings.scenario import load_scenario

PERIOD = 0.1


def _channel(n=3, seed=0, **spec):
    return RadioChannel(RadioSpec(**spec), n, np.random.default_rng(seed))


def _drive(channel, steps, xy=None):
    """Run ``steps`` exchanges of samples stamped with their time; returns the view stamps."""
    n = channel.robots
    xy = np.zeros((n, 2)) if xy is None else xy
    stamps = []
    for k in range(steps):
        t = k * PERIOD
        _, _, stamp = channel.exchange(t, xy, xy + t, np.ones((n, 2)), np.full(n, t))
        stamps.append(stamp)
    return np.array(stamps)


def test_the_default_radio_is_perfect_and_bad_values_name_their_key():
    assert RadioSpec().perfect
    assert not RadioSpec(latency=0.1).perfect and not RadioSpec(range=5.0).perfect
    with pytest.raises(UsageError, match=r"key 'radio\.drop' must be less than or equal to 1 "
                                         r"\(got 1.5\)"):
        load_scenario("star", ["radio.drop=1.5"])
    with pytest.raises(UsageError, match=r"key 'radio\.dorp' is not a setting; allowed keys of "
                                         r"\[radio\]: .*did you mean 'radio\.drop'"):
        load_scenario("star", ["radio.dorp=0.5"])
    with pytest.raises(UsageError, match=r"radio\.coping' must be one of 'as_sent' or "
                                         r"'extrapolate'"):
        load_scenario("star", ['radio.coping="guess"'])


def test_a_perfect_channel_hands_every_sample_over_at_once():
    stamps = _drive(_channel(), 5)
    np.testing.assert_array_equal(stamps[-1], np.full((3, 3), 0.4))


def test_latency_delays_every_message_to_the_first_tick_after_it():
    stamps = _drive(_channel(latency=0.25), 10)
    others = ~np.eye(3, dtype=bool)
    for k, stamp in enumerate(stamps):
        t = k * PERIOD
        heard = max(0.0, round(t - 0.3, 9))  # sent at tick j arrives at the tick >= j + 0.25
        np.testing.assert_allclose(stamp[others], heard, atol=1e-12)
        np.testing.assert_allclose(np.diag(stamp), t)


def test_the_message_period_spaces_the_broadcasts():
    stamps = _drive(_channel(message_period=0.5), 12)
    expected = np.floor(np.arange(12) * PERIOD / 0.5 + 1e-9) * 0.5
    np.testing.assert_allclose(stamps[:, 0, 1], expected, atol=1e-12)


def test_out_of_range_teammates_are_never_heard_and_close_ones_always():
    xy = np.array([[0.0, 0.0], [0.4, 0.0], [1.0, 0.0]])
    channel = _channel(range=0.7)
    stamps = _drive(channel, 6, xy)
    assert stamps[-1, 0, 1] == stamps[-1, 1, 2] == pytest.approx(0.5)
    assert stamps[-1, 0, 2] == stamps[-1, 2, 0] == 0.0  # only the deployment handshake
    assert channel.stats()["radio_delivered_fraction"] == pytest.approx(4 / 6)


@pytest.mark.parametrize("spec, tol", [
    (dict(drop=0.3), 0.012),  # 4 sigma of 24000 independent messages
    # bursts correlate the losses: about 4 sigma with the variance (2 - e - x) / (e + x) = 7x
    (dict(drop=0.05, burst_enter=0.05, burst_exit=0.2, burst_drop=0.9), 0.025),
])
def test_long_run_loss_matches_the_gilbert_elliott_stationary_rate(spec, tol):
    channel = _channel(n=4, seed=7, **spec)
    _drive(channel, 2000)
    expected = RadioSpec(**spec).loss_rate
    assert channel.attempted == 2000 * 12
    assert abs((1 - channel.delivered / channel.attempted) - expected) < tol


def test_bursts_last_one_over_burst_exit_messages_on_average():
    channel = _channel(n=2, seed=3, burst_enter=0.02, burst_exit=0.1)
    stamps = _drive(channel, 12000)
    heard = np.diff(stamps[:, 0, 1]) > 0
    runs, length = [], 0
    for ok in heard:
        if ok:
            if length:
                runs.append(length)
            length = 0
        else:
            length += 1
    assert len(runs) > 100
    assert np.mean(runs) == pytest.approx(1 / 0.1, rel=0.2)


def test_late_and_reordered_messages_never_replace_newer_ones():
    stamps = _drive(_channel(seed=1, latency=0.1, jitter=0.5), 300)
    assert np.all(np.diff(stamps, axis=0) >= 0)
    assert np.all(29.9 - stamps[-1] <= 0.1 + 0.5 + PERIOD + 1e-9)


def test_the_same_seed_gives_the_same_messages():
    a, b = (_drive(_channel(seed=5, drop=0.4, jitter=0.3), 200) for _ in range(2))
    c = _drive(_channel(seed=6, drop=0.4, jitter=0.3), 200)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


class _Recorder(TeamStrategy):
    """Records what it is shown and commands nothing: to read the copies' inputs."""

    settings = TeamSettings(top_speed=1.0)
    tracker_settings = None

    def __init__(self):
        self.seen = []

    def step(self, obs):
        self.seen.append(obs)
        n = len(obs.stamp)
        return TeamCommand(np.zeros(n), np.zeros(n), np.zeros(n, dtype=np.int8),
                           np.zeros(n, dtype=bool))

    @property
    def estimate(self):
        return np.zeros(2)


def _views(t, xy, stamp, n=3):
    flow = np.tile([0.2, 0.0], (n, n, 1))
    return t, np.broadcast_to(xy, (n, n, 2)).copy(), flow, np.broadcast_to(stamp, (n, n)).copy()


def test_extrapolation_dead_reckons_a_teammate_moving_at_constant_velocity():
    team = DecentralizedTeam(_Recorder, StaleHandling("extrapolate"))
    velocity = np.array([0.3, -0.1])
    for s in (0.0, 0.5):  # two messages from every robot, then none for a while
        team.step_views(*_views(s, np.ones((3, 2)) + velocity * s, np.full(3, s)))
    t = 1.7
    t_, xy, flow, stamp = _views(t, np.ones((3, 2)) + velocity * 0.5, np.full(3, 0.5))
    for i in range(3):
        xy[i, i], stamp[i, i] = np.ones(2) + velocity * t, t  # each robot's own sample is fresh
    team.step_views(t_, xy, flow, stamp)
    seen = team.copies[0].seen[-1]
    np.testing.assert_allclose(seen.position, np.ones((3, 2)) + velocity * t, atol=1e-12)
    np.testing.assert_array_equal(seen.stamp, np.full(3, t))


def test_a_robot_holds_station_when_a_teammate_is_stale_and_waits_for_one_never_heard():
    team = DecentralizedTeam(_Recorder, StaleHandling(hold_after=1.0))
    t, xy, flow, stamp = _views(0.0, np.zeros((3, 2)), np.full(3, 0.0))
    stamp[0, 2] = -np.inf
    cmd = team.step_views(t, xy, flow, stamp)
    assert cmd.mode.tolist() == [Mode.HOLD, 0, 0]
    t, xy, flow, stamp = _views(2.0, np.zeros((3, 2)), np.full(3, 2.0))
    stamp[1, 0] = 0.5  # robot 1 last heard robot 0 1.5 ago
    cmd = team.step_views(t, xy, flow, stamp)
    assert cmd.mode.tolist() == [0, Mode.HOLD, 0]
    assert cmd.speed[1] == pytest.approx(0.2) and abs(cmd.heading[1]) == pytest.approx(math.pi)


def test_copies_on_a_perfect_radio_command_exactly_as_the_central_strategy():
    world = build_world(load_scenario("star", ["duration=3"]))
    central = make_team("paper")
    team = DecentralizedTeam(lambda: make_team("paper"))
    assert team.size == 3 and team.roles == central.roles and team.estimator == 1
    sim = world.simulator
    sim.reset(world.initial_poses, 0.0)
    for _ in range(30):
        t, poses = sim.t, sim.poses()
        reading = world.localizer.observe(t, poses)
        obs = TeamObservation(t, reading.pose[:, :2], world.probe.measure(t, poses[:, :2]),
                              reading.stamp)
        a, b = central.step(obs), team.step(obs)
        for key in ("speed", "heading", "mode", "saturated"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
        np.testing.assert_array_equal(central.estimate, team.estimate)
        sim.step(a.speed, a.heading, reading.pose)


def _series(overrides, radio_spec=None):
    world = build_world(load_scenario("star", overrides))
    if radio_spec is not None:
        team = DecentralizedTeam(lambda: make_team("paper"))
        world.strategies = [team]
        world.radios = [RadioChannel(radio_spec, team.size, np.random.default_rng(0))]
    with world:
        record = run_world(world)
    return world, record


def test_a_perfect_radio_through_the_copies_repeats_the_run_bit_for_bit():
    plain_world, plain = _series(["duration=20", "noise.measurement=0.01"])
    assert plain_world.radios == [None], "a perfect radio needs no stage"
    _, radio = _series(["duration=20", "noise.measurement=0.01"], RadioSpec())
    assert set(plain.series) == set(radio.series)
    for key in plain.series:
        np.testing.assert_array_equal(plain.series[key], radio.series[key])


def test_the_literal_tracker_moves_as_without_a_radio_and_its_straddlers_do_not():
    """docs/paper-readings.md P6: the cosine rule on the segment through C returns q_B = x_C
    (up to ties at rounding level with a neighbouring node), so C steers by its own sample and
    delays and loss move the straddlers, not C."""
    _, plain = _series(["duration=30"])
    world, lossy = _series(["duration=30", "radio.latency=2.0", "radio.drop=0.5"])
    assert isinstance(world.strategies[0], DecentralizedTeam) and world.radios[0] is not None
    moved = np.abs(plain.series["true_xy"] - lossy.series["true_xy"]).max(axis=(0, 2))
    assert moved[1] < 0.05 * 0.3 and min(moved[0], moved[2]) > 0.1
    metrics = summarize(world, lossy)["metrics"]
    assert metrics["straddle_fraction"] == 1.0
    # 2 s late, plus 0.1 s per lost message on average (loss 0.5), less the first 2 s
    # when the robots still know each other's deployment samples
    assert 1.9 < metrics["radio_teammate_age_mean"] < 2.2
    assert metrics["radio_teammate_age_max"] >= 2.0


def test_straddlers_out_of_each_others_range_lose_the_straddle():
    """L and R sit 2 d_min = 0.6 apart: below that range each orients J_hat by a stale
    position of the other and the sides swap; at 1 m the radio is as good as perfect."""
    far = summarize(*_series(["duration=60", "radio.range=0.5"]))["metrics"]
    near = summarize(*_series(["duration=60", "radio.range=1.0"]))["metrics"]
    assert far["straddle_fraction"] < 0.6
    assert near["straddle_fraction"] == 1.0


def test_a_radio_run_from_the_command_line_records_its_statistics(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "star", "--set", "duration=3", "--set", "radio.latency=0.5",
                 "--out", str(out), "--quiet"]) == 0
    text = (out / "scenario.toml").read_text()
    assert "[radio]" in text and "latency = 0.5" in text
    again = tmp_path / "again"
    assert main(["run", str(out / "scenario.toml"), "--out", str(again), "--quiet"]) == 0
    a, b = np.load(out / "run.npz"), np.load(again / "run.npz")
    for key in a.files:
        np.testing.assert_array_equal(a[key], b[key])
