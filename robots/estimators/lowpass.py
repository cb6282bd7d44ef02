"""The first-order low-pass filter of the boundary estimate (docs/paper-readings.md P7)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["LowPass"]


class LowPass:
    """x_hat += (1 - exp(-dt / tau)) (x - x_hat) per sample (P7).

    ``dt`` is the time between the stamps of consecutive samples, so a delayed
    or repeated sample (stamp not newer than the last one) is ignored and a
    gap in the samples is weighted by its real length. The state starts at
    the first sample. ``tau = 0`` passes the samples through unfiltered.
    """

    def __init__(self, tau: float) -> None:
        if not tau >= 0.0:
            raise ValueError(f"filter time constant tau must be >= 0 (got {tau})")
        self._tau = float(tau)
        self._value: np.ndarray | None = None
        self._stamp = -math.inf

    @property
    def value(self) -> np.ndarray:
        """(2,) the filtered position; raises ValueError before the first sample."""
        if self._value is None:
            raise ValueError("the low-pass filter has no sample yet")
        return self._value.copy()

    def update(self, stamp: float, x: np.ndarray) -> None:
        """Feed the sample ``x`` (2,) taken at time ``stamp``."""
        if stamp <= self._stamp:
            return
        if self._value is None:
            self._value = np.array(x, dtype=float)
        else:
            dt = stamp - self._stamp
            gain = 1.0 if self._tau == 0.0 else -math.expm1(-dt / self._tau)
            (vx, vy), (sx, sy) = self._value.tolist(), np.asarray(x, dtype=float).tolist()
            self._value[:] = (vx + gain * (sx - vx), vy + gain * (sy - vy))  # on floats
        self._stamp = stamp
