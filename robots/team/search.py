"""Finding a boundary without knowing where it is: the paper's open problem of an initial
formation (docs/trackers.md "A search start").

A team of three starts anywhere in its tank, away from any boundary, and knows only what it
measures and the tank's walls (``bounds``, as a real team knows its tank). A repelling
boundary separates water that goes to different places: on either side of it the flow's
component across it points away from it. So along a line crossing it, the normal flow
``u . d`` changes sign from negative to positive in the direction d of the line (a cell wall of
a cellular flow does the same where it repels). The team:

- sweeps in legs (``LEG``): C moves at ``SWEEP`` times the top speed along a box axis d, L and R
  at -/+ d_min d; the first axis is the one across the flow where it starts. At a wall the leg
  turns to a lateral leg of a ``LANE`` share of the tank along the other axis, then comes back
  along -d (a lawn-mower track); a lateral leg that meets a wall turns the lanes round, and one
  that meets both walls swaps the axes. No command takes a robot within ``MARGIN`` d_min of a
  wall. A leg takes a candidate where the normal flow rises through zero from L to R, or along
  C's own path, unless it lies within ``TABOO`` d_min of a candidate that failed;
- centres (``CENTRE``): the line turns to the straddlers' velocity difference n (u_R - u_L, the
  flow's stretching direction, across a repelling boundary) and C goes to the gradient-normal
  zero on it (``normal_flow_zero``), L and R at d_min on either side, until C is within
  ``SETTLE`` d_min of it; it fails when the sign change is gone for ``LOST`` / gain or C has
  not settled within ``CENTRE_TIME`` / gain;
- verifies (``VERIFY``): for ``VERIFY_TIME`` / gain the team holds the line on the zero, and
  the straddle passes if in at least ``PASS`` of the periods the straddlers' measured flows
  point to different sides away from C (u_L . n < 0 < u_R . n: their separation grows), the
  line lies along n (cosine >= ``ALIGNED``) and n turned by less than ``STEADY`` rad;
- hands over: from then on the team is a fresh chain around the tracker (``StraddleChain``),
  started on the straddle it verified, as Assumption 1 asks. A candidate that fails returns
  the team to its leg, the candidate taboo.

If no straddle has passed after ``give_up`` time units the team stops and holds (``found_at``
stays None) and ``reason`` says why: no sign change met, or how many candidates failed and
how. ``found_at`` is the time of the hand-over, which the run records
(``testbed.run.search_outcome``).

Assumptions. A repelling boundary crossed by the legs, with the flow's strain across it, not its
rotation, setting the velocity difference across the line; a weak repulsion under a strong
shear biases the zero the team centres on (docs/trackers.md "normal").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from robots.estimators.normal_flow import normal_flow_zero
from robots.team.contract import Mode, TeamCommand, TeamObservation, TeamStrategy
from robots.team.goto import goto_velocity, saturate
from robots.team.settings import TeamSettings

__all__ = ["SearchingTeam", "SWEEP", "SWEEP_TIME", "LEG_SPEED", "LANE", "FOLLOWS", "MARGIN",
           "OUTFLOW", "TABOO", "ALIGNED", "SETTLE", "LOST", "CENTRE_TIME", "VERIFY_TIME", "PASS",
           "STEADY"]

SWEEP = 0.5
"""The sweep's speed, as a fraction of the top speed."""

SWEEP_TIME = 0.5
"""The share of the time to give up after which a sweep that has not met a wall turns to legs."""

LEG_SPEED = 0.8
"""A leg's ground speed, as a fraction of the top speed."""

LANE = 0.4
"""A lateral leg's length, as a share of the tank along it."""

MARGIN = 1.0
"""The least distance of a straddler's target from a wall, in d_min (C keeps one more)."""

FOLLOWS = 2
"""How many converging lines the legs follow: along the stable manifold of a saddle the flow
goes to the saddle, where the manifold repels (a cellular flow's wall, a gyre's)."""

OUTFLOW = 0.7
"""Within 3 MARGIN d_min of C's limit, a flow toward the wall faster than this share of the top
speed counts as the wall for a leg: the team could not hold against it there."""

TABOO = 2.0
"""The distance from a failed candidate, in d_min, within which a leg takes no new one."""

ALIGNED = 0.95
"""The cosine between the line L-R and the velocity difference above which the sign change
counts: where the flow's rotation dominates its strain (a cell's centre) the difference stays
across the line, and the line never settles along it."""

