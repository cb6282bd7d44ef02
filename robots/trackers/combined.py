"""Tracker "combined": psi odometry and the gradient-normal zero, the zero's bias an estimated
state and the pull source switched where the psi level is ill-conditioned (docs/trackers.md).

Principle. What each earlier tracker does well, as estimation:

- "psi-odometry" holds the stream function C started on, exactly at first; its error grows as
  e^(div t) on a repelling boundary and, mapped to an offset E / |u_C|, blows up where C stalls.
- "hybrid" is pulled to the gradient-normal zero where Pi = lam d_min / |u_C| is large: exact
  at a saddle, but on a sheared boundary off by a signed offset that repeats lap to lap.
- "psi-kalman" fuses the two, but takes that offset for noise, and so is pulled off by it.

Here one Kalman filter (``BiasedZeroFilter``) carries E and the zero's offset b along C's flow
normal as two states: at the start E is exact (Assumption 1), so the first readings of the zero
measure b; as E's variance grows with the divergence, the readings correct E, b carried along
the boundary as a random walk in the arc length (``bias_walk``). The predict step is
psi-kalman's (the ``KickMeter``'s kick and flow noise, ``model_noise``); a reading's noise is
the flow noise over the zero's slope, s_u / lam, with a floor of ``zero_noise`` d_min.

The repulsion rate. With ``repulsion_memory`` > 0 the rate at which C's offset from the
boundary grows is measured from the straddlers' own separation (``SeparationRate``, a local
finite-time Lyapunov exponent of the segment L-R over about that many periods) rather than
taken from one period's slope of the normal flow: E's variance grows at the larger of it and the
local model's divergence (an error of the odometry grows at the repulsion, whatever its mean
divergence says), and the zero's regressors and noise divide by its square, not by the period's
noisy slope squared.

Where C stalls (Pi, here the straddlers' half velocity difference over |u_C|, above
``switch_above``; back below 3/4 of it) the psi level E / |u_C| is ill-conditioned: C is then
pulled to the zero itself, less its estimated offset, along the blended normal, as "hybrid"
does at a saddle. Elsewhere it is pulled to the psi level, as "psi-odometry".

Assumptions. Those of "psi-odometry"; a zero whose offset changes slowly along the boundary
against the arc C travels while the odometry is still good.

Where it should fail. Where the offset changes fast along the boundary and the repulsion is
strong (sharp lobes at large a): b's walk then outruns what the readings can tell apart from E;
time-dependent flows (psi not constant along paths); and whatever the team's geometry loses
(a straddle around a turn tighter than d_min).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from robots.estimators.biased_zero import BiasedZeroFilter
from robots.estimators.kick_meter import RunningMean
from robots.estimators.normal_flow import NormalFlowZero, normal_flow_zero
from robots.estimators.separation_rate import SeparationRate
from robots.estimators.stream_function import cross
from robots.team.settings import TeamSettings
from robots.team.tracker import Tracker, TrackerCommand, TrackerSpec, TripleView
from robots.trackers.hybrid import LEAVE_FRACTION
from robots.trackers.psi_odometry import PsiOdometrySettings, PsiOdometryTracker
from robots.trackers.restoring import MODEL_TEAM, drift_centre

__all__ = ["CombinedSettings", "CombinedTracker", "SPEC"]


@dataclass(frozen=True)
class CombinedSettings(PsiOdometrySettings):
    """The settings of "psi-odometry" and:

    noise_memory: periods over which the ``KickMeter`` averages its noise statistics; >= 2.
    model_noise: the odometry's unaccounted error, in d_min per sqrt(1 / |div|), as in
        "psi-kalman"; >= 0.
    bias_prior: the zero's offset's standard deviation before any reading, in d_min; > 0.
    bias_walk: how far the offset wanders per d_min of arc C travels, in d_min (its variance
        grows by bias_walk^2 d_min^2 per d_min); >= 0.
    zero_noise: the floor of a reading's noise, in d_min; > 0.
    switch_above: the ratio of the straddlers' half velocity difference to |u_C| above which C
        is pulled to the zero rather than to the psi level; > 0.

    gate: the largest shear or curvature term of the offset's regression (in d_min) at which
        a reading is taken; > 0.
    repulsion_memory: periods over which the straddlers' separation rate is averaged
        (``SeparationRate``); 0 measures none: E's variance grows at the model's divergence and
        the readings use each period's slope of the normal flow; 0 or > 1.

    ``repulsion_memory`` was chosen on the tuning split among 0, 20 and 100 (``python -m
    testbed.studies.tune combined repulsion_memory 0,20,100 --seeds 1``): 12, 10 and 9 of its 15
    cases held, 6, 5 and 5 within 0.1 d_min. ``noise_memory`` and ``model_noise`` are
    psi-kalman's; ``bias_prior`` (the straddle's half-width), ``bias_walk``, ``gate`` and
    ``switch_above`` (where the zero's noise s_u / lam equals the psi level's
    s_u d_min / |u_C|) were set by reasoning, not fitted; ``zero_noise`` was chosen on the
    tuning split among 0.3, 1 and 3 (``python -m testbed.studies.tune combined zero_noise
    0.3,1,3 --seeds 1``, which runs no other split): 7, 8 and 9 of its 15 cases held, 5, 6 and 5
    within 0.1 d_min (the gyres, followed out of the domain, then counted as not held).
    """

    noise_memory: float = field(default=50.0, metadata={"ge": 2})
    model_noise: float = field(default=0.01, metadata={"ge": 0})
    bias_prior: float = field(default=1.0, metadata={"gt": 0})
    bias_walk: float = field(default=0.03, metadata={"ge": 0})
    zero_noise: float = field(default=3.0, metadata={"gt": 0})
    switch_above: float = field(default=1.0, metadata={"gt": 0})
    gate: float = field(default=1.0, metadata={"gt": 0})
    repulsion_memory: float = field(default=0.0, metadata={"ge": 0})

    def violations(self) -> list[tuple[str, str]]:
        """(field, what it must be) for every broken relation between fields; empty when fine."""
        if 0.0 < self.repulsion_memory <= 1.0:
            return [("repulsion_memory", "must be 0 (not measured) or > 1 (periods)")]
        return []


class CombinedTracker(PsiOdometryTracker):
    """psi odometry with the zero's offset as a filtered state and a pull-source switch."""

    def __init__(self, settings: CombinedSettings, team: TeamSettings) -> None:
        super().__init__(settings, team)
        self._noise = RunningMean(settings.noise_memory)
        self.filter = BiasedZeroFilter(np.array([(settings.bias_prior * team.d_min) ** 2,
                                                 1.0, 1.0]))
        self.stalled = False
        """True while C is pulled to the zero rather than to the psi level."""
        memory = settings.repulsion_memory
        self.repulsion = SeparationRate(memory) if memory else None
        """The straddlers' separation rate, if measured (``repulsion_memory``)."""

    def take_over(self, donors: Mapping[int, Tracker], t: float, x: np.ndarray,
                  u: np.ndarray) -> bool:
        """psi-odometry's hand-over (its E known again, exactly as far as the filter goes)."""
        handed = super().take_over(donors, t, x, u)
        if handed:
            self.filter.set_error(self.error)
        return handed

    def command(self, view: TripleView) -> TrackerCommand:
        x, u = view.position[1], view.flow[1]
        self._measure_noise(view)
        before, laps = self.filter.error, self.laps
        self.error = before
        dt = self.update(view)
        zero = normal_flow_zero(view.position, view.flow, x)
        if dt is not None:
            if self.repulsion is not None:
                self.repulsion.add(view.position[0], view.position[2], view.flow[0],
                                   view.flow[2], view.flow_normal, dt)
            if self.laps != laps or self._carried:
                self.filter.set_error(self.error)
            else:
                self._predict(view, before, dt)
                self._read(view, zero, dt)
            self.error = self.filter.error
        speed = math.hypot(*u)
        ratio = 0.0 if zero is None else \
            math.inf if speed == 0.0 else zero.rate * self.team.d_min / speed
        limit = self.settings.switch_above
        if self.stalled and ratio < LEAVE_FRACTION * limit:
            self.stalled = False
        elif not self.stalled and ratio > limit:
            self.stalled = True
        if self.stalled and zero is not None:
            return self._to_zero(view, zero)
        return self.steer(view)

    def _measure_noise(self, view: TripleView) -> None:
        """Take this period's residual of the local model's fit into the flow noise's mean:
        the samples' scatter about the affine model (its misfit included), per component."""
        model = view.model(self.settings.ridge)
        if model is None:
            return
        stamp = view.sample_stamp
        kept = np.isfinite(stamp)
        if kept.sum() < 4:
            return
        residual = view.sample_flow[kept] - model.velocity(view.sample_position[kept])
        self._noise.add(float(np.mean(residual * residual)))

    @property
    def flow_variance(self) -> float:
        """The flow samples' noise variance per component, from the model's residuals."""
        return self._noise.value

    @property
    def growth_rate(self) -> float:
        """The rate E's error grows at: the model's mean divergence, or the straddlers'
        separation rate where that is larger (``repulsion_memory``)."""
        if self.repulsion is None:
            return self.divergence
        return max(self.divergence, self.repulsion.rate)

    def _slope2(self, zero: NormalFlowZero) -> float:
        """lam^2 for the zero's regressors and noise: the separation rate's, once it measures
        a repulsion, else this period's slope of the normal flow."""
        if self.repulsion is not None and self.repulsion.rate > 0.0:
            return self.repulsion.rate ** 2
        return zero.rate ** 2

    def _predict(self, view: TripleView, before: float, dt: float) -> None:
        """The filter's predict step for this period's odometry (E already grown, ``update``;
        its variance grown at ``growth_rate``)."""
        u = view.flow[1]
        speed2 = float(u @ u)
        rate = self.growth_rate
        grow = 1.0 + rate * dt
        q = self.settings.model_noise * self.team.d_min
        error_step = speed2 * (self.flow_variance * dt * dt + q * q * abs(rate) * dt)
        d_min = self.team.d_min
        arc = math.sqrt(speed2) * dt / d_min
        walk = self.settings.bias_walk ** 2 * arc * np.array([d_min * d_min, 1.0, 1.0])
        self.filter.predict(grow, self.error - grow * before, error_step, walk)

    def _read(self, view: TripleView, zero: NormalFlowZero | None, dt: float) -> None:
        """The filter's update from the gradient-normal ``zero``, where it falls between the
        straddlers and the shear's bias formula |u_C| sigma / lam^2 is within ``gate`` d_min
        (elsewhere the offset is metres and changes faster than it can be tracked)."""
        x, u = view.position[1], view.flow[1]
        speed = math.hypot(*u)
        model = view.model(self.settings.ridge)
        if zero is None or not zero.inside or speed == 0.0 or model is None:
            return
        t = u / speed
        shear = float(t @ model.jacobian @ np.array([-t[1], t[0]]))
        curvature = cross(u, model.jacobian @ u) / speed ** 3
        lam2 = self._slope2(zero)
        regressors = np.array([1.0, speed * shear / lam2, curvature * speed * speed / lam2])
        if np.max(abs(regressors[1:])) > self.settings.gate * self.team.d_min:
            return
        flow_variance = self.flow_variance
        floor = self.settings.zero_noise * self.team.d_min
        # the readings' error beyond the regression is smooth along the arc: the periods C
        # takes to travel one d_min share it, so each counts for one of them only
        shared = max(1.0, self.team.d_min / (speed * dt))
        variance = speed * speed * (flow_variance / lam2 + floor * floor) * shared
        self.filter.update(-cross(zero.point - x, u), speed, regressors, variance)

    def _to_zero(self, view: TripleView, zero: NormalFlowZero) -> TrackerCommand:
        """C pulled to the ``zero`` less its estimated offset, along the blended normal."""
        x, u = view.position[1], view.flow[1]
        point = zero.point
        speed = math.hypot(*u)
        if speed > 0.0:
            point = point - self.filter.bias * np.array([-u[1], u[0]]) / speed
        n = view.blended_normal
        velocity = self.team.gain * float((point - x) @ n) * n
        return TrackerCommand(velocity, drift_centre(view, self.team.gain), n)


SPEC = TrackerSpec(CombinedSettings, CombinedTracker,
                   "psi odometry and the gradient-normal zero, its bias a filtered state, "
                   "pulled to the zero where C stalls (robots/trackers/combined.py)", MODEL_TEAM)
