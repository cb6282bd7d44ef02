"""Tracker "psi-kalman": stream-function odometry fused with the gradient-normal zero by a
Kalman filter of C's psi error (docs/trackers.md).

Principle. Dead reckoning and the gradient-normal zero fail in opposite regimes
(docs/paper-readings.md "What local samples can and cannot tell"). The psi odometry of
"psi-odometry" is exact at the start and, on a repelling boundary, open-loop unstable: an error
in E = psi_C - psi_ref grows as e^(div t), so its variance P grows as e^(2 div t) from the noise
of each increment. The gradient-normal zero (``normal_flow_zero``) is an absolute but biased
measurement of the boundary, off by about |u_C| sigma / lam^2 (sigma the local model's shear
t^T J n, lam the zero's own fitted slope) and noisy by about s_u / lam (s_u the flow noise of
one sample, from the ``KickMeter``'s statistics). One scalar Kalman filter of E blends them
with no threshold:

- predict: E <- E (1 + div dt) + d psi, P <- P (1 + div dt)^2 + |u_C|^2 (Q + s^2 + q^2 |div| dt),
  Q and s^2 the kick and flow-noise variances per period (``KickMeter``) and q = ``model_noise``
  d_min, what neither accounts for (the divergence's and the integral's errors);
- update: z = -cross(q - x_C, u_C), the psi of the zero below C's, with variance
  |u_C|^2 (``bias_weight`` bias^2 + s_u^2 / lam^2); skipped where the zero falls beyond a
  straddler or the model has no answer. ``bias_weight`` counts the periods over which the bias
  stays put, since the filter would otherwise average it as if it were white.

Where the repulsion is weak the bias is metres and the odometry's P stays small, so the filter
keeps the odometry; where it is strong P grows within seconds and the filter leans on the zero;
a closed loop (``close_loop``) resets E and P = 0.

Assumptions. Those of "psi-odometry", and a bias of the zero that the shear formula bounds.

Where it should fail. Strongly repelling boundaries with a large shear at the straddle (the
strong sine): there the zero's bias is the error, as in "normal"; weakly repelling, noisy runs
longer than a lap can close: the odometry's random walk; and time-dependent flows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from robots.estimators.kick_meter import KickMeter, RunningMean
from robots.estimators.normal_flow import normal_flow_zero
from robots.estimators.stream_function import cross
from robots.team.settings import TeamSettings
from robots.team.tracker import TrackerCommand, TrackerSpec, TripleView
from robots.trackers.psi_odometry import PsiOdometrySettings, PsiOdometryTracker
from robots.trackers.restoring import MODEL_TEAM

__all__ = ["PsiKalmanSettings", "PsiKalmanTracker", "SPEC"]


@dataclass(frozen=True)
class PsiKalmanSettings(PsiOdometrySettings):
    """The settings of "psi-odometry" and the filter's:

    noise_memory: periods over which the ``KickMeter`` averages its noise statistics; >= 2.
    model_noise: q, the odometry's unaccounted error, in d_min per sqrt(1 / |div|): its
        variance grows as (q d_min)^2 |div| dt, with the rate at which errors grow; >= 0.
    bias_weight: the periods over which the gradient-normal zero's bias is taken as fixed
        (its variance is multiplied by this); >= 0.
    bias_memory: periods over which the squared bias is averaged (along the boundary the
        shear changes sign, the bias of the zero does not vanish with it); >= 2.

    ``model_noise`` was chosen on the tuning split between 0.01 and 0.3 (``testbed compare
    --suite tuning --strategies psi-kalman --seeds 1``: 0.3 pulled the sine of the split to
    0.47 d_min, 0.01 left it at 0.10); ``bias_weight`` between 1 and 10 on cases of the
    shipped default suite before the split existed (10: the weak star 0.03 d_min against 0.34,
    the strong star 0.19 against 0.17); ``noise_memory`` and ``bias_memory`` are the drifter's
    memories, not fitted.
    """

    noise_memory: float = field(default=50.0, metadata={"ge": 2})
    model_noise: float = field(default=0.01, metadata={"ge": 0})
    bias_weight: float = field(default=10.0, metadata={"ge": 0})
    bias_memory: float = field(default=200.0, metadata={"ge": 2})


class PsiKalmanTracker(PsiOdometryTracker):
    """psi odometry with a Kalman update from the gradient-normal zero."""

    def __init__(self, settings: PsiKalmanSettings, team: TeamSettings) -> None:
        super().__init__(settings, team)
        self._meter = KickMeter(settings.noise_memory)
        self._bias = RunningMean(settings.bias_memory)
        self._innovation = RunningMean(settings.bias_memory)
        self.variance = 0.0
        """P, the variance of E."""
        self.gain = 0.0
        """The Kalman gain of the last update (0 where there was none)."""

    def command(self, view: TripleView) -> TrackerCommand:
        x, u, n = view.position[1], view.flow[1], view.flow_normal
        step = self._meter.update(view.t, x, u, n, view.commanded)
        laps = self.laps
        dt = self.update(view)
        if dt is None or step is None:
            return self.steer(view)
        if self.laps != laps:
            self.variance = 0.0
            return self.steer(view)
        speed2 = float(u @ u)
        flow_noise = step.flow_variance * dt * dt
        q = self.settings.model_noise * self.team.d_min
        grow = 1.0 + self.divergence * dt
        self.variance = (self.variance * grow * grow
                         + speed2 * (step.kick_variance + flow_noise
                                     + q * q * abs(self.divergence) * dt))
        self.gain = 0.0
        measured = self._measure(view, step.flow_variance)
        if measured is not None:
            z, r = measured
            self._innovation.add((z - self.error) ** 2)
            r = max(r, self.settings.bias_weight * (self._innovation.value - self.variance))
            self.gain = gain = self.variance / (self.variance + r) if self.variance + r else 0.0
            self.error += gain * (z - self.error)
            self.variance *= 1.0 - gain
        return self.steer(view)

    def _measure(self, view: TripleView, flow_variance: float) -> tuple[float, float] | None:
        """(z, its variance): E as the gradient-normal zero places the boundary, or None."""
        x, u = view.position[1], view.flow[1]
        zero = normal_flow_zero(view.position, view.flow, x)
        model = view.model(self.settings.ridge)
        speed = math.hypot(*u)
        if zero is None or not zero.inside or model is None or speed == 0.0:
            return None
        t = u / speed
        normal = np.array([-t[1], t[0]])
        shear = float(t @ model.jacobian @ normal)
        self._bias.add((speed * shear / zero.rate ** 2) ** 2)
        variance = speed * speed * (self.settings.bias_weight * self._bias.value
                                    + flow_variance / zero.rate ** 2)
        return -cross(zero.point - x, u), variance


SPEC = TrackerSpec(PsiKalmanSettings, PsiKalmanTracker,
                   "psi odometry fused with the gradient-normal zero by a Kalman filter "
                   "(robots/trackers/psi_kalman.py)", MODEL_TEAM)
