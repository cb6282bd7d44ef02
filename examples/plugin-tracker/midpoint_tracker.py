"""Tracker "midpoint", an example plug-in: C steers to the midpoint of its two straddlers,
pushed ahead along its own flow.

Each period p_C = x_C + pull ((x_L + x_R) / 2 - x_C) + b u_C / ||u_C||; C goes there with the
team's go-to command, and the straddlers go to p_C -/+ d_min n, n C's flow normal oriented from
L to R. With the straddlers on either side, their midpoint lies near the boundary, so the pull
brings C back to it when it drifts off.

A plug-in is one module like this one: a settings dataclass (bounds in each field's metadata,
relations in ``violations()``: the testbed validates ``[strategy]`` against it), a ``Tracker``
and a ``SPEC = TrackerSpec(...)``, registered under the entry point group
``lcs_testbed.trackers`` (pyproject.toml).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robots.team.goto import goto_velocity
from robots.team.segment import projected_normal
from robots.team.settings import TeamSettings
from robots.team.tracker import Tracker, TrackerCommand, TrackerSpec, TripleView

__all__ = ["MidpointSettings", "MidpointTracker", "SPEC"]


@dataclass(frozen=True)
class MidpointSettings:
    """lookahead: b, how far ahead along C's flow it aims (length); >= 0.
    pull: the share of the way to the straddlers' midpoint C aims each period; in [0, 1]."""

    lookahead: float = field(default=0.1, metadata={"ge": 0})
    pull: float = field(default=0.5, metadata={"ge": 0, "le": 1})


class MidpointTracker(Tracker):
    """C between its straddlers (module docstring)."""

    def __init__(self, settings: MidpointSettings, team: TeamSettings) -> None:
        self.settings, self.team = settings, team

    def command(self, view: TripleView) -> TrackerCommand:
        x_l, x_c, x_r = view.position
        u_c = view.flow[1]
        speed = float(np.hypot(*u_c))
        ahead = self.settings.lookahead * u_c / speed if speed > 0 else np.zeros(2)
        p_c = x_c + self.settings.pull * ((x_l + x_r) / 2 - x_c) + ahead
        return TrackerCommand(goto_velocity(p_c, x_c, u_c, self.team.gain), p_c,
                              projected_normal(u_c, x_l, x_r))


SPEC = TrackerSpec(MidpointSettings, MidpointTracker,
                   "example plug-in: C steers to its straddlers' midpoint, ahead along its flow")
