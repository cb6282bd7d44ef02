"""The held-out chain of 9 on the sharp star, `star0` (docs/trackers.md "Why every tracker loses
the held-out chain star0"): its generated start, its truth, the scoring and the chain code agree,
since a tracker given the boundary holds the case its whole duration. What every real tracker
loses there is its own estimates, not a case no team could straddle."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robots import trackers
from robots.team.settings import TeamSettings
from robots.team.tracker import Tracker, TrackerCommand, TrackerSpec, TripleView
from testbed.flows.base import AnalyticCurve
from testbed.run.rundir import execute
from testbed.settings.scenario import build_flow, load_scenario
from testbed.studies.case_generator import load_suite


@dataclass(frozen=True)
class _Nothing:
    """The given-boundary tracker reads no setting."""


class _GivenBoundary(Tracker):
    """C is pulled onto the flow's analytic boundary (a Newton step on gamma per time constant),
    p_C is C itself and the J_hat normal the boundary's, oriented from left to right as every
    tracker's (P4): a tracker whose every estimate is exact."""

    def __init__(self, curve: AnalyticCurve, team: TeamSettings) -> None:
        self.curve, self.team = curve, team

    def command(self, view: TripleView) -> TrackerCommand:
        x = view.position[1]
        gamma, grad = float(self.curve.gamma(x)), self.curve.grad(x)
        normal = grad / math.hypot(*grad)
        if normal @ (view.position[2] - view.position[0]) < 0.0:
            normal = -normal
        return TrackerCommand(-self.team.gain * gamma * grad / (grad @ grad), x.copy(), normal)


def test_a_tracker_given_the_boundary_holds_the_heldout_chain_star0(tmp_path, monkeypatch):
    case = next(c for c in load_suite("heldout").cases if c.label.startswith("star0-"))
    assert "strategy.robots=9" in case.overrides and "start.spacing=0.729" in case.overrides
    curve = build_flow(load_scenario(case.scenario, list(case.overrides))).analytic_boundary()
    monkeypatch.setitem(trackers.TRACKERS, "given-boundary", TrackerSpec(
        _Nothing, lambda settings, team: _GivenBoundary(curve, team), "exact estimates"))
    scn = load_scenario(case.scenario, [*case.overrides, 'strategy.name="given-boundary"'])
    summary = execute(scn, tmp_path / "run", figures=False)
    metrics = summary["metrics"]
    assert summary["status"] == "completed" and summary["verdict"]["held"]
    assert metrics["straddle_fraction"] == 1.0 and metrics["valid_fraction"] == 1.0
    assert metrics["c_error_max_dmin"] < 1e-4
    perimeter = float(np.hypot(*np.diff(curve.polyline(20001), axis=0).T).sum())
    assert metrics["arc_speed"] * scn.duration > perimeter, "every tracker passed every tip"
