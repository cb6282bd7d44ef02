"""The kinematic simulator's per-period checks (``testbed.sim.faults``): a robot aground, a robot
leaving the domain, each episode's onset recorded once, through the shortcut that skips the
checks while every robot is inside and none is aground (docs/design.md "Faults and statuses")."""

import numpy as np

from testbed.flows.base import Box, Flow
from testbed.sim.faults import all_inside
from testbed.sim.kinematic import KinematicSimulator
from testbed.sim.settings import KinematicSettings


class Shoal(Flow):
    """No current, and no value at all (land) where x > 5."""

    slug = "shoal"
    domain = Box(-10.0, 10.0, -10.0, 10.0)
    steady = True

    def velocity(self, t, xy):
        xy = np.asarray(xy, dtype=float)
        return np.where(xy[..., :1] > 5.0, np.nan, 0.0) * np.ones_like(xy)


def _sim(start):
    sim = KinematicSimulator(Shoal(), KinematicSettings(), 0.1, 0.0, np.random.default_rng(0))
    sim.reset(np.array(start, dtype=float), 0.0)
    return sim


def _faults(sim, headings):
    """Step at speed 1 with robot 0 at each of ``headings`` (robot 1 still); the faults."""
    for heading in headings:
        sim.step(np.array([1.0, 0.0]), np.array([heading, 0.0]), sim.poses())
    return [(round(f.t, 9), f.robot, f.kind) for f in sim.faults]


def test_leaving_the_domain_twice_records_two_onsets():
    sim = _sim([[-9.95, 0.0, 0.0], [0.0, 0.0, 0.0]])
    faults = _faults(sim, [np.pi, np.pi, 0.0, 0.0, np.pi, 0.0])
    # out at 0.1 (still out at 0.2), in at 0.4, out again at 0.5; back in at 0.6
    assert faults == [(0.1, 0, "left_domain"), (0.5, 0, "left_domain")]


def test_a_robot_aground_is_held_where_the_period_began_for_the_rest_of_the_run():
    sim = _sim([[4.95, 0.0, 0.0], [0.0, 0.0, 0.0]])
    faults = _faults(sim, [0.0, 0.0, np.pi, np.pi])
    assert faults == [(0.1, 0, "aground")]
    np.testing.assert_array_equal(sim.poses()[:, :2], [[4.95, 0.0], [0.0, 0.0]])


def test_all_inside_is_box_contains_all_edges_nan_and_inf_included():
    box = Box(-1.0, 2.0, 0.0, 1.0)
    cases = [[[-1.0, 0.0], [2.0, 1.0]], [[2.0000001, 0.5]], [[0.0, -1e-300]], [[np.nan, 0.5]],
             [[0.5, np.inf]], [[0.5, 0.5], [0.5, np.nan]], np.zeros((0, 2))]
    for xy in cases:
        xy = np.array(xy, dtype=float).reshape(-1, 2)
        assert all_inside(box, xy) == bool(box.contains(xy).all()), xy
