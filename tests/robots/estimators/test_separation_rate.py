"""The straddlers' separation rate (robots/estimators/separation_rate.py): a local finite-time
Lyapunov exponent from the team's own paths."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robots.estimators.separation_rate import SeparationRate
from robots.team.contract import TeamObservation
from robots.trackers import make_team
from robots.trackers.combined import CombinedSettings
from tests.robots.trackers.test_psi_odometry import _star

NORMAL = np.array([0.0, 1.0])


def _saddle(r, xy):
    """The linear saddle u = (-r x, r y): it separates points across y = 0 at the rate r."""
    return np.stack([-r * xy[..., 0], r * xy[..., 1]], axis=-1)


def test_on_a_linear_saddle_it_is_the_repulsion_wherever_the_straddlers_are():
    rate = SeparationRate(20)
    for k in range(50):
        half = 0.1 + 0.01 * k  # the straddlers' own motion apart changes nothing
        left, right = np.array([0.3, -half + 0.05]), np.array([0.2, half + 0.05])
        rate.add(left, right, _saddle(0.15, left), _saddle(0.15, right), NORMAL, 0.1)
    assert rate.rate == pytest.approx(0.15, rel=1e-12)


def test_it_weights_each_period_by_its_duration_and_forgets_the_old_ones():
    left, right = np.array([0.0, -0.1]), np.array([0.0, 0.1])
    rate = SeparationRate(1e12)  # no forgetting: the mean over time
    rate.add(left, right, _saddle(0.1, left), _saddle(0.1, right), NORMAL, 0.3)
    rate.add(left, right, _saddle(0.4, left), _saddle(0.4, right), NORMAL, 0.1)
    assert rate.rate == pytest.approx((0.1 * 0.3 + 0.4 * 0.1) / 0.4, rel=1e-9)
    short = SeparationRate(2)
    for r in (0.1, 0.1, 0.1, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5):
        short.add(left, right, _saddle(r, left), _saddle(r, right), NORMAL, 0.1)
    assert short.rate == pytest.approx(0.5, abs=0.01)


def test_attraction_is_negative_and_a_period_without_a_separation_is_skipped():
    left, right = np.array([0.0, -0.1]), np.array([0.0, 0.1])
    rate = SeparationRate(10)
    rate.add(left, right, _saddle(-0.2, left), _saddle(-0.2, right), NORMAL, 0.1)
    rate.add(right, left, _saddle(3.0, right), _saddle(3.0, left), NORMAL, 0.1)  # crossed
    rate.add(left, right, _saddle(3.0, left), _saddle(3.0, right), NORMAL, 0.0)
    assert rate.rate == pytest.approx(-0.2)
    assert SeparationRate(10).rate == 0.0
    with pytest.raises(ValueError, match="memory must be > 1"):
        SeparationRate(1)


def test_the_combined_team_measures_the_stars_repulsion_from_its_straddlers():
    """On the repelling star (a = 0.1) the straddlers' separation rate, averaged over 40 s of
    the team's own path, is the mean of 2 a |grad gamma|^2 along C's path within 15%."""
    flow, gamma = _star(0.1)
    team = make_team("combined")
    settings = dataclasses.replace(CombinedSettings(), repulsion_memory=1e9)
    team = make_team("combined", team.settings, settings)
    (tracker,) = team.tracker_for.values()
    d = team.settings.d_min
    start = np.array([1.65, 0.0])
    x = np.array([start - [d, 0.0], start, start + [d, 0.0]])
    repulsion = []
    for k in range(400):
        t = 0.1 * k
        command = team.step(TeamObservation(t, x, flow(x), np.full(3, t)))
        v = command.speed[:, None] * np.stack([np.cos(command.heading),
                                               np.sin(command.heading)], axis=-1)
        steps = 1e-6 * np.eye(2)
        grad = (gamma(x[1] + steps) - gamma(x[1] - steps)) / 2e-6
        repulsion.append(2 * 0.1 * float(grad @ grad))
        for _ in range(5):  # Euler substeps: the test needs the path, not its last digit
            x = x + 0.02 * (v + flow(x))
    assert tracker.repulsion.rate == pytest.approx(np.mean(repulsion), rel=0.15)
    assert tracker.growth_rate >= tracker.divergence
