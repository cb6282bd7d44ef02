"""Tracker "drifter": C drifts with the current and cancels its kicks (docs/trackers.md).

Principle. The boundary B_S is invariant: a particle on it stays on it (paper
Sec. II). The tracker C therefore does not fight the current (through-water
velocity 0, like a passive straddler in U_P), so it follows the flow exactly,
whatever its speed, also where the boundary moves (the time-dependent gyre's
manifold is a material curve). What pushes it off (environmental noise, the
drive) is measured each period by the ``KickMeter`` and steered back across
the stream: the dead-reckoned offset e from C's own starting streamline grows
with the repulsion rate lam (the fitted normal strain, ``RepulsionRate``),
e <- e (1 + lam dt) + de, and C commands v = -k e n, n its flow normal. Its
straddlers aim around p_C = x_C + u_C / k (``drift_centre``) along the blended J_hat normal.

Assumptions. C starts on the boundary (Assumption 1); the flow samples are
good enough to tell the kicks from the measurement noise (the Wiener gain of
``KickMeter`` only takes the share of each kick it can tell apart).

Where it should fail. It has no term that pulls C toward the boundary, only
back to its own streamline: whatever the meter misses (measurement noise, the
part of a kick it does not trust) grows as e^(lam t). It holds where
lam x duration is small or the noise is purely environmental, and loses the
boundary under measurement noise where the repulsion is strong, and near a
stagnation point, where C stays put while the noise accumulates.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robots.estimators.flow_fit import AffineFlow
from robots.estimators.kick_meter import KickMeter, RunningMean
from robots.team.settings import TeamSettings
from robots.team.tracker import Tracker, TrackerCommand, TrackerSpec, TripleView
from robots.trackers.restoring import MODEL_TEAM, LocalModelSettings, drift_centre

__all__ = ["DrifterSettings", "DrifterTracker", "RepulsionRate", "SPEC"]


@dataclass(frozen=True)
class DrifterSettings(LocalModelSettings):
    """The model's ``ridge`` (``LocalModelSettings``, for the repulsion rate) and the drifter's
    memories, in control periods.

    noise_memory: periods over which ``KickMeter`` averages its noise statistics; >= 2.
    rate_memory: periods over which the repulsion rate is averaged; >= 2.
    """

    noise_memory: float = field(default=50.0, metadata={"ge": 2})
    rate_memory: float = field(default=200.0, metadata={"ge": 2})


class RepulsionRate:
    """lam, the normal strain n^T J n along C's flow normal n in the triple's local
    model, averaged over the ``memory`` last periods that had a model; 0 before.

    From the model, not the straddlers' velocity difference: the straddlers are
    also apart along the flow, where the flow turns by the boundary's curvature
    (u_t kappa per unit length), which the difference would add to the rate;
    the buffer's samples, spread along C's path too, let the fit tell them
    apart. Averaged over a long memory because in C's flow-aligned frame the
    strain also carries the frame's geometric oscillation (for the boundary
    flows of P10, -d ln|grad gamma| / dt, zero on average along the boundary):
    the mean is the boundary's repulsion, a finite-time Lyapunov exponent
    along C's path.
    """

    def __init__(self, memory: float) -> None:
        self._mean = RunningMean(memory)

    def update(self, normal: np.ndarray, model: AffineFlow | None) -> float:
        """Take this period's flow ``normal`` (2,) and local ``model``; return lam."""
        if model is not None:
            self._mean.add(float(normal @ model.jacobian @ normal))
        return self._mean.value


class DrifterTracker(Tracker):
    """C drifts with the flow and steers its measured kicks back across the stream."""

    def __init__(self, settings: DrifterSettings, team: TeamSettings) -> None:
        self.settings, self.team = settings, team
        self._meter = KickMeter(settings.noise_memory)
        self._rate = RepulsionRate(settings.rate_memory)
        self.offset = 0.0
        """C's dead-reckoned offset from its starting streamline, along its flow normal."""
        self.rate = 0.0
        """The repulsion rate lam of the last period (``RepulsionRate``)."""

    def command(self, view: TripleView) -> TrackerCommand:
        x, u, n = view.position[1], view.flow[1], view.flow_normal
        self.rate = self._rate.update(n, view.model(self.settings.ridge))
        step = self._meter.update(view.t, x, u, n, view.commanded)
        if step is not None:
            self.offset = self.offset * (1.0 + self.rate * step.dt) + step.increment
        velocity = -self.team.gain * self.offset * n
        return TrackerCommand(velocity, drift_centre(view, self.team.gain), view.blended_normal)


SPEC = TrackerSpec(DrifterSettings, DrifterTracker,
                   "C drifts with the current and steers its measured kicks back "
                   "(robots/trackers/drifter.py)", MODEL_TEAM)