SETTLE = 0.05
"""How close to the zero (in d_min) C must be before the team verifies."""

LOST = 3.0
"""How long (times 1 / gain) the sign change may be gone while centring before the candidate
fails."""

CENTRE_TIME = 10.0
"""How long (times 1 / gain) C may take to settle on the zero before the candidate fails."""

VERIFY_TIME = 3.0
"""How long (times 1 / gain) the team checks a straddle before it hands over."""

PASS = 0.9
"""The share of the verifying periods that must pass."""

STEADY = 0.35
"""The most the normal n may turn while verifying, in radians."""

_SWEEP, _LEG, _CENTRE, _VERIFY = "sweep", "leg", "centre", "verify"


def _axis_across(flow: np.ndarray) -> np.ndarray:
    """The box axis closest to the normal of the flow ``flow`` (2,), a leg along it crossing the
    streamlines (a boundary is one of them), against the flow along it: where the water comes
    from, as the sweep goes."""
    k = 0 if abs(flow[0]) <= abs(flow[1]) else 1
    axis = np.zeros(2)
    axis[k] = -1.0 if flow[k] > 0.0 else 1.0
    return axis


class SearchingTeam(TeamStrategy):
    """Search, centre, verify, then the chain that ``make_chain()`` builds (module docstring);
    ``bounds`` (xmin, xmax, ymin, ymax): the tank's walls."""

    def __init__(self, make_chain: Callable[[], TeamStrategy], give_up: float,
                 bounds: tuple[float, float, float, float]) -> None:
        self._chain = make_chain()
        if self._chain.size != 3:
            raise ValueError(f"a search start needs a team of 3 (got {self._chain.size})")
        self._give_up = give_up
        d = self.settings.d_min
        margin = (MARGIN + 1.0) * d  # C's, so that L and R keep MARGIN d_min
        self._low = np.array([bounds[0] + margin, bounds[2] + margin])
        self._high = np.array([bounds[1] - margin, bounds[3] - margin])
        self._size = np.maximum(self._high - self._low, 0.0)
        self._start: float | None = None
        self._last = 0.0
        self._estimate = np.zeros(2)
        self._phase = _SWEEP
        self._axis: np.ndarray | None = None  # the main legs' axis, signed
        self._lateral_sign = 1.0
        self._lateral: np.ndarray | None = None  # the lateral leg's direction, while on one
        self._lateral_from = np.zeros(2)
        self._turned_round = 0
        self._follow: np.ndarray | None = None  # the line's direction while following a line
        self._follows = 0
        self._previous: tuple[float, float] | None = None  # C's (position along d, u . d)
        self._since = 0.0
        self._missing = 0.0
        self._passed = 0
        self._periods = 0
        self._first_normal: np.ndarray | None = None
        self._normal: np.ndarray | None = None
        self._taboo: list[np.ndarray] = []
        self._failures: dict[str, int] = {}
        self.found_at: float | None = None
        """The time the team handed over to the tracker, None while searching."""
        self.gave_up = False
        """True once the search stopped without a straddle."""
        self.candidates = 0
        """The sign changes the team took as candidates."""

    @property
    def settings(self) -> TeamSettings:
        return self._chain.settings

    @property
    def tracker_settings(self) -> Any:
        return self._chain.tracker_settings

    @property
    def estimate(self) -> np.ndarray:
        return self._chain.estimate if self.found_at is not None else self._estimate

    @property
    def reason(self) -> str:
        """Why the team has not handed over (yet): the candidates that failed, by how."""
        if not self.candidates:
            return "no sign change of the normal flow met"
        how = ", ".join(f"{n} {what}" for what, n in sorted(self._failures.items()))
        return f"{self.candidates} candidates, none verified ({how or 'one still checked'})"

    def step(self, obs: TeamObservation) -> TeamCommand:
        if self.found_at is not None:
            return self._chain.step(obs)
        if self._start is None:
            self._start = self._last = obs.t
        dt, self._last = obs.t - self._last, obs.t
        self._estimate = obs.position[1].copy()
        if self.gave_up or obs.t - self._start > self._give_up:
            self.gave_up = True
            return self._command(-obs.flow, Mode.HOLD)
        if self._phase in (_CENTRE, _VERIFY):
            targets = self._centring(obs, dt)
            if targets is not None:
                return self._go(targets, obs)
            if self.found_at is not None:
                return self._chain.step(obs)
        if self._phase == _SWEEP:
            targets = self._sweep(obs)
            if targets is not None:
                return self._go(targets, obs)
        return self._go(self._leg(obs), obs)

    # --- the sweep --------------------------------------------------------------------------

    def _sweep(self, obs: TeamObservation) -> np.ndarray | None:
        """Targets of the line on its sweep against the normal flow; None once it has met a
        wall or run out of time (the legs take over). A sign change starts ``CENTRE``."""
        s = self.settings
        x = obs.position
        n = self._normal = self._line_normal(obs)
        pushing = obs.flow @ n
        line = x[2] - x[0]
        aligned = abs(float(line @ n)) >= ALIGNED * math.hypot(*line)
        if aligned and pushing[0] < 0.0 < pushing[2] and not self._tabooed(x[1]):
            self._begin_candidate(n)
            return self._line(x[1], n)
        way = -1.0 if pushing.mean() > 0.0 else 1.0
        centre = x[1] + way * SWEEP * s.top_speed / s.gain * n
        if not self._inside(centre) or obs.t - self._start > SWEEP_TIME * self._give_up:
            self._phase = _LEG
            return None
        return self._line(centre, n)

    def _line_normal(self, obs: TeamObservation) -> np.ndarray:
        """The direction of the straddlers' velocity difference u_R - u_L, turned to point from
        L to R: each period the line turns to it, so it settles along the flow's stretching
        direction, across the boundaries that repel (the last one where the difference
        vanishes)."""
        across = obs.position[2] - obs.position[0]
        difference = obs.flow[2] - obs.flow[0]
        size = math.hypot(*difference)
        if size > 0.0:
            n = difference / size
        elif self._normal is not None:
            n = self._normal
        else:
            n = across / max(math.hypot(*across), 1e-12)
        return -n if n @ across < 0.0 else n

    def _begin_candidate(self, n: np.ndarray) -> None:
        self.candidates += 1
        self._phase, self._since, self._missing = _CENTRE, 0.0, 0.0
        self._normal = n

    # --- the legs -------------------------------------------------------------------------

    def _direction(self) -> np.ndarray:
        return self._lateral if self._lateral is not None else self._axis

    def _leg(self, obs: TeamObservation) -> np.ndarray:
        """Targets of the line on its leg; a sign change found on the way starts ``CENTRE``, a
        converging one a leg that follows that line the way its flow goes."""
        s = self.settings
        x = obs.position
        if self._axis is None:
            self._axis = _axis_across(obs.flow[1])
        d = self._direction()
        across = self._follow if self._follow is not None else d
        along = x @ across
        normal_flow = obs.flow @ across
        first, last = int(np.argmin(along)), int(np.argmax(along))
        here = (float(along[1]), float(normal_flow[1]))
        crossed = self._previous is not None and normal_flow[1] * self._previous[1] < 0.0 \
            and (here[1] - self._previous[1]) * (here[0] - self._previous[0]) > 0.0
        self._previous = here
        if (normal_flow[first] < 0.0 < normal_flow[last] or crossed) and not self._tabooed(x[1]):
            self._begin_candidate(across)
            return self._line(x[1], across)
        step = LEG_SPEED * s.top_speed / s.gain
        if self._follow is None and normal_flow[first] > 0.0 > normal_flow[last] \
                and self._follows < FOLLOWS:
            self._follows += 1
            e = np.array([-across[1], across[0]])
            self._follow, self._lateral = across, e if obs.flow[1] @ e >= 0.0 else -e
            self._lateral_from, self._previous = x[1].copy(), None
        d = self._direction()
        centre = x[1] + step * d
        if self._follow is not None:
            slope = (normal_flow[last] - normal_flow[first]) / max(along[last] - along[first],
                                                                   1e-12)
            if slope < 0.0:  # keep C on the converging line
                shift = -normal_flow[1] / slope
                centre = centre + min(max(shift, -s.d_min), s.d_min) * across
            if not self._open(centre, obs):
                self._axis, self._follow, self._lateral, self._previous = across, None, None, None
        elif self._lateral is not None:
            if np.abs((x[1] - self._lateral_from) @ d) >= LANE * (self._size @ np.abs(d)) \
                    or not self._open(centre, obs):
                self._lateral = None
                self._axis = -self._axis
                self._previous = None
        elif not self._open(centre, obs):
            self._turn(x[1], step)
        if self._follow is not None:
            return self._line(self._clip(centre), self._follow)
        return self._line(self._clip(x[1] + step * self._direction()), self._direction())

    def _turn(self, at: np.ndarray, step: float) -> None:
        """At the end of a main leg: the lateral leg along the other axis, the lanes turned
        round at a wall and the axes swapped when both walls are met."""
        across = np.array([-self._axis[1], self._axis[0]])
        across = across * np.sign(across.sum())
        self._previous = None
        lateral = self._lateral_sign * across
        if self._inside(at + step * lateral):
            self._lateral, self._lateral_from = lateral, at.copy()
            return
        self._lateral_sign = -self._lateral_sign
        self._turned_round += 1
        if self._turned_round % 2 == 0:  # both walls met: the tank is covered along this axis
            self._axis = across
        else:
            self._lateral, self._lateral_from = -lateral, at.copy()

    def _inside(self, point: np.ndarray) -> bool:
        return bool(np.all(point >= self._low) and np.all(point <= self._high))

    def _open(self, point: np.ndarray, obs: TeamObservation) -> bool:
        """``point`` inside (``_inside``) and C not within 3 MARGIN d_min of its limit in a flow
        that pushes it there faster than ``OUTFLOW`` times the top speed."""
        if not self._inside(point):
            return False
        s = self.settings
        near, fast = 3.0 * MARGIN * s.d_min, OUTFLOW * s.top_speed
        x, u = obs.position[1], obs.flow[1]
        out = ((x < self._low + near) & (u < -fast)) | ((x > self._high - near) & (u > fast))
        return not bool(out.any())

    def _clip(self, point: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(point, self._low), self._high)

    def _tabooed(self, point: np.ndarray) -> bool:
        reach = TABOO * self.settings.d_min
        return any(math.hypot(*(point - p)) < reach for p in self._taboo)

    def _line(self, centre: np.ndarray, n: np.ndarray) -> np.ndarray:
        d = self.settings.d_min
        return np.array([centre - d * n, centre, centre + d * n])

    # --- centring and verifying -----------------------------------------------------------

    def _centring(self, obs: TeamObservation, dt: float) -> np.ndarray | None:
        """Targets while centring or verifying; None when the candidate failed (back to the
        leg) or passed (``found_at`` set)."""
        s = self.settings
        x = obs.position
        across = x[2] - x[0]
        difference = obs.flow[2] - obs.flow[0]
        size = math.hypot(*difference)
        n = difference / size if size > 0.0 else self._normal
        n = -n if n @ across < 0.0 else n
        self._normal = n
        self._since += dt
        pushing = obs.flow @ n
        aligned = abs(float(across @ n)) >= ALIGNED * math.hypot(*across)
        straddles = aligned and pushing[0] < 0.0 < pushing[2]
        zero = normal_flow_zero(x, obs.flow, x[1]) if straddles else None
        if self._phase == _CENTRE:
            self._missing = 0.0 if straddles else self._missing + dt
            if self._missing > LOST / s.gain:
                return self._fail("lost their sign change", x[1])
            if self._since > CENTRE_TIME / s.gain:
                return self._fail("did not settle", x[1])
            if zero is not None and zero.inside and abs(zero.offset) < SETTLE * s.d_min:
                self._phase, self._since = _VERIFY, 0.0
                self._passed = self._periods = 0
                self._first_normal = n
        else:
            self._periods += 1
            turned = math.acos(min(1.0, abs(float(n @ self._first_normal))))
            self._passed += bool(straddles and turned < STEADY)
            if self._since >= VERIFY_TIME / s.gain:
                if self._passed >= PASS * self._periods:
                    self.found_at = obs.t
                    return None
                return self._fail("failed the check", x[1])
        centre = zero.point if zero is not None else x[1]
        return self._line(self._clip(centre), n)

    def _fail(self, how: str, at: np.ndarray) -> None:
        self._failures[how] = self._failures.get(how, 0) + 1
        self._taboo.append(at.copy())
        self._phase = _LEG  # a sweep that met a boundary it could not verify goes on in legs
        self._previous = None
        return None

    def _go(self, targets: np.ndarray, obs: TeamObservation) -> TeamCommand:
        velocity = goto_velocity(targets, obs.position, obs.flow, self.settings.gain)
        return self._command(velocity, Mode.ACTIVE)

    def _command(self, velocity: np.ndarray, mode: Mode) -> TeamCommand:
        speed, heading, saturated = saturate(velocity, self.settings.top_speed)
        return TeamCommand(speed, heading, np.full(3, mode, dtype=np.int8), saturated)
