"""The start formation of a straddle chain: Assumption 1 for N = 2k + 1 robots.

The paper's Assumption 1 puts C on the boundary and L, R at d_min on either side along its
normal: that is the start of a chain of one tracker (N = 3), at the boundary point nearest the
start point; on a PIM manifold (``ManifoldTruth``) at the t = 0
manifold's crossing of the start point's height nearest the point instead, so that the gyre's
team starts at the height the scenario asks for (docs/paper-readings.md "The gyre start").
A longer chain (``robots.team.formation``) puts its k trackers on the boundary
``start.spacing`` apart in arc length, centred on that point; its end straddlers across from
the end trackers and every shared straddler across from the arc midpoint between its two
trackers, each at d_min on its side (S_0 on the negative side, as L).

A start that no run could score is refused before the run (``check_start``): a robot outside the
flow's domain or on a no-go (NaN) cell of gridded data, and in the PyBullet arena a robot's body
outside the arena, in a wall or on top of another robot (docs/design.md "Faults and statuses").
So is a start point that asks for what no chain gets (``start_moves``): a point outside the
flow's domain (in the arena: one a robot's body could not stand on), or farther than ``FAR``
d_min from the boundary point its chain is centred on. Every point's move, requested and used,
goes into ``summary.json`` (docs/design.md "One formation, pluggable trackers").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.drive.msrv1 import MSRV1
from robots.team.formation import straddler_side
from testbed.errors import StartError
from testbed.flows.base import Box, Flow
from testbed.flows.saddle import ARENA
from testbed.groundtruth.polylines import project
from testbed.groundtruth.truth import Truth
from testbed.groundtruth.truth_pim import ManifoldTruth
from testbed.settings.scenario import Scenario
from testbed.settings.starts import STARTS
from testbed.sim.backends import BACKENDS

__all__ = ["FAR", "StartMove", "chain_anchor", "chain_arcs", "chain_positions",
           "check_start", "height_anchor", "start_moves", "straddle_problem"]

FAR = 5.0
"""How far (in d_min) a start point may lie from the centre its chain is placed on. The shipped
scenarios and suites move theirs at most 4.1 d_min (a gyre's start along its height line,
``height_anchor``); a point farther off asks for a start the truth does not have."""


def chain_arcs(centre: float, robots: int, spacing: float) -> np.ndarray:
    """(N,) arc positions of S_0, C_1, ..., S_{N-1} about a centre tracker arc ``centre``."""
    k = (robots - 1) // 2
    trackers = centre + spacing * (np.arange(k) - (k - 1) / 2)
    inner = 0.5 * (trackers[:-1] + trackers[1:])
    straddlers = np.concatenate([trackers[:1], inner, trackers[-1:]])
    arcs = np.empty(robots)
    arcs[0::2], arcs[1::2] = straddlers, trackers
    return arcs


def height_anchor(truth: Truth, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The crossing of the truth's t = 0 boundary with the horizontal line through ``point``
    nearest it, exactly at its height, and the unit normal of the boundary's segment there,
    turned as the truth's own normal (``anchor``); StartError when the boundary does not cross
    that height."""
    point = np.asarray(point, dtype=float)
    best = None
    for line in truth.polylines(0.0):
        d = line[:, 1] - point[1]  # NaN rows between pieces cross nothing
        for k in np.nonzero(d[:-1] * d[1:] <= 0)[0]:
            if d[k] == d[k + 1]:
                continue  # a horizontal segment on that height: its ends are crossings too
            a, b = line[k], line[k + 1]
            c = np.array([a[0] + d[k] / (d[k] - d[k + 1]) * (b[0] - a[0]), point[1]])
            if best is None or abs(c[0] - point[0]) < abs(best[0][0] - point[0]):
                best = c, b - a
    if best is None:
        raise StartError(f"the start point ({point[0]:g}, {point[1]:g}): the manifold does not "
                         f"cross the height y = {point[1]:g} at t = 0")
    c, tangent = best
    normal = np.array([tangent[1], -tangent[0]]) / np.linalg.norm(tangent)
    return c, normal if normal @ truth.anchor(c)[1] >= 0 else -normal


