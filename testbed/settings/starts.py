"""The start formations by name (docs/design.md "Registries", "One formation, pluggable
trackers"): the ``[start]`` table's settings and what the run needs of each kind. A start from
another package registers its ``StartSpec`` under the entry point group ``lcs_testbed.starts``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from testbed.registry import Registry, Spec

__all__ = ["STARTS", "Assumption1Start", "ExplicitStart", "SearchStart", "StartSpec"]

Point = tuple[float, float]
PlaceChain = Callable[[Point, float], np.ndarray]
"""``place(point, spacing)``: the (N, 2) start positions of one chain centred on the truth near
``point`` with its trackers ``spacing`` apart (``testbed.run.start.chain_positions``)."""


@dataclass(frozen=True)
class Assumption1Start:
    """``kind = "assumption1"``: one team per point of ``points``; its middle tracker on the truth
    nearest the point, its trackers ``spacing`` apart along the truth and its straddlers at d_min
    on either side along the normal (paper Assumption 1, ``testbed.run.start``). ``disable``:
    [robot, t] pairs, robots (indices over all teams) whose motors and radio die at time t: the
    robot drifts and its chain re-forms without it (``testbed.run.robot_loss``)."""

    kind: str = "assumption1"
    points: tuple[tuple[float, float], ...] = ()
    spacing: float = field(default=1.0, metadata={"gt": 0})
    disable: tuple[tuple[int, float], ...] | None = None

    def violations(self) -> list[tuple[str, str]]:
        return [] if self.points else [("points", "needs at least one [x, y]")]


@dataclass(frozen=True)
class ExplicitStart:
    """``kind = "explicit"``: every robot's [x, y], teams one after another, each in its chain
    order (S_0, C_1, ..., S_{N-1}; L, C, R for three)."""

    kind: str = "explicit"
    positions: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class SearchStart:
    """``kind = "search"``: a team of three starts on a line through ``at`` along x, ``spread``
    apart, knowing nothing of the structure, and finds a boundary with its probes, its own
    motion and the walls of the flow's domain (``robots.team.search``); it hands over to its
    tracker once it has formed a straddle, and gives up after ``give_up`` time units (default:
    the run's duration).
    ``points``: where the truth is traced from, as for ``assumption1`` (the team is not told)."""

    kind: str = "search"
    at: tuple[float, float] = (0.0, 0.0)
    spread: float = field(default=0.3, metadata={"gt": 0})
    give_up: float | None = None
    points: tuple[tuple[float, float], ...] = ()

    def violations(self) -> list[tuple[str, str]]:
        return [] if self.points else [("points", "needs one [x, y] to trace the truth from")]


def _search_line(settings: SearchStart, place: PlaceChain) -> np.ndarray:
    x, y = settings.at
    return np.array([[x - settings.spread, y], [x, y], [x + settings.spread, y]], dtype=float)


@dataclass(frozen=True)
class StartSpec(Spec):
    """A start kind: ``build(settings, place)`` gives every robot's (N x teams, 2) start
    position, chains placed by ``place`` (``PlaceChain``); ``key``: the field that names the
    positions or points, for errors; ``teams(settings, robots)``: how many teams of ``robots``
    it starts; ``trace_point(settings)``: where a traced truth starts tracing; ``points
    (settings)``: the start points moved onto the truth (recorded in ``summary.json``);
    ``searches``: whether the team must find the structure first (``SearchStart``)."""

    build: Callable[[object, PlaceChain], np.ndarray]
    key: str
    teams: Callable[[object, int], int]
    trace_point: Callable[[object], Point]
    points: Callable[[object], Sequence[Point]]
    searches: bool = False
    """The team starts without the structure and searches for it (``robots.team.search``)."""


def _chains(settings: Assumption1Start, place: PlaceChain) -> np.ndarray:
    return np.concatenate([place(p, settings.spacing) for p in settings.points])


STARTS: Registry[StartSpec] = Registry("start kind", "lcs_testbed.starts", StartSpec)
"""The start kinds, by the name a scenario's ``start.kind`` uses."""
STARTS.register(StartSpec(
    "assumption1", Assumption1Start, _chains, key="points",
    teams=lambda settings, robots: len(settings.points),
    trace_point=lambda settings: settings.points[0], points=lambda settings: settings.points))
STARTS.register(StartSpec(
    "explicit", ExplicitStart,
    lambda settings, place: np.array(settings.positions, dtype=float), key="positions",
    teams=lambda settings, robots: len(settings.positions) // robots,
    trace_point=lambda settings: settings.positions[1], points=lambda settings: ()))
STARTS.register(StartSpec(
    "search", SearchStart, _search_line, key="at", teams=lambda settings, robots: 1,
    trace_point=lambda settings: settings.points[0], points=lambda settings: (),
    searches=True))
