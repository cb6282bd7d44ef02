"""The team's settings: the formation, the straddlers, the go-to command, the sample buffer and
the boundary estimate (docs/paper-readings.md P1, P2, P5, P7).

A plain frozen dataclass that declares its constraints (docs/design.md "Settings"): bounds in
each field's metadata (``gt``, ``ge``, ``lt``, ``le``), choices as ``Literal`` types, relations
between fields in ``violations()``. It checks nothing itself; the testbed validates scenario
tables against it. Each tracker's own settings live beside it in ``robots.trackers``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

__all__ = ["Switching", "TeamSettings"]

Switching = Literal["hysteresis", "memoryless"]
"""The straddler switching readings of P2 (``robots.team.straddler.SWITCHING``)."""


@dataclass(frozen=True)
class TeamSettings:
    """The settings every tracker's team shares.

    Lengths are in the flow's length unit (metres in the arena, paper units in the kinematic
    double gyre), times in its time unit.

    robots: N, the robots of the chain S_0, C_1, S_2, ..., S_{N-1}; odd, >= 3; N = 3 is the
        paper's triple L, C, R (``robots.team.formation``).
    d_min: the straddlers' distance from p_C along the J_hat normal (p_L, p_R = p_C -/+ d_min n)
        and the lower edge of their passive band (P2, P4); > 0.
    d_max: the upper edge of the passive band (P2); > d_min.
    gain: k of the go-to command v = k (p - x) - u, in 1 / time (P1); > 0.
    top_speed: the robots' top through-water speed; commands are scaled down to it (P1); > 0.
    switching: the straddlers' switching reading (P2): "hysteresis" (the text's automaton) or
        "memoryless" (the equation as printed).
    arrive_tol: the distance to p_i at which an active straddler counts as arrived and turns
        passive ("hysteresis"); > 0. A straddler chasing a target that moves with the tracker
        lags it by about the tracker's ground speed over the gain, so below that the automaton
        stays active once there; the default is 1.5 x the paper tracker's default look-ahead.
    filter_tau: tau of the boundary estimate's low-pass filter (P7); >= 0, 0 = unfiltered.
    return_margin: a passive straddler also turns active when its return command
        |k (p_i - x_i) - u_i| exceeds this fraction of top_speed, so that it returns while the
        current at d_max cannot yet outrun it (docs/trackers.md); in [0, 1], 0 = no guard (the
        paper's straddlers).
    history: h, the samples per robot in the team's buffer, the current one included (P5);
        >= 1. The buffer is the team's: every tracker of a chain reads its own triple's part.
    history_period: Delta T, the least time between two kept samples of a robot (P5); > 0.
    """

    robots: int = field(default=3, metadata={"ge": 3})
    d_min: float = field(default=0.3, metadata={"gt": 0})
    d_max: float = field(default=0.6, metadata={"gt": 0})
    gain: float = field(default=1.0, metadata={"gt": 0})
    top_speed: float = field(default=0.3, metadata={"gt": 0})
    switching: Switching = "hysteresis"
    arrive_tol: float = field(default=0.15, metadata={"gt": 0})
    filter_tau: float = field(default=1.0, metadata={"ge": 0})
    return_margin: float = field(default=0.0, metadata={"ge": 0, "le": 1})
    history: int = field(default=1, metadata={"ge": 1})
    history_period: float = field(default=0.1, metadata={"gt": 0})

    def violations(self) -> list[tuple[str, str]]:
        """(field, what it must be) for every broken relation between fields; empty when fine."""
        found = []
        if self.robots % 2 == 0:
            found.append(("robots", "must be odd (straddler, tracker, ..., straddler)"))
        if not self.d_max > self.d_min:
            found.append(("d_max", f"must be greater than d_min ({self.d_min})"))
        return found
