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

All positions and flows are used as sampled, with their stamps: a robot whose last message is
old is steered from where it was when it sent it. The trackers' spacing along the boundary is
set by the start formation and is not regulated: each tracker follows its own rule. With N = 3
and the paper tracker this is the paper's strategy, command for command.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from robots.estimators.history import SampleHistory
from robots.estimators.lowpass import LowPass
from robots.team.contract import Mode, TeamCommand, TeamObservation, TeamStrategy
from robots.team.formation import Formation, chain
from robots.team.goto import goto_velocity, saturate
from robots.team.settings import TeamSettings
from robots.team.straddler import SWITCHING, outrun
from robots.team.tracker import Tracker, TripleSamples, TripleView

__all__ = ["StraddleChain"]

_ACTIVE, _PASSIVE = int(Mode.ACTIVE), int(Mode.PASSIVE)


class StraddleChain(TeamStrategy):
    """The chain of ``settings.robots`` robots, one ``Tracker`` per tracker robot made by
    ``build(tracker_settings, settings)``."""

    def __init__(self, settings: TeamSettings, tracker_settings: Any,
                 build: Callable[[Any, TeamSettings], Tracker]) -> None:
        self._settings = settings
        self._tracker_settings = tracker_settings
        self._formation = f = chain(settings.robots)
        self.tracker_for: dict[int, Tracker] = {c: build(tracker_settings, settings)
                                                for c in f.trackers}
        """Each tracker robot's ``Tracker``, by robot index."""
        self._switch = SWITCHING[settings.switching]
        self._samples = SampleHistory(f.size, settings.history, settings.history_period)
        self._parts = [TripleSamples(self._samples, triple) for triple in f.triples]
        self._filter = LowPass(settings.filter_tau)
        self._active = [False] * len(f.straddlers)
        self._modes = np.full(f.size, Mode.TRACKER, dtype=np.int8)
        self._ends = np.array([[-settings.d_min], [settings.d_min]])
        self._targets = np.full((f.size, 2), np.nan)
        # per tracker, as (x, y) floats: its last command as a velocity, and the displacement
        # commanded since its last sample (what the view's ``commanded`` reports)
        self._held = [(0.0, 0.0)] * len(f.trackers)
        self._commanded = [(0.0, 0.0)] * len(f.trackers)
        self._last_t: float | None = None
        # per straddler, the (triple, end) pairs of the J_hat ends it is given (P4)
        self._given = [[(j, 0 if triple[0] == i else 1) for j, triple in enumerate(f.triples)
                        if i in (triple[0], triple[2])] for i in f.straddlers]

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
        s, f = self._settings, self._formation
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
        samples = self._samples
        fresh = samples.receive(obs.position, obs.flow, obs.stamp)
        x, u = samples.position[0], samples.flow[0]

        targets = np.empty((n, 2))
        ends, moves = [], []
        for j, c in enumerate(f.trackers):
            view = TripleView(self._parts[j], np.array(self._commanded[j]))
            if fresh[c]:
                self._commanded[j] = (0.0, 0.0)
            command = self.tracker_for[c].command(view)
            targets[c] = command.centre
            ends.append(command.centre + self._ends * command.normal)  # p_C -/+ d_min n (P4)
            moves.append(command.velocity)
        for i, given in zip(f.straddlers, self._given, strict=True):
            if len(given) == 1:
                (j, end), = given
                targets[i] = ends[j][end]
            else:
                (j, end), (k, other) = given
                targets[i] = 0.5 * (ends[j][end] + ends[k][other])

        velocity = goto_velocity(targets, x, u, s.gain)
        for c, move in zip(f.trackers, moves, strict=True):
            velocity[c] = move
        mode = self._modes.copy()
        here, there = x.tolist(), targets.tolist()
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
        self._filter.update(samples.stamp[0, e], x[e])
        self._targets = targets
        return TeamCommand(speed=speed, heading=heading, mode=mode, saturated=saturated)
