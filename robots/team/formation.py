"""The formation: a chain of N = 2k + 1 robots along the boundary (docs/design.md "One
formation, pluggable trackers"; the paper's Sec. III-B for N = 3).

The paper's strategy is for "a team of N >= 3 robots" but describes three. Here the robots are
ordered S_0, C_1, S_2, C_3, ..., S_{N-1}: the k trackers C (odd indices) sit on the boundary,
the k + 1 straddlers S (even indices) alternate sides, S_0 on the negative side. Each tracker
with its two neighbours is a paper triple (left, C, right), left on the negative side; a
straddler between two trackers is shared by both. With N = 3 the chain is the paper's triple
(L, C, R) = (0, 1, 2).

A chain that loses a robot re-forms over the others (``reformed``, docs/trackers.md "A chain
that loses a robot"): ``chain_over`` is the chain over some robots of a team, in chain order.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

__all__ = ["Formation", "chain", "chain_over", "reformed", "straddler_side"]


def straddler_side(index: int) -> int:
    """-1 or +1: the side of the boundary straddler ``index`` (even) keeps, S_0 on -1."""
    return -1 if index % 4 == 0 else 1


@dataclass(frozen=True)
class Formation:
    """The shape of one chain of ``size`` robots.

    roles: per robot, "C" for a tracker and, for a straddler, the side it keeps: "L" (the
        negative side, as the paper's L) or "R"; ("L", "C", "R") for N = 3; "-" for a robot
        outside the chain (``chain_over``).
    trackers, straddlers: robot indices, in chain order.
    triples: (left, tracker, right) per tracker, left on the negative side.
    served: per straddler (in the order of ``straddlers``), the trackers whose J_hat gives it a
        target, in chain order: one for an end straddler, two for a shared one.
    estimator: the middle tracker, whose filtered position is the team's estimate (P7).
    """

    size: int
    roles: tuple[str, ...]
    trackers: tuple[int, ...]
    straddlers: tuple[int, ...]
    triples: tuple[tuple[int, int, int], ...]
    served: tuple[tuple[int, ...], ...]
    estimator: int


@functools.cache
def chain(robots: int) -> Formation:
    """The formation of a chain of ``robots`` = N robots; ValueError unless N is odd and >= 3."""
    if robots < 3 or robots % 2 == 0:
        raise ValueError(f"a chain has an odd number of robots >= 3 (got {robots})")
    trackers = tuple(range(1, robots, 2))
    straddlers = tuple(range(0, robots, 2))
    triples = tuple((j - 1, j, j + 1) if straddler_side(j - 1) < 0 else (j + 1, j, j - 1)
                    for j in trackers)
    roles = tuple("C" if i % 2 else ("L" if straddler_side(i) < 0 else "R")
                  for i in range(robots))
    served = tuple(tuple(j for j in trackers if abs(j - s) == 1) for s in straddlers)
    return Formation(robots, roles, trackers, straddlers, triples, served,
                     trackers[(len(trackers) - 1) // 2])


def chain_over(members: tuple[int, ...], size: int, flipped: bool = False) -> Formation:
    """The chain over the robots ``members`` (in chain order, an odd number >= 3) of a team of
    ``size``: member k takes the place of robot k of ``chain(len(members))``, every straddler on
    the other side when ``flipped``; the other robots have role "-". ``chain_over(range(N), N)``
    is ``chain(N)``."""
    members = tuple(members)
    base = chain(len(members))
    sign = -1 if flipped else 1

    def side(k: int) -> int:
        return sign * straddler_side(k)

    roles = ["-"] * size
    for k, robot in enumerate(members):
        roles[robot] = "C" if k % 2 else ("L" if side(k) < 0 else "R")
    triples = tuple((members[k - 1], members[k], members[k + 1]) if side(k - 1) < 0
                    else (members[k + 1], members[k], members[k - 1]) for k in base.trackers)
    return Formation(size, tuple(roles), tuple(members[k] for k in base.trackers),
                     tuple(members[k] for k in base.straddlers), triples,
                     tuple(tuple(members[j] for j in s) for s in base.served),
                     members[base.estimator])


def reformed(members: tuple[int, ...], flipped: bool, lost: int
             ) -> tuple[tuple[int, ...], bool, int] | None:
    """The chain a chain over ``members`` (``flipped`` as in ``chain_over``) re-forms into when
    robot ``lost`` is gone: (members, flipped, spare), two robots fewer, or None when ``lost`` is
    not a member or fewer than three would remain. Every robot keeps its side of the boundary:
    the robots on the shorter side of the gap move one place towards it, each straddler
    becoming a tracker and each tracker a straddler (about d_min to go), and the robot at that
    far end is left over as the spare. A loss at an end changes no role: the end pair goes (end
    straddler and tracker)."""
    members = tuple(members)
    if lost not in members or len(members) < 5:
        return None
    p = members.index(lost)
    left, right = members[:p], members[p + 1:]
    if not left:  # S_0: the rest moves two places, keeping roles, with the sides' labels flipped
        return right[1:], not flipped, right[0]
    if not right:
        return left[:-1], flipped, left[-1]
    if len(right) <= len(left):  # the right part moves one place left; its far end is spare
        return left + right[:-1], flipped, right[-1]
    # the left part moves one place right, the right part keeps its roles two places down
    return left[1:] + right, not flipped, left[0]
