"""The combined tracker (robots/trackers/combined.py) and its filter
(robots/estimators/biased_zero.py): the gradient-normal zero's offset is a state, learnt while
the odometry is exact; where the boundary repels strongly the readings hold C where the
odometry alone loses it, and where the zero is biased C keeps the odometry."""

from __future__ import annotations

import numpy as np
import pytest

from robots.estimators.biased_zero import BiasedZeroFilter
from robots.trackers import TRACKERS, make_team
from robots.trackers.combined import CombinedSettings, CombinedTracker
from tests.robots.trackers.test_psi_odometry import _run, _star

L, C, R = 0, 1, 2
START = np.array([1.65, 0.0])


def test_with_its_error_known_the_filter_reads_the_zero_as_its_offset():
    f = BiasedZeroFilter(np.array([1.0]))
    for _ in range(50):
        f.predict(1.0, 0.0, 0.0, np.zeros(1))
        f.update(0.0 + 0.2 * 0.07, 0.2, np.ones(1), 1e-6)
    assert f.error == 0.0, "no variance on E: every reading goes to the offset"
    assert f.bias == pytest.approx(0.07, rel=1e-3)


def test_with_its_offset_known_the_filter_corrects_its_error():
    f = BiasedZeroFilter(np.array([0.0]))
    f.state[1] = 0.05  # the offset, known exactly
    f.set_error(0.0, 0.01)
    for _ in range(20):
        f.predict(1.0, 0.0, 0.0, np.zeros(1))
        f.update(0.03 + 0.2 * 0.05, 0.2, np.ones(1), 1e-6)
    assert f.error == pytest.approx(0.03, abs=1e-4), "the reading less the known offset"
    assert f.bias == 0.05


def test_it_is_registered_and_builds_its_own_tracker():
    team = make_team("combined")
    assert TRACKERS["combined"].settings is CombinedSettings
    assert all(isinstance(t, CombinedTracker) for t in team.tracker_for.values())


def test_on_a_conservative_star_it_keeps_the_odometry():
    """a = 0: a closed streamline, exact for the odometry; the zero's offset is learnt, not
    followed: C within 0.01 d_min of the boundary over 40 s."""
    flow, gamma = _star(0.0)
    trajectory = _run("combined", flow, START, 40.0)
    assert np.abs(gamma(trajectory[:, C])).max() < 0.01 * 0.3


def test_on_a_strongly_repelling_star_it_keeps_the_straddle_the_odometry_loses():
    """a = 0.1: psi-odometry's error grows as e^(div t) and it loses the boundary within 60 s;
    the readings of the zero, less its learnt offset, keep L and R on either side."""
    flow, gamma = _star(0.1)
    combined = _run("combined", flow, START, 60.0)
    sides = np.stack([gamma(combined[:, i]) for i in (L, R)])
    assert np.all(np.sign(sides[0]) != np.sign(sides[1]))
    assert np.abs(gamma(combined[:, C])).max() < 0.5 * 0.3
    alone = _run("psi-odometry", flow, START, 60.0)
    assert np.abs(gamma(alone[:, C])).max() > 0.3
