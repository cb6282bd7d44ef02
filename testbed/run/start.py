"""The start formation of a straddle chain: Assumption 1 for N = 2k + 1 robots.

The paper's Assumption 1 puts C on the boundary and L, R at d_min on either side along its
normal: that is the start of a chain of one tracker (N = 3), at the boundary point nearest the
start point. A longer chain (``robots.team.formation``) puts its k trackers on the boundary
``start.spacing`` apart in arc length, centred on that point; its end straddlers across from
the end trackers and every shared straddler across from the arc midpoint between its two
trackers, each at d_min on its side (S_0 on the negative side, as L).
"""

from __future__ import annotations

import numpy as np

from robots.team.formation import straddler_side
from testbed.errors import UsageError
from testbed.groundtruth.curves import project
from testbed.scoring.truth import Truth
from testbed.settings.scenario import Scenario

__all__ = ["chain_arcs", "chain_positions", "chain_start"]


def chain_arcs(centre: float, robots: int, spacing: float) -> np.ndarray:
    """(N,) arc positions of S_0, C_1, ..., S_{N-1} about a centre tracker arc ``centre``."""
    k = (robots - 1) // 2
    trackers = centre + spacing * (np.arange(k) - (k - 1) / 2)
    inner = 0.5 * (trackers[:-1] + trackers[1:])
    straddlers = np.concatenate([trackers[:1], inner, trackers[-1:]])
    arcs = np.empty(robots)
    arcs[0::2], arcs[1::2] = straddlers, trackers
    return arcs


def chain_positions(truth: Truth, point: np.ndarray, robots: int, spacing: float,
                    d_min: float) -> np.ndarray:
    """(N, 2) start positions of one chain centred on the boundary point nearest ``point``."""
    c, normal = truth.anchor(np.asarray(point, dtype=float))
    if robots == 3:
        # one tracker: nothing to spread along the boundary, so no detour through its arc
        return np.array([c - d_min * normal, c, c + d_min * normal])
    line = truth.polylines(0.0)[0]
    lengths = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
    centre = float(project(line, c).arclength)
    arcs = chain_arcs(centre, robots, spacing)
    if truth.period:
        arcs = arcs % truth.period
    elif arcs.min() < 0 or arcs.max() > lengths[-1]:
        raise UsageError(f"a chain of {robots} robots at spacing {spacing} does not fit on the "
                         f"boundary ({lengths[-1]:.4g} long) about {tuple(point)}")
    on_line = np.column_stack([np.interp(arcs, lengths, line[:, 0]),
                               np.interp(arcs, lengths, line[:, 1])])
    xy = np.empty((robots, 2))
    for i, p in enumerate(on_line):
        c, normal = truth.anchor(p)
        xy[i] = c if i % 2 else c + straddler_side(i) * d_min * normal
    return xy


def chain_start(scn: Scenario, truth: Truth, robots: int, d_min: float) -> np.ndarray:
    """(N x teams, 2) start positions, one chain of ``robots`` per start point, spaced
    ``scn.start.spacing`` apart."""
    if scn.start.kind != "assumption1":
        raise UsageError(f"{scn.source}: key 'start.kind': a chain starts by 'assumption1' "
                         "(one start point per chain)")
    return np.concatenate([chain_positions(truth, p, robots, scn.start.spacing, d_min)
                           for p in scn.start.points])
