"""The one straddle engine: a chain of N = 2k + 1 robots around k pluggable trackers
(docs/design.md "One formation, pluggable trackers"; the paper's Sec. III-B, eqs. 3-4, read
per docs/paper-readings.md P1-P7).

Each control period:

1. the newest samples enter the team's buffer, keyed on their stamps (P5);
2. each tracker C gets the view of its triple (left, C, right) and answers its through-water
   velocity, the J_hat midpoint p_C and the J_hat normal n (``robots.team.tracker``); its
   straddlers' targets are p_C -/+ d_min n (P4). A shared straddler goes to the mean of the two
   targets its trackers give it and measures its band from the midpoint of those trackers; an
   end straddler has one tracker, exactly as in the paper;
3. the straddlers switch between U_P and U_A (P2, with the optional return guard); every active
   straddler gets the go-to command v = k (p - x) - u, and every command is scaled down to the
   top speed (P1);
4. the middle tracker's position feeds the low-pass boundary estimate (P7).

A robot the team loses (``lose``) leaves the chain, which re-forms over the others two robots
shorter (``robots.team.formation.reformed``): every robot keeps its side, those on the shorter
side of the gap move one place towards it and change role, the one left over holds station
(mode hold). A straddler that becomes a tracker gets a fresh ``Tracker``, handed what the
trackers of its new straddlers knew (``Tracker.take_over``); one handed nothing first goes to its
J_hat centre. ``formation`` stays the chain the team started as; ``chain`` is the current one.

All positions and flows are used as sampled, with their stamps: a robot whose last message is
old is steered from where it was when it sent it. The trackers' spacing along the boundary is
set by the start formation and is not regulated: each tracker follows its own rule. With N = 3
and the paper tracker this is the paper's strategy, command for command.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from itertools import islice
from typing import Any

import numpy as np

from robots.estimators.history import SampleHistory
from robots.estimators.lowpass import LowPass
from robots.team.contract import Mode, TeamCommand, TeamObservation, TeamStrategy
from robots.team.formation import Formation, chain, chain_over, reformed
from robots.team.goto import goto_velocity, saturate
from robots.team.settings import TeamSettings
from robots.team.straddler import SWITCHING, outrun
from robots.team.tracker import (
    Tracker,
    TrackerCommand,
    TripleView,
    command_trackers,
    triple_samples,
)

__all__ = ["StraddleChain"]

_ACTIVE, _PASSIVE, _HOLD = int(Mode.ACTIVE), int(Mode.PASSIVE), int(Mode.HOLD)


class StraddleChain(TeamStrategy):
    """The chain of ``settings.robots`` robots, one ``Tracker`` per tracker robot made by
    ``build(tracker_settings, settings)``."""

    def __init__(self, settings: TeamSettings, tracker_settings: Any,
                 build: Callable[[Any, TeamSettings], Tracker]) -> None:
        self._settings = settings
        self._tracker_settings = tracker_settings
        self._build = build
        self._formation = f = chain(settings.robots)
        self.tracker_for: dict[int, Tracker] = {c: build(tracker_settings, settings)
                                                for c in f.trackers}
        """Each tracker robot's ``Tracker``, by robot index."""
        self._switch = SWITCHING[settings.switching]
        self._samples = SampleHistory(f.size, settings.history, settings.history_period)
        self._filter = LowPass(settings.filter_tau)
        self._targets = np.full((f.size, 2), np.nan)
        self._last_t: float | None = None
        self._members, self._flipped = tuple(range(f.size)), False
        self._normals: list[np.ndarray] = []
        # after a loss: the triples (by tracker) whose J_hat normal is turned by the team's
        # handedness, and the new trackers still going to their J_hat centre
        self._handed, self._turned, self._arriving = 0.0, set(), set()
        self._form(f, {i: False for i in f.straddlers}, {})

    def _form(self, f: Formation, active: dict[int, bool],
              held: dict[int, tuple[tuple[float, float], tuple[float, float]]]) -> None:
        """Take ``f`` as the current chain; ``active`` the straddlers' switching state and
        ``held`` the trackers' (held velocity, commanded displacement), by robot, where a robot
        keeps its role."""
        self._chain = f
        # one view per tracker, renewed each period (``TripleView.renew``)
        self._views = [TripleView(triple_samples(self._samples, triple), np.zeros(2))
                       for triple in f.triples]
        self._active = [active.get(i, True) for i in f.straddlers]
        self._modes = np.full(f.size, Mode.TRACKER, dtype=np.int8)
        self._out = [i for i, role in enumerate(f.roles) if role == "-"]
        self._modes[self._out] = _HOLD
        # per tracker, as (x, y) floats: its last command as a velocity, and the displacement
        # commanded since its last sample (what the view's ``commanded`` reports)
        zero = ((0.0, 0.0), (0.0, 0.0))
        self._held = [held.get(c, zero)[0] for c in f.trackers]
        self._commanded = [held.get(c, zero)[1] for c in f.trackers]
        # per straddler, the (triple, end) pairs of the J_hat ends it is given (P4)
        self._given = [[(j, 0 if triple[0] == i else 1) for j, triple in enumerate(f.triples)
                        if i in (triple[0], triple[2])] for i in f.straddlers]

    def lose(self, robot: int) -> bool:
        """Re-form the chain without ``robot`` (module docstring); False, and no change, when
        ``robot`` is not in the chain or fewer than three robots would remain."""
        found = reformed(self._members, self._flipped, robot)
        if found is None:
            return False
        self._members, self._flipped, _ = found
        old = self._chain
        f = chain_over(self._members, old.size, self._flipped)
        kept = [(j, c) for j, c in enumerate(old.trackers) if old.triples[j] in f.triples]
        if kept and self._normals:  # the side R keeps of the flow, from a triple that stays
            j, c = kept[0]
            u, n = self._samples.flow[0, c], self._normals[j]
            self._handed = math.copysign(1.0, u[1] * n[0] - u[0] * n[1])
        changed = {i for i in self._members if (old.roles[i] == "C") != (f.roles[i] == "C")}
        self._turned = {t[1] for t in f.triples if changed & set(t)}
        active = {i: a for i, a in zip(old.straddlers, self._active, strict=True)
                  if i in f.straddlers}
        held = {c: (h, m) for c, h, m in zip(old.trackers, self._held, self._commanded,
                                             strict=True) if c in f.trackers}
        samples, self._arriving = self._samples, set()
        for triple in f.triples:
            c = triple[1]
            if c not in old.trackers:  # a straddler that became a tracker: a fresh one, handed
                fresh = self._build(self._tracker_settings, self._settings)  # what they knew
                donors = {place: self.tracker_for[i] for place, i in enumerate(triple)
                          if i in old.trackers}
                if not fresh.take_over(donors, float(samples.stamp[0, c]),
                                       samples.position[0, c].copy(), samples.flow[0, c].copy()):
                    self._arriving.add(c)
                self.tracker_for[c] = fresh
        for c in [c for c in self.tracker_for if c not in f.trackers]:
            del self.tracker_for[c]
        self._form(f, active, held)
        return True

    @property
    def settings(self) -> TeamSettings:
        return self._settings

    @property
    def formation(self) -> Formation:
        return self._formation

    @property
    def tracker_settings(self) -> Any:
        return self._tracker_settings

    @property
    def chain(self) -> Formation:
        """The current chain: ``formation`` until a robot is lost, then the re-formed one."""
        return self._chain

    @property
    def samples(self) -> SampleHistory:
        """The team's sample buffer (read only)."""
        return self._samples

    @property
    def targets(self) -> np.ndarray:
        """(N, 2) the last period's targets of every robot (p_C of each tracker, the J_hat
        ends given to each straddler)."""
        return self._targets.copy()

    @property
    def estimate(self) -> np.ndarray:
        """(2,) the low-pass filtered position of the middle tracker (P7)."""
        return self._filter.value

    def step(self, obs: TeamObservation) -> TeamCommand:
        """Commands for the next control period (module docstring)."""
        return self.step_all([self], [obs])[0]

    @classmethod
    def step_all(cls, teams: Sequence[StraddleChain], observations: Sequence[TeamObservation]
                 ) -> list[TeamCommand]:
        """``step`` of each chain, the trackers of all of them commanded together
        (``command_trackers``: those of one class and batch key as one array computation,
        docs/trackers.md "Batches"); each chain's command is bit for bit its own ``step``."""
        views = [team._take_in(obs) for team, obs in zip(teams, observations, strict=True)]
        trackers = [team.tracker_for[c] for team in teams for c in team._chain.trackers]
        commands = iter(command_trackers(trackers, [view for own in views for view in own]))
        return [team._finish(list(islice(commands, len(own))))
                for team, own in zip(teams, views, strict=True)]

    def _take_in(self, obs: TeamObservation) -> list[TripleView]:
        """Steps 1 and 2 up to the trackers: the samples taken in, each tracker's view renewed."""
        f = self._chain
        n = f.size
        shapes = (obs.position.shape, obs.flow.shape, obs.stamp.shape)
        if shapes != ((n, 2), (n, 2), (n,)):
            raise ValueError(f"a chain of {n} needs position, flow and stamp of shapes "
                             f"({n}, 2), ({n}, 2), ({n},) (got {shapes})")
        if self._last_t is not None:
            dt = obs.t - self._last_t
            self._commanded = [(cx + hx * dt, cy + hy * dt) for (cx, cy), (hx, hy)
                               in zip(self._commanded, self._held, strict=True)]
        self._last_t = obs.t
        fresh = self._samples.receive(obs.position, obs.flow, obs.stamp)
        for j, (c, view) in enumerate(zip(f.trackers, self._views, strict=True)):
            view.renew(np.array(self._commanded[j]))
            if fresh[c]:
                self._commanded[j] = (0.0, 0.0)
        return self._views

    def _finish(self, commands: list[TrackerCommand]) -> TeamCommand:
        """Steps 2 to 4 from the trackers' ``commands`` on this period's views."""
        s, f = self._settings, self._chain
        samples = self._samples
        x, u = samples.position[0], samples.flow[0]
        here = x.tolist()

        # every robot's target as (x, y) floats, the same sums as on (2,) arrays
        there: list[tuple[float, float] | list[float]] = list(here)
        low, high = -s.d_min, s.d_min
        ends, moves, normals = [], [], []
        for c, command in zip(f.trackers, commands, strict=True):
            normal, move = command.normal, command.velocity
            if c in self._turned and self._handed:
                # a triple re-formed after a loss: its straddlers are not yet across, so n is
                # turned to the side R keeps of C's flow, as in the chain before the loss
                uc = u[c]
                if self._handed * (uc[1] * normal[0] - uc[0] * normal[1]) < 0:
                    normal = -normal
            if c in self._arriving:  # a new tracker first goes to its J_hat centre
                if math.hypot(*(command.centre - x[c])) < 0.1 * s.d_min:
                    self._arriving.discard(c)
                else:
                    move = s.gain * (command.centre - x[c])
            (cx, cy), (nx, ny) = command.centre.tolist(), normal.tolist()
            there[c] = (cx, cy)
            normals.append(normal)
            # p_C -/+ d_min n (P4)
            ends.append(((cx + low * nx, cy + low * ny), (cx + high * nx, cy + high * ny)))
            moves.append(move)
        for i, given in zip(f.straddlers, self._given, strict=True):
            if len(given) == 1:
                (j, end), = given
                there[i] = ends[j][end]
            else:
                (j, end), (k, other) = given
                (ax, ay), (bx, by) = ends[j][end], ends[k][other]
                there[i] = (0.5 * (ax + bx), 0.5 * (ay + by))
        # a robot out of the chain keeps its own position as target: it holds station
        targets = np.array(there)

        velocity = goto_velocity(targets, x, u, s.gain)
        for c, move in zip(f.trackers, moves, strict=True):
            velocity[c] = move
        mode = self._modes.copy()
        for k, (i, served) in enumerate(zip(f.straddlers, f.served, strict=True)):
            if len(served) == 1:
                xc, yc = here[served[0]]
            else:  # the midpoint of its two trackers
                (xa, ya), (xb, yb) = here[served[0]], here[served[1]]
                xc, yc = 0.5 * (xa + xb), 0.5 * (ya + yb)
            (xi, yi), (pi, qi) = here[i], there[i]
            to_tracker, to_target = math.hypot(xi - xc, yi - yc), math.hypot(pi - xi, qi - yi)
            active = self._switch(self._active[k], to_tracker, to_target, s.d_min, s.d_max,
                                  s.arrive_tol)
            self._active[k] = active = active or outrun(velocity[i], s.return_margin,
                                                        s.top_speed)
            if not active:
                velocity[i] = 0.0
            mode[i] = _ACTIVE if active else _PASSIVE
        speed, heading, saturated = saturate(velocity, s.top_speed)

        v, theta = speed.tolist(), heading.tolist()
        self._held = [(v[c] * math.cos(theta[c]), v[c] * math.sin(theta[c])) for c in f.trackers]
        e = f.estimator
        self._filter.update(float(samples.stamp[0, e]), x[e])
        self._targets = targets
        self._normals = normals
        return TeamCommand(speed=speed, heading=heading, mode=mode, saturated=saturated)
