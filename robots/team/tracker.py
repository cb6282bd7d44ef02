"""How a tracker plugs into the team (docs/trackers.md): what it sees of its PIM triple each
period, what it answers, and how it is registered.

Each tracker robot C of a chain has its own ``Tracker`` (it keeps its own state). Each period
the engine (``robots.team.engine``) hands it a ``TripleView`` of its triple (left, C, right),
left on the negative side, and takes back C's through-water velocity, the midpoint p_C of J_hat
and the J_hat normal n; the triple's straddlers are sent to p_C -/+ d_min n (P4).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np

from robots.estimators.flow_fit import AffineFlow, fit_affine
from robots.estimators.history import SampleHistory
from robots.team.batching import in_groups
from robots.team.settings import TeamSettings

__all__ = ["TripleSamples", "TripleView", "TrackerCommand", "Tracker", "TrackerSpec",
           "command_trackers", "flow_normal"]


def _oriented(vector: np.ndarray, across: np.ndarray) -> np.ndarray | None:
    """``vector`` normalized and turned to point along ``across``; None if zero."""
    size = math.hypot(vector[0], vector[1])
    if size == 0.0:
        return None
    unit = vector / size
    return -unit if unit @ across < 0.0 else unit


def flow_normal(flow: np.ndarray, across: np.ndarray) -> np.ndarray | None:
    """(2,) unit normal of ``flow`` oriented along ``across`` (P4); None where flow = 0."""
    return _oriented(np.array([-flow[1], flow[0]]), across)


class TripleSamples:
    """The part of the team's sample buffer that one triple (left, C, right) reads: views of
    the ``SampleHistory`` arrays, made once, that follow the buffer as it takes in samples.

    newest_position, newest_flow: (3, 2) and newest_stamp: (3,) the newest samples of left, C,
    right; position, flow: (h, 3, 2) and stamp: (h, 3) every slot of the triple's robots, in
    robot order.
    """

    def __init__(self, samples: SampleHistory, triple: tuple[int, int, int]) -> None:
        left, _, right = triple
        # neighbours in the chain, so slices (views of the buffer, no copies) pick the triple
        rows = (slice(left, right + 1) if left < right else
                slice(left, right - 1 if right else None, -1))
        columns = slice(min(left, right), max(left, right) + 1)
        self.newest_position = samples.position[0, rows]
        self.newest_flow = samples.flow[0, rows]
        self.newest_stamp = samples.stamp[0, rows]
        self.position = samples.position[:, columns]
        self.flow = samples.flow[:, columns]
        self.stamp = samples.stamp[:, columns]


class GatheredTriple:
    """The same reads as ``TripleSamples`` for a triple whose robots are not neighbours in the
    team (a chain re-formed after a loss, ``robots.team.engine``): gathered from the buffer at
    every read instead of views."""

    def __init__(self, samples: SampleHistory, triple: tuple[int, int, int]) -> None:
        self._samples = samples
        self._rows, self._columns = list(triple), sorted(triple)

    newest_position = property(lambda self: self._samples.position[0, self._rows])
    newest_flow = property(lambda self: self._samples.flow[0, self._rows])
    newest_stamp = property(lambda self: self._samples.stamp[0, self._rows])
    position = property(lambda self: self._samples.position[:, self._columns])
    flow = property(lambda self: self._samples.flow[:, self._columns])
    stamp = property(lambda self: self._samples.stamp[:, self._columns])


def triple_samples(samples: SampleHistory, triple: tuple[int, int, int]
                   ) -> TripleSamples | GatheredTriple:
    """The buffer's part for ``triple``: views where its robots are neighbours, else gathered."""
    left, _, right = triple
    return TripleSamples(samples, triple) if abs(left - right) == 2 else \
        GatheredTriple(samples, triple)


class TripleView:
    """What one tracker sees of its triple (left, C, right) this period, as sampled.

    t: the stamp of C's newest sample. position, flow: (3, 2) the newest samples of left, C,
    right; stamp: (3,). sample_position, sample_flow: (h * 3, 2), sample_stamp: (h * 3,) every
    buffered sample of the triple's robots, slot by slot in robot order (unfilled slots
    infinitely far, stamped -inf; ``SampleHistory``). commanded: (2,) the through-water
    displacement C was commanded since its previous sample. The normals and the local affine
    model are computed when first asked for. The arrays are the buffer's own: read them
    during this period, copy what must outlive it.
    """

    def __init__(self, samples: TripleSamples | GatheredTriple, commanded: np.ndarray) -> None:
        self._samples = samples
        self._models: dict[float, AffineFlow | None] = {}
        self.renew(commanded)

    def renew(self, commanded: np.ndarray) -> None:
        """Make this the view of the next period (the engine keeps one view per tracker):
        the buffer's newest samples read afresh, ``commanded``, and nothing computed yet."""
        samples = self._samples
        self.t = float(samples.newest_stamp[1])
        self.position = samples.newest_position
        self.flow = samples.newest_flow
        self.stamp = samples.newest_stamp
        self.commanded = commanded
        self._normals: tuple[np.ndarray, np.ndarray] | None = None
        self._models.clear()

    @property
    def sample_position(self) -> np.ndarray:
        return self._samples.position.reshape(-1, 2)

    @property
    def sample_flow(self) -> np.ndarray:
        return self._samples.flow.reshape(-1, 2)

    @property
    def sample_stamp(self) -> np.ndarray:
        return self._samples.stamp.reshape(-1)

    def _normal_pair(self) -> tuple[np.ndarray, np.ndarray]:
        if self._normals is None:
            self._normals = _triple_normals(self.position, self.flow)
        return self._normals

    @property
    def flow_normal(self) -> np.ndarray:
        """(2,) the unit normal of C's flow oriented from left to right (P4); the direction
        from left to right where C measures no flow."""
        return self._normal_pair()[0]

    @property
    def blended_normal(self) -> np.ndarray:
        """(2,) C's flow normal blended with the direction of the straddlers' velocity
        difference u_right - u_left, weighted by |u_C|^2 and (|u_right - u_left| / 2)^2, oriented
        from left to right (docs/trackers.md): near a stagnation point C's flow direction is no
        longer the boundary's, while the velocity difference across the straddle still points
        across it."""
        return self._normal_pair()[1]

    def model(self, ridge: float) -> AffineFlow | None:
        """The local affine model of the flow around x_C fitted to the triple's buffered samples
        (``fit_affine`` with ``ridge``), or None where they do not determine one."""
        if ridge not in self._models:
            weights = np.isfinite(self.sample_stamp).astype(float)
            try:
                self._models[ridge] = fit_affine(self.sample_position, self.sample_flow,
                                                 weights, self.position[1], ridge)
            except ValueError:
                self._models[ridge] = None
        return self._models[ridge]


