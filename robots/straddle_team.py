"""A saddle-straddle team with a pluggable tracker and guarded straddlers (issue 6).

The team of the paper (Sec. III-B) with two changes that every new tracker
shares, so that the comparison measures the trackers:

1. The tracker C is a ``Tracker``: it sees the team's samples and returns its
   own through-water velocity and the midpoint p_C of J_hat. The straddlers'
   targets are p_C -/+ d_min n as in P4.
2. The J_hat normal n blends C's flow normal (P4) with the direction of the
   straddlers' velocity difference u_R - u_L, weighted by |u_C|^2 and
   (|u_R - u_L| / 2)^2: near a stagnation point C's flow direction is no
   longer the boundary's (it turns toward the unstable manifold), while the
   velocity difference across the straddle still points across it.
3. Each period the team fits one local affine model of the flow to its
   buffered samples (``fit_affine``, the newest ``history`` samples of every
   robot around x_C) and hands it to the tracker.
4. A passive straddler also turns active when its return command would need
   more than ``return_margin`` of the top speed: where the repulsion is strong
   the flow at d_max outruns the robot (measured: the sine at a = 0.1 carried
   a straddler out of the arena), so it returns while it still can.

Everything else is P1-P7: hysteresis or memoryless switching, the go-to
command of the straddlers, the low-pass boundary estimate of x_C.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from robots.estimators.flow_fit import AffineFlow, fit_affine
from robots.estimators.history import SampleHistory
from robots.estimators.lowpass import LowPass
from robots.goto import goto_velocity, saturate
from robots.paper_params import SaddleStraddleParams
from robots.straddler import SWITCHING
from robots.team import ACTIVE, PASSIVE, TRACKER, TeamCommand, TeamObservation, TeamStrategy

__all__ = ["L", "C", "R", "TeamParams", "TeamView", "TrackerCommand", "Tracker",
           "StraddleTeam", "flow_normal", "drift_centre"]

L, C, R = 0, 1, 2
_TEAM = 3
_MODE = {False: PASSIVE, True: ACTIVE}


@dataclass(frozen=True)
class TeamParams(SaddleStraddleParams):
    """The paper's team fields (``SaddleStraddleParams``) plus the team's model and guard.

    history: samples per robot in the buffer (P5) the local model is fitted
        to; >= 2 (the paper's default is 1).
    ridge: the local model's dimensionless ridge (``fit_affine``); >= 0.
    return_margin: a passive straddler turns active when |k (p_i - x_i) - u_i|
        exceeds this fraction of top_speed; in (0, 1].
    The paper's tracker fields segment_points, segment_path and qb_rule are
    accepted (so that a scenario written for the paper strategy runs with any
    tracker) and used only by trackers that say so.
    """

    history: int = 8
    ridge: float = 0.01
    return_margin: float = 0.8

    def __post_init__(self) -> None:
        super().__post_init__()
        self._integer("history", 2)
        self._number("ridge", 0, strict=False)
        self._number("return_margin", 0, strict=True)
        if self.return_margin > 1.0:
            self._fail("return_margin", "a number in (0, 1]")


@dataclass(frozen=True)
class TeamView:
    """What the tracker sees each period (arrays as sampled, robots ordered L, C, R).

    position, flow: (3, 2) newest samples; stamp: (3,); samples: the buffer
    (read only); flow_normal: (2,) unit normal of C's flow oriented from L to
    R (the direction from L to R where C measures no flow); normal: (2,) the
    J_hat normal; commanded: (2,) the through-water displacement C was
    commanded since its previous sample; model: the team's local affine model
    around x_C, None where the samples do not determine one.
    """

    t: float
    position: np.ndarray
    flow: np.ndarray
    stamp: np.ndarray
    samples: SampleHistory
    flow_normal: np.ndarray
    normal: np.ndarray
    commanded: np.ndarray
    model: AffineFlow | None


@dataclass(frozen=True)
class TrackerCommand:
    """C's through-water ``velocity`` (2,) and the J_hat midpoint ``centre`` (2,)."""

    velocity: np.ndarray
    centre: np.ndarray


class Tracker(ABC):
    """How robot C moves; keeps its own state between periods."""

    @abstractmethod
    def command(self, view: TeamView) -> TrackerCommand:
        """C's command for the next period."""


def _oriented(vector: np.ndarray, across: np.ndarray) -> np.ndarray | None:
    """``vector`` normalized and turned to point along ``across``; None if zero."""
    size = math.hypot(vector[0], vector[1])
    if size == 0.0:
        return None
    unit = vector / size
    return -unit if unit @ across < 0.0 else unit


def drift_centre(view: TeamView, gain: float) -> np.ndarray:
    """(2,) p_C for a tracker that drifts with the current: x_C + u_C / k, where C will
    be one time constant 1 / k later (P4's q_B + b u_B / |u_B| for C moving at k b).

    Unlike a fixed look-ahead b it shrinks with the flow, so near a stagnation
    point (the gyre's bottom saddle on its wall) it stays where C is going.
    """
    return view.position[C] + view.flow[C] / gain


def flow_normal(flow: np.ndarray, across: np.ndarray) -> np.ndarray | None:
    """(2,) unit normal of ``flow`` oriented along ``across`` (P4); None where flow = 0."""
    return _oriented(np.array([-flow[1], flow[0]]), across)


class StraddleTeam(TeamStrategy):
    """Straddlers L, R (P1, P2, P4 with the guard) around a pluggable tracker C."""

    def __init__(self, params: TeamParams, tracker: Tracker) -> None:
        self.params = params
        self.tracker = tracker
        p = params
        self._switch = SWITCHING[p.switching]
        self._offsets = np.array([[-p.d_min], [0.0], [p.d_min]])
        self._samples = SampleHistory(_TEAM, p.history, p.history_period)
        self._filter = LowPass(p.filter_tau)
        self._active = [False, False]
        self._targets = np.full((_TEAM, 2), np.nan)
        self._held = np.zeros(2)
        self._commanded = np.zeros(2)
        self._last_t: float | None = None

    @property
    def samples(self) -> SampleHistory:
        """The team's sample buffer (read only)."""
        return self._samples

    @property
    def targets(self) -> np.ndarray:
        """(3, 2) last period's targets p_L, p_C, p_R."""
        return self._targets.copy()

    @property
    def estimate(self) -> np.ndarray:
        """(2,) the low-pass filtered position of the tracker (P7)."""
        return self._filter.value

    def _normals(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(C's flow normal, the J_hat normal), both unit and oriented from L to R."""
        across = x[R] - x[L]
        if not across.any():
            raise ValueError("degenerate formation: the straddlers coincide")
        by_flow = flow_normal(u[C], across)
        by_difference = _oriented(u[R] - u[L], across)
        chord = across / math.hypot(across[0], across[1])
        if by_flow is None:
            return chord, chord if by_difference is None else by_difference
        if by_difference is None:
            return by_flow, by_flow
        blend = (u[C] @ u[C]) * by_flow + 0.25 * ((u[R] - u[L]) @ (u[R] - u[L])) * by_difference
        return by_flow, _oriented(blend, across) if blend.any() else by_flow

    def _model(self, centre: np.ndarray) -> AffineFlow | None:
        samples = self._samples
        weights = np.isfinite(samples.stamp).astype(float).reshape(-1)
        try:
            return fit_affine(samples.sample_position, samples.sample_flow, weights, centre,
                              self.params.ridge)
        except ValueError:
            return None

    def step(self, obs: TeamObservation) -> TeamCommand:
        p = self.params
        shapes = (obs.position.shape, obs.flow.shape, obs.stamp.shape)
        if shapes != ((_TEAM, 2), (_TEAM, 2), (_TEAM,)):
            raise ValueError(f"a straddle team needs position, flow and stamp of shapes "
                             f"(3, 2), (3, 2), (3,) (got {shapes})")
        if self._last_t is not None:
            self._commanded += self._held * (obs.t - self._last_t)
        self._last_t = obs.t
        samples = self._samples
        fresh = samples.receive(obs.position, obs.flow, obs.stamp)
        x, u = samples.position[0], samples.flow[0]
        by_flow, normal = self._normals(x, u)
        view = TeamView(float(samples.stamp[0, C]), x, u, samples.stamp[0], samples, by_flow,
                        normal, self._commanded.copy(), self._model(x[C]))
        if fresh[C]:
            self._commanded[:] = 0.0
        command = self.tracker.command(view)
        targets = command.centre + self._offsets * normal
        velocity = goto_velocity(targets, x, u, p.gain)
        velocity[C] = command.velocity
        limit = p.return_margin * p.top_speed
        for side, i in enumerate((L, R)):
            to_tracker = math.hypot(*(x[i] - x[C]))
            to_target = math.hypot(*(targets[i] - x[i]))
            active = self._switch(self._active[side], to_tracker, to_target, p.d_min, p.d_max,
                                  p.arrive_tol)
            outrun = math.hypot(*velocity[i]) > limit
            self._active[side] = active or outrun
            if not self._active[side]:
                velocity[i] = 0.0
        speed, heading, saturated = saturate(velocity, p.top_speed)
        self._held = speed[C] * np.array([math.cos(heading[C]), math.sin(heading[C])])
        self._filter.update(samples.stamp[0, C], x[C])
        self._targets = targets
        mode = np.array([_MODE[self._active[0]], TRACKER, _MODE[self._active[1]]])
        return TeamCommand(speed=speed, heading=heading, mode=mode, saturated=saturated)
