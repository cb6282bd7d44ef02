"""Tracker "psi-odometry": C holds the stream function it started on (docs/trackers.md).

Principle. In a steady incompressible flow the stream function psi is constant along
streamlines, and the boundary is one. C integrates d psi = v dx - u dy along its own path
(``robots.estimators.stream_function``, the trapezoid rule on its own samples and measured
displacement), so its psi relative to its start, on the boundary by Assumption 1, is observable
without any derivative estimate: the error E = psi_C - psi_ref. Each period L's and R's psi are
re-anchored to C's by the trapezoid integral across the formation, and C is pulled along the
J_hat normal to where psi, linear on each leg of L-C-R, equals the reference. Three additions
make it a tracker of the paper's flows as well:

- Divergence. Where the flow is not divergence-free the integral is the flux across C's path,
  and the flux E between the boundary and C grows at the rate div u (for any material line
  element, d/dt cross(dl, u) = (tr J) cross(dl, u) in a steady flow): on the paper's boundary
  flows div u = 2 a |grad gamma|^2 on the boundary, the repulsion. E is grown by the mean
  divergence of the triple's local affine model (``div_memory`` periods), E <- E (1 + div dt)
  + d psi, which is zero on average in an incompressible flow, whatever the strain.
- Closing the loop. On a closed boundary C passes its own start again: where it crosses the
  line through its start across its starting flow, within ``d_max`` of it and after having
  been more than 2 d_max away, E is reset to the trapezoid integral from the start point (on
  the boundary) to C, removing the error accumulated over the lap.
- Stagnation points. The psi error maps to an offset E / |u|, which diverges where the flow
  stops (saddle junctions, stagnation points): the pull is capped at ``max_pull`` d_min, the
  level point is taken on the leg of L-C-R nearest C (one branch), and where psi does not change
  along L-C-R C only drifts. Where C's flow is slower than ``stall`` times the straddlers'
  half velocity difference the straddlers go along the team's blended normal, elsewhere along
  C's flow normal (the exact psi gradient direction in an incompressible flow).

Assumptions. A steady flow; C starts on the boundary (Assumption 1); the measured flow and
displacement are good enough that their integral's random walk stays small against d_min over
the run (or over a lap, on a closed boundary).

Where it should fail. Time-dependent flows, where psi is not constant along particle paths (the
time-dependent gyre); under measurement noise the integral is a random walk, about
sigma_m sqrt(t dt) in offset, closed only by a lap; where the divergence estimate is off, E
grows at the error's rate times e^(div t), so strongly repelling boundaries with noise lose it.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from robots.estimators.kick_meter import RunningMean
from robots.estimators.stream_function import across, drift_time, increment, level_point
from robots.team.settings import TeamSettings
from robots.team.tracker import Tracker, TrackerCommand, TrackerSpec, TripleView, flow_normal
from robots.trackers.restoring import MODEL_TEAM, LocalModelSettings, drift_centre

__all__ = ["PsiOdometrySettings", "PsiOdometryTracker", "LoopCloser", "SPEC"]


@dataclass(frozen=True)
class PsiOdometrySettings(LocalModelSettings):
    """The model's ``ridge`` (``LocalModelSettings``, for the divergence) and:

    div_memory: periods over which the local model's divergence is averaged; >= 2.
    max_pull: the largest offset C is pulled over in one period, in d_min; > 0.
    stall: below this ratio of |u_C| to the straddlers' half velocity difference the J_hat
        normal is the team's blended one; >= 0.
    close_loop: reset the error when C passes its own start on a closed boundary.
    smooth_normal: take C's flow normal from the local model's velocity at C, fitted to the
        triple's buffered samples, rather than from C's newest sample alone.

    ``div_memory`` (about the kick meter's memory), ``max_pull`` (half the straddle) and
    ``stall`` (C's flow as slow as the velocity difference across) were set by reasoning, not
    fitted, and checked on the tuning split (``testbed compare --suite tuning --strategies
    psi-odometry --seeds 1``); ``smooth_normal`` was chosen there, with and without it (the
    noisy chain of 9 straddled 99.7% with it, 76% without).
    """

    div_memory: float = field(default=50.0, metadata={"ge": 2})
    max_pull: float = field(default=0.5, metadata={"gt": 0})
    stall: float = field(default=1.0, metadata={"ge": 0})
    close_loop: bool = True
    smooth_normal: bool = True


class LoopCloser:
    """Detects C passing its own start again on a closed boundary: its first sample (``start``,
    with its flow), then each period ``passes(x)`` is True once C, after being more than
    ``2 reach`` from the start, crosses the line through the start across the starting flow
    within ``reach`` of it; it then re-arms."""

    def __init__(self, reach: float) -> None:
        self.reach = reach
        self.start: tuple[np.ndarray, np.ndarray] | None = None
        self._away = False
        self._side = 0.0

    def passes(self, x: np.ndarray, u: np.ndarray) -> bool:
        if self.start is None:
            if not u.any():
                return False
            self.start = (x.copy(), u.copy())
            return False
        x0, u0 = self.start
        offset = x - x0
        distance = math.hypot(*offset)
        side = float(offset @ u0)
        crossed = self._away and distance < self.reach and self._side < 0.0 <= side
        self._side = side
        if distance > 2.0 * self.reach:
            self._away = True
        if crossed:
            self._away = False
        return crossed


class PsiOdometryTracker(Tracker):
    """C pulled to the level of psi it started on, its psi dead-reckoned along its path."""

    def __init__(self, settings: PsiOdometrySettings, team: TeamSettings) -> None:
        self.settings, self.team = settings, team
        self._divergence = RunningMean(settings.div_memory)
        self._loop = LoopCloser(team.d_max)
        self._last: tuple[float, np.ndarray, np.ndarray] | None = None
        self.error = 0.0
        """E = psi_C - psi_ref, C's stream function above its reference."""
        self.laps = 0
        """How often the loop was closed."""
        # after a loss, the donors' E carried along their robots' paths, by place in the
        # triple, with their newest samples, and the longest chord of the last hand-over
        self._carried: dict[int, tuple[float, tuple[float, np.ndarray, np.ndarray]]] = {}
        self._chord, self._shrinking = math.inf, False

    def update(self, view: TripleView) -> float | None:
        """Grow E by the divergence and add this period's d psi along C's path; the period
        dt, or None on C's first sample or a stale one."""
        t, x, u = view.t, view.position[1], view.flow[1]
        model = view.model(self.settings.ridge)
        if model is not None:
            self._divergence.add(float(np.trace(model.jacobian)))
        last = self._last
        if last is not None and t <= last[0]:
            return None
        self._last = (t, x.copy(), u.copy())
        if last is None:
            self._loop.passes(x, u)
            return None
        t0, x0, u0 = last
        self.error = self.error * (1.0 + self.divergence * (t - t0))
        self.error += increment(x0, u0, x, u)
        if self._carried:
            self._carry(view)
        if self.settings.close_loop and self._loop.passes(x, u):
            start, start_flow = self._loop.start
            self.error = increment(start, start_flow, x, u)
            self.laps += 1
            self._carried = {}
        return t - t0

    def take_over(self, donors: Mapping[int, Tracker], t: float, x: np.ndarray,
                  u: np.ndarray) -> bool:
        """Start from the boundary's psi, not this robot's own (docs/trackers.md "A chain that
        loses a robot"). Each donor that dead-reckons psi knows the boundary's psi relative to
        its robot (its E); this tracker carries that value along the donor robot's own path,
        now one of its straddlers (``_carry``), and takes E as the mean over the donors of the
        carried value plus the trapezoid integral across to C, as long as the longest of those
        chords shrinks: the straddlers walk from the boundary to across C, so the last value
        comes from the shortest chords, where the trapezoid rule and the flux's path dependence
        in a divergent flow err least. The divergence's running mean and the loop's start, on
        the boundary, are the first such donor's."""
        known = {place: d for place, d in donors.items()
                 if isinstance(d, PsiOdometryTracker) and d._last is not None}
        if not known or not math.isfinite(t):
            return False
        first = next(iter(known.values()))
        self._divergence = copy.deepcopy(first._divergence)
        self._loop.start = first._loop.start
        self._carried = {place: (d.error, d._last) for place, d in known.items()}
        self._last = (t, x.copy(), u.copy())
        self._hand_over(x, u)
        return True

    def _carry(self, view: TripleView) -> None:
        """Carry each donor's E along its robot's path and hand it over while the chords to C
        shrink; stop carrying when they first grow after shrinking (the straddlers have come
        across C). As C's own (``update``), but grown by the divergence over the step's drift
        time (``drift_time``) rather than its duration: the flux between the boundary and a
        point grows with the point's displacement along the flow (the area it sweeps at its
        offset), and a straddler walking across does not drift as C does."""
        for place, (error, (t0, x0, u0)) in self._carried.items():
            t, x, u = view.stamp[place], view.position[place], view.flow[place]
            if t > t0:
                along = drift_time(x0, u0, x, u)
                grow = self.divergence * (t - t0 if along is None else along)
                error = error * (1.0 + grow) + increment(x0, u0, x, u)
                self._carried[place] = (error, (float(t), x.copy(), u.copy()))
        if self._hand_over(view.position[1], view.flow[1]):
            self._shrinking = True
        elif self._shrinking:
            self._carried = {}

    def _hand_over(self, x: np.ndarray, u: np.ndarray) -> bool:
        """E from the carried values if their longest chord to C is shorter than at the last
        hand-over; whether it was."""
        chord = max(math.hypot(*(last[1] - x)) for _, last in self._carried.values())
        if chord >= self._chord:
            return False
        self._chord = chord
        self.error = float(np.mean([error + increment(last[1], last[2], x, u)
                                    for error, last in self._carried.values()]))
        return True

    @property
    def divergence(self) -> float:
        """The local model's mean divergence tr J over ``div_memory`` periods."""
        return self._divergence.value

    def _normal(self, view: TripleView) -> np.ndarray:
        """The J_hat normal: C's flow normal, or the blended one where C's flow stalls."""
        half_difference = 0.5 * math.hypot(*(view.flow[2] - view.flow[0]))
        if math.hypot(*view.flow[1]) < self.settings.stall * half_difference:
            return view.blended_normal
        model = view.model(self.settings.ridge) if self.settings.smooth_normal else None
        if model is not None:
            normal = flow_normal(model.u0, view.position[2] - view.position[0])
            if normal is not None:
                return normal
        return view.flow_normal

    def steer(self, view: TripleView) -> TrackerCommand:
        """C's command for the current E: pulled to the reference level along L-C-R."""
        x = view.position[1]
        n = self._normal(view)
        point = level_point(view.position, across(view.position, view.flow), -self.error)
        velocity = np.zeros(2)
        if point is not None:
            cap = self.settings.max_pull * self.team.d_min
            pull = min(max(float((point - x) @ n), -cap), cap)
            velocity = self.team.gain * pull * n
        return TrackerCommand(velocity, drift_centre(view, self.team.gain), n)

    def command(self, view: TripleView) -> TrackerCommand:
        self.update(view)
        return self.steer(view)


SPEC = TrackerSpec(PsiOdometrySettings, PsiOdometryTracker,
                   "C holds the stream function it started on, dead-reckoned along its path "
                   "(robots/trackers/psi_odometry.py)", MODEL_TEAM)