def _triple_normals(position: np.ndarray, flow: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(C's flow normal, the blended normal) of a triple's newest samples (``TripleView``)."""
    across = position[2] - position[0]
    if not across.any():
        raise ValueError("degenerate formation: the straddlers coincide")
    by_flow = flow_normal(flow[1], across)
    difference = flow[2] - flow[0]
    by_difference = _oriented(difference, across)
    chord = across / math.hypot(across[0], across[1])
    if by_flow is None:
        return chord, chord if by_difference is None else by_difference
    if by_difference is None:
        return by_flow, by_flow
    blend = (flow[1] @ flow[1]) * by_flow + 0.25 * (difference @ difference) * by_difference
    return by_flow, _oriented(blend, across) if blend.any() else by_flow


class TrackerCommand(NamedTuple):
    """C's through-water ``velocity`` (2,), the J_hat midpoint ``centre`` p_C (2,) and the unit
    J_hat ``normal`` n (2,) oriented from left to right, along which the straddlers go (P4)."""

    velocity: np.ndarray
    centre: np.ndarray
    normal: np.ndarray


class Tracker(ABC):
    """How one tracker robot C moves; it keeps its own state between periods."""

    batch_key: Hashable | None = None
    """Trackers of one class whose ``batch_key`` is equal and not None are commanded together,
    by ``command_batch`` (``command_trackers``); None, the default: one at a time."""

    @abstractmethod
    def command(self, view: TripleView) -> TrackerCommand:
        """C's command for the next period."""

    @classmethod
    def command_batch(cls, trackers: Sequence[Tracker], views: Sequence[TripleView]
                      ) -> list[TrackerCommand]:
        """The commands of ``trackers`` of this class and one ``batch_key`` on their ``views``,
        each bit for bit its own ``command`` (docs/trackers.md "Batches"); by default one by
        one. A tracker that overrides it computes them along an array axis."""
        return [tracker.command(view) for tracker, view in zip(trackers, views, strict=True)]

    def take_over(self, donors: Mapping[int, Tracker], t: float, x: np.ndarray,
                  u: np.ndarray) -> bool:
        """Called once on a fresh tracker whose robot, a straddler until now, becomes a tracker
        when the chain re-forms after a loss (``robots.team.engine``): ``donors`` the trackers of
        its new straddlers that were trackers until now, on the boundary, by their place in its
        triple (0 left, 2 right); (t, x, u) its robot's newest sample. True when it now knows
        where the boundary is relative to its robot, so that the engine need not first send it
        to its J_hat centre; by default nothing is handed over (False)."""
        return False


def command_trackers(trackers: Sequence[Tracker], views: Sequence[TripleView]
                     ) -> list[TrackerCommand]:
    """Each tracker's command on its view, in order: those of one class and one ``batch_key``
    together (``Tracker.command_batch``), the others one by one."""
    if len(trackers) == 1:  # a chain of three alone, every period
        return [trackers[0].command(views[0])]

    def key(tracker: Tracker) -> Hashable:
        return (type(tracker), tracker.batch_key) if tracker.batch_key is not None else \
            id(tracker)

    return in_groups(list(zip(trackers, views, strict=True)), lambda pair: key(pair[0]),
                     lambda pairs: type(pairs[0][0]).command_batch(*zip(*pairs, strict=True)))


@dataclass(frozen=True)
class TrackerSpec:
    """A registered tracker (``robots.trackers``).

    settings: its settings dataclass (only the fields it reads; docs/design.md "Settings").
    build: ``build(settings, team)`` makes one ``Tracker`` for one tracker robot.
    summary: one line for listings.
    team_defaults: the ``TeamSettings`` defaults this tracker changes, by field name.
    """

    settings: type
    build: Callable[[Any, TeamSettings], Tracker]
    summary: str
    team_defaults: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
