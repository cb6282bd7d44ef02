"""The formation: a chain of N = 2k + 1 robots along the boundary (docs/design.md "One
formation, pluggable trackers"; the paper's Sec. III-B for N = 3).

The paper's strategy is for "a team of N >= 3 robots" but describes three. Here the robots are
ordered S_0, C_1, S_2, C_3, ..., S_{N-1}: the k trackers C (odd indices) sit on the boundary,
the k + 1 straddlers S (even indices) alternate sides, S_0 on the negative side. Each tracker
with its two neighbours is a paper triple (left, C, right), left on the negative side; a
straddler between two trackers is shared by both. With N = 3 the chain is the paper's triple
(L, C, R) = (0, 1, 2).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

__all__ = ["Formation", "chain", "straddler_side"]


def straddler_side(index: int) -> int:
    """-1 or +1: the side of the boundary straddler ``index`` (even) keeps, S_0 on -1."""
    return -1 if index % 4 == 0 else 1


@dataclass(frozen=True)
class Formation:
    """The shape of one chain of ``size`` robots.

    roles: per robot, "C" for a tracker and, for a straddler, the side it keeps: "L" (the
        negative side, as the paper's L) or "R"; ("L", "C", "R") for N = 3.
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