def chain_anchor(truth: Truth, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The centre of the chain started from ``point`` and the truth's unit normal there: the
    boundary point nearest ``point``, or on a PIM manifold its crossing of ``point``'s height
    (``height_anchor``)."""
    point = np.asarray(point, dtype=float)
    return height_anchor(truth, point) if isinstance(truth, ManifoldTruth) else truth.anchor(point)


def chain_positions(truth: Truth, point: np.ndarray, robots: int, spacing: float,
                    d_min: float) -> np.ndarray:
    """(N, 2) start positions of one chain centred on ``chain_anchor(truth, point)``."""
    c, normal = chain_anchor(truth, point)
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
        raise StartError(f"a chain of {robots} robots at spacing {spacing} does not fit on the "
                         f"boundary ({lengths[-1]:.4g} long) about {tuple(point)}")
    on_line = np.column_stack([np.interp(arcs, lengths, line[:, 0]),
                               np.interp(arcs, lengths, line[:, 1])])
    xy = np.empty((robots, 2))
    for i, p in enumerate(on_line):
        c, normal = truth.anchor(p)
        xy[i] = c if i % 2 else c + straddler_side(i) * d_min * normal
    return xy


def straddle_problem(truth: Truth, xy: np.ndarray, triples: np.ndarray,
                     d_max: float) -> str | None:
    """Why the start positions ``xy`` (N, 2) are not a straddle, or None. Each triple (left,
    tracker, right) of ``triples`` (K, 3) is one when its two straddlers lie on opposite sides
    of the true boundary, each on its side also along the truth's normal at its tracker (the
    side the triple's ``J_hat`` normal sees it on), and within ``d_max`` of the tracker: the
    paper's Assumption 1 for every triple of a chain (docs/trackers.md "The held-out
    protocol")."""
    xy = np.asarray(xy, dtype=float)
    side = np.asarray(truth.side(np.zeros(len(xy)), xy)).astype(int)
    for left, centre, right in np.asarray(triples, dtype=int):
        _, normal = truth.anchor(xy[centre])
        for end in (left, right):
            gap = xy[end] - xy[centre]
            along = float(gap @ normal)
            name = f"straddler {end} of tracker {centre}"
            if np.hypot(*gap) > d_max:
                return f"{name} is {np.hypot(*gap):.3g} from it, beyond d_max = {d_max:g}"
            if np.sign(along) != side[end]:
                return (f"{name} is on side {side[end]:+d} of the boundary but {along:+.3g} "
                        f"along the tracker's normal")
        if side[left] * side[right] >= 0:
            return f"straddlers {left} and {right} of tracker {centre} are not on opposite sides"
    return None


def _box(box: Box) -> str:
    return f"[{box.xmin:g}, {box.xmax:g}] x [{box.ymin:g}, {box.ymax:g}]"


def _place_problem(at: str, x: float, y: float, domain: Box, bodies: bool) -> str | None:
    """Why a robot cannot stand at (x, y), or None; ``at`` names the place in the reason.
    ``bodies``: the robots are mSRV-1 bodies in the arena, disks of the circumscribed radius r
    (the paper's r) that must lie inside the arena's walls."""
    r = MSRV1().circumscribed_radius
    if bodies and not ARENA.contains((x, y)):
        return f"{at} is outside the arena {_box(ARENA)}"
    if bodies and not ARENA.contains((x, y), margin=r):
        return f"{at} is inside a wall: its body (r = {r:.3g} m) crosses the arena's edge"
    if not domain.contains((x, y)):
        return f"{at} is outside the flow's domain {_box(domain)}"
    return None


def _start_problem(xy: np.ndarray, flow: Flow, bodies: bool) -> str | None:
    """Why the start positions ``xy`` (N, 2) cannot be run, or None: a robot that cannot stand
    where it is (``_place_problem``) or on a no-go cell (NaN flow at t = 0), and in the arena
    (``bodies``) two robots' bodies that overlap."""
    r = MSRV1().circumscribed_radius
    for i, (x, y) in enumerate(xy):
        problem = _place_problem(f"robot {i} at ({x:.4g}, {y:.4g})", x, y, flow.domain, bodies)
        if problem is not None:
            return problem
    no_go = np.flatnonzero(~np.all(np.isfinite(flow.velocity(0.0, xy)), axis=-1))
    if no_go.size:
        x, y = xy[no_go[0]]
        return (f"robot {no_go[0]} at ({x:.4g}, {y:.4g}) is on a no-go cell of the flow (no "
                f"finite velocity there at t = 0, a NaN node of the grid); start off NaN cells")
    if bodies:
        gap = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
        i, j = np.unravel_index(np.argmin(gap + np.diag(np.full(len(xy), np.inf))), gap.shape)
        if gap[i, j] < 2 * r:
            return (f"robots {i} and {j} overlap: {gap[i, j]:.3g} m apart, less than two "
                    f"body radii 2 r = {2 * r:.3g} m")
    return None


def check_start(scn: Scenario, flow: Flow, xy: np.ndarray) -> None:
    """Refuse a start that no run could score (module docstring): a StartError of the start's
    key with the reason.
    Kinematic robots are points, checked against the ``flow``'s domain and no-go cells only."""
    bodies = BACKENDS.get(scn.backend).bodies
    problem = _start_problem(np.asarray(xy, dtype=float), flow, bodies)
    if problem is None:
        return
    spec = STARTS.get(scn.start.kind)
    key = f"start.{spec.key}"
    if not spec.points(scn.start):  # positions as given: no formation to blame
        raise StartError(problem, key=key)
    team = scn.strategy.team
    spacing = f", start.spacing = {scn.start.spacing:g}" if team.robots > 3 else ""
    raise StartError(f"the start formation does not fit (strategy.d_min = {team.d_min:g}"
                     f"{spacing}): {problem}", key=key)


@dataclass(frozen=True)
class StartMove:
    """A start point as the scenario asks for it and the centre its chain is placed on."""

    requested: tuple[float, float]
    used: tuple[float, float]

    @property
    def distance(self) -> float:
        return float(np.hypot(self.used[0] - self.requested[0], self.used[1] - self.requested[1]))

    def as_dict(self, d_min: float) -> dict:
        """The move as ``summary.json`` holds it: both points, the distance, also in d_min."""
        return {"requested": list(self.requested), "used": list(self.used),
                "distance": self.distance, "distance_d_min": self.distance / d_min}


def start_moves(scn: Scenario, truth: Truth, domain: Box) -> tuple[StartMove, ...]:
    """Each start point's move onto the truth (none for an explicit start), refused (StartError
    of key ``start.points``) when the point lies outside the flow's ``domain``, or in the arena
    where a robot's body could not stand, or farther than ``FAR`` d_min from its centre."""
    points = STARTS.get(scn.start.kind).points(scn.start)
    if not points:
        return ()
    bodies = BACKENDS.get(scn.backend).bodies
    d_min = scn.strategy.team.d_min
    moves = []
    for k, (x, y) in enumerate(points):
        at = f"point {k} ({x:.4g}, {y:.4g})"
        problem = _place_problem(at, x, y, domain, bodies)
        if problem is not None:
            raise StartError(problem, key="start.points")
        centre, _ = chain_anchor(truth, (x, y))
        move = StartMove((float(x), float(y)), (float(centre[0]), float(centre[1])))
        if move.distance > FAR * d_min:
            ux, uy = move.used
            raise StartError(f"{at} is {move.distance:.4g} ({move.distance / d_min:.3g} d_min) "
                             f"from ({ux:.4g}, {uy:.4g}), where its chain would start on the "
                             f"truth; allowed at most {FAR:g} d_min = {FAR * d_min:.4g} "
                             f"(strategy.d_min = {d_min:g})", key="start.points")
        moves.append(move)
    return tuple(moves)
