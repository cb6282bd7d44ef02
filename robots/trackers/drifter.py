"""Strategy "drifter": the tracker drifts with the current and cancels its kicks (issue 6).

Principle. The boundary B_S is invariant: a particle on it stays on it (paper
Sec. II). The tracker C therefore does not fight the current (through-water
velocity 0, like a passive straddler in U_P), so it follows the flow exactly,
whatever its speed, also where the boundary moves (the time-dependent gyre's
manifold is a material curve). What pushes it off (environmental noise, the
drive) is measured each period by the ``KickMeter`` and steered back across
the stream: the dead-reckoned offset e from C's own starting streamline grows
with the repulsion rate lam (the fitted normal strain, ``RepulsionRate``),
e <- e (1 + lam dt) + de, and C commands v = -k e n, n its flow normal. The
straddlers are the team's (``StraddleTeam``), around p_C = x_C + u_C / k
(``drift_centre``).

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

from dataclasses import dataclass

from robots.estimators.kick_meter import KickMeter, RunningMean
from robots.straddle_team import (
    C,
    StraddleTeam,
    TeamParams,
    TeamView,
    Tracker,
    TrackerCommand,
    drift_centre,
)

__all__ = ["DrifterParams", "DrifterTracker", "RepulsionRate", "build_drifter"]


@dataclass(frozen=True)
class DrifterParams(TeamParams):
    """``TeamParams`` plus the drifter's memories (in control periods).

    noise_memory: periods over which ``KickMeter`` averages its noise
        statistics; >= 2.
    rate_memory: periods over which the repulsion rate is averaged; >= 2.
    """

    noise_memory: float = 50.0
    rate_memory: float = 200.0

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("noise_memory", "rate_memory"):
            self._number(name, 2, strict=False)


class RepulsionRate:
    """lam, the normal strain n^T J n along C's flow normal n in the team's local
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

    def update(self, view: TeamView) -> float:
        if view.model is not None:
            n = view.flow_normal
            self._mean.add(float(n @ view.model.jacobian @ n))
        return self._mean.value


class DrifterTracker(Tracker):
    """C drifts with the flow and steers its measured kicks back across the stream."""

    def __init__(self, params: DrifterParams) -> None:
        self.params = params
        self._meter = KickMeter(params.noise_memory)
        self._rate = RepulsionRate(params.rate_memory)
        self.offset = 0.0
        """C's dead-reckoned offset from its starting streamline, along its flow normal."""
        self.rate = 0.0
        """The repulsion rate lam of the last period (``RepulsionRate``)."""

    def command(self, view: TeamView) -> TrackerCommand:
        x, u, n = view.position[C], view.flow[C], view.flow_normal
        self.rate = self._rate.update(view)
        step = self._meter.update(view.t, x, u, n, view.commanded)
        if step is not None:
            self.offset = self.offset * (1.0 + self.rate * step.dt) + step.increment
        velocity = -self.params.gain * self.offset * n
        return TrackerCommand(velocity, drift_centre(view, self.params.gain))


def build_drifter(params: DrifterParams) -> StraddleTeam:
    """The "drifter" team."""
    return StraddleTeam(params, DrifterTracker(params))
