"""The psi-odometry Kalman tracker (robots/trackers/psi_kalman.py): where the gradient-normal
zero is biased it keeps the psi odometry, and where the boundary repels strongly
its absolute measurement keeps the straddle the odometry alone loses."""

from __future__ import annotations

import numpy as np

from tests.robots.trackers.test_psi_odometry import _run, _star

L, C, R = 0, 1, 2
START = np.array([1.65, 0.0])


def test_on_a_conservative_star_it_keeps_the_odometry_where_the_zero_is_biased():
    """a = 0: the boundary is a closed streamline, exact for the odometry, while the zero's
    estimate is off by its bias; the filter learns that from its innovations and C stays
    within 0.01 d_min of the boundary over 60 s, as with the odometry alone."""
    flow, gamma = _star(0.0)
    for name in ("psi-kalman", "psi-odometry"):
        trajectory = _run(name, flow, START, 60.0)
        assert np.abs(gamma(trajectory[:, C])).max() < 0.01 * 0.3, name


def test_on_a_strongly_repelling_star_it_keeps_the_straddle():
    """a = 0.1: the odometry's error grows as e^(div t) and psi-odometry loses the team within
    60 s; the fused tracker keeps L and R on either side and C within 0.5 d_min."""
    flow, gamma = _star(0.1)
    fused = _run("psi-kalman", flow, START, 60.0)
    sides = np.stack([gamma(fused[:, i]) for i in (L, R)])
    assert np.all(np.sign(sides[0]) != np.sign(sides[1]))
    assert np.abs(gamma(fused[:, C])).max() < 0.5 * 0.3
    alone = _run("psi-odometry", flow, START, 60.0)
    assert np.abs(gamma(alone[:, C])).max() > 0.3
