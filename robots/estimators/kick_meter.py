"""How far the tracker was pushed across its own streamline, measured onboard
(docs/trackers.md "The kick meter").

A tracker that drifts with the current (through-water velocity V = 0) is a
particle: on an invariant boundary it stays on it (paper Sec. II). What moves
it off are kicks (environmental noise, drive errors) and its own commands.
Over one control period the kick is what the localizer saw C move, less what
it commanded, less the current it drifted with:

    r = (x_1 - x_0) - V dt - (u_0 + u_1) dt / 2,

the last term the trapezoid rule on C's own two flow samples (exact to O(dt^3),
no model). Its component across C's flow is the push across the streamline.
Measurement noise n of the flow samples enters r as -(n_0 + n_1) dt / 2, so r
measures the kick only as well as the flow is measured. The two are told apart
by their statistics: kicks are white, the measurement term is correlated
between consecutive periods (they share a sample), so

    Var(r) = Q + s^2 / 2,   Cov(r_k, r_k+1) = s^2 / 4,

with Q the kick variance and s^2 = Var(n dt). The offset estimate takes the
fraction K = Q / (Q + s^2) of each measured kick (the Wiener gain for the
accumulated offset, whose measurement error adds up to s^2 per period), and
the part it cannot know adds Q s^2 / (Q + s^2) of variance per period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["KickStep", "KickMeter", "RunningMean"]


@dataclass(frozen=True)
class KickStep:
    """One period's change of C's offset across its streamline.

    ``increment``: the commanded cross-stream displacement plus K times the
    measured kick; ``variance``: the variance this leaves unknown; ``dt``: the
    period; ``gain``: K; ``kick_variance``: Q, ``flow_variance``: the per-sample
    variance of one measured flow component (s^2 / dt^2).
    """

    increment: float
    variance: float
    dt: float
    gain: float
    kick_variance: float
    flow_variance: float


class RunningMean:
    """Exponentially weighted mean of a stream over about ``memory`` values (> 1),
    normalized by the weight so far, so that it is unbiased from the first value on; a value
    may carry its own ``weight`` (a period's duration, for a time-weighted mean)."""

    def __init__(self, memory: float) -> None:
        if not memory > 1:
            raise ValueError(f"RunningMean memory must be > 1 (got {memory})")
        self._decay = 1.0 - 1.0 / memory
        self._sum = 0.0
        self._weight = 0.0

    def add(self, value: float, weight: float = 1.0) -> None:
        self._sum = self._decay * self._sum + value * weight
        self._weight = self._decay * self._weight + weight

    @property
    def value(self) -> float:
        return self._sum / self._weight if self._weight else 0.0


class KickMeter:
    """Per-period cross-stream displacement of the tracker, with its noise statistics.

    ``memory``: the number of periods over which the statistics Q and s^2 are
    averaged (exponential weights), >= 2.
    """

    def __init__(self, memory: float) -> None:
        if not memory >= 2:
            raise ValueError(f"KickMeter memory must be >= 2 periods (got {memory})")
        self._square = RunningMean(memory)
        self._lagged = RunningMean(memory)
        self._last: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._residual: float | None = None

    def update(self, t: float, position: np.ndarray, flow: np.ndarray, normal: np.ndarray,
               commanded: np.ndarray) -> KickStep | None:
        """Take C's sample at ``t``; None on the first sample or a stale one.

        ``normal`` (2,) is the unit normal of C's flow, oriented from L to R;
        ``commanded`` (2,) the through-water displacement C was commanded
        since its previous sample.
        """
        last = self._last
        if last is not None and t <= last[0]:
            return None
        self._last = (t, position.copy(), flow.copy(), normal.copy())
        if last is None:
            return None
        t0, x0, u0, n0 = last
        dt = t - t0
        across = n0 + normal
        size = math.hypot(across[0], across[1])
        if size == 0.0:
            return None
        across /= size
        kick = ((position - x0) - commanded - 0.5 * dt * (u0 + flow)) @ across
        self._square.add(kick * kick)
        if self._residual is not None:
            self._lagged.add(kick * self._residual)
        self._residual = kick
        lagged = max(self._lagged.value, 0.0)
        flow_term = 4.0 * lagged
        kick_variance = max(self._square.value - 2.0 * lagged, 0.0)
        total = kick_variance + flow_term
        gain = kick_variance / total if total > 0.0 else 0.0
        unknown = kick_variance * flow_term / total if total > 0.0 else 0.0
        return KickStep(float(commanded @ across) + gain * kick, unknown, dt, gain,
                        kick_variance, flow_term / (dt * dt))
