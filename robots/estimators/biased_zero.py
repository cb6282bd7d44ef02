"""A Kalman filter of C's psi error E and the gradient-normal zero's bias b (docs/trackers.md
"combined").

The psi odometry (``robots.estimators.stream_function``) dead-reckons E = psi_C - psi_ref: exact
at the start, then open-loop unstable on a repelling boundary, E <- g E + d psi with
g = 1 + div dt. The gradient-normal zero (``robots.estimators.normal_flow``) measures the
boundary absolutely but carries a signed offset that repeats lap after lap (the shear's
u_t sigma / lam^2 and what that formula misses): treated as noise it pulls C off by itself
(tracker "psi-kalman"). Here the offset is a state: b, the zero's offset from the boundary along
C's flow normal rot90(u_C) / |u_C|, in metres, regressed on what sets it locally (a constant,
the shear's formula |u_C| sigma / lam^2 and the curvature's kappa |u_C|^2 / lam^2,
docs/paper-readings.md "What local samples can and cannot tell") with coefficients beta that
are states. Since psi at the zero is psi_C minus the flux
between C and it, the zero's reading z = -cross(q - x_C, u_C) (``stream_function.cross``) is
E + |u_C| b plus noise: the observation row is H = [1, |u_C|].

While the odometry is exact (the start, by Assumption 1; a closed loop) the readings estimate b;
as E's variance grows the same readings estimate E, with b carried along the boundary as a
random walk whose variance grows with the arc length travelled (``predict``'s ``bias_step``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["BiasedZeroFilter"]


class BiasedZeroFilter:
    """The state (E, beta) and its covariance: E known exactly at the start (variance 0), the
    offset's coefficients beta on its regressors unknown (``prior``, their variances). The
    offset is b = beta . r for this period's regressors r (``update``): a constant and the
    shear's and the curvature's formulas (``robots.trackers.combined``)."""

    def __init__(self, prior: np.ndarray) -> None:
        prior = np.asarray(prior, dtype=float)
        self.state = np.zeros(1 + len(prior))
        self.covariance = np.diag(np.concatenate([[0.0], prior]))
        self.regressors = np.zeros(len(prior))
        """The regressors of the last reading: b = beta . regressors."""

    @property
    def error(self) -> float:
        return float(self.state[0])

    @property
    def bias(self) -> float:
        """b for the regressors of the last reading."""
        return float(self.state[1:] @ self.regressors)

    def predict(self, grow: float, d_psi: float, error_step: float,
                walk: np.ndarray) -> None:
        """One period: E <- grow E + d_psi, beta kept; E's variance grows by ``error_step`` (the
        increment's noise) after the growth, beta's by ``walk`` (their drift along the arc)."""
        self.state[0] = grow * self.state[0] + d_psi
        self.covariance[0, :] *= grow
        self.covariance[:, 0] *= grow
        self.covariance += np.diag(np.concatenate([[error_step], walk]))

    def update(self, reading: float, speed: float, regressors: np.ndarray,
               variance: float) -> float:
        """Take a zero's reading z = E + speed beta . regressors with noise of ``variance``;
        the innovation."""
        self.regressors = np.asarray(regressors, dtype=float)
        h = np.concatenate([[1.0], speed * self.regressors])
        innovation = reading - float(h @ self.state)
        ph = self.covariance @ h
        s = float(h @ ph) + variance
        if not s > 0.0:
            return innovation
        gain = ph / s
        self.state = self.state + gain * innovation
        self.covariance = self.covariance - np.outer(gain, ph)
        return innovation

    def set_error(self, error: float, variance: float = 0.0) -> None:
        """E known again (a closed loop, a hand-over): beta and its covariance kept, E
        uncorrelated with them."""
        self.state[0] = error
        self.covariance[0, :] = self.covariance[:, 0] = 0.0
        self.covariance[0, 0] = variance
