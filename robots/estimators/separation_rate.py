"""The repulsion rate from the straddlers' own separation: a local finite-time Lyapunov exponent
from the team's paths (docs/trackers.md "combined").

Across a repelling boundary the flow pulls the straddlers L and R apart along the boundary's
normal n at the local repulsion rate lam = n . J n (on the paper's boundary flows
2 a |grad gamma|^2, the rate at which an offset of C from the boundary grows). Over one period
the flow alone stretches their separation s = (x_R - x_L) . n by ds = (u_R - u_L) . n dt, a
log-stretch d(ln s) = ds / s; summed over a window of time and divided by it, that is the
finite-time Lyapunov exponent of the segment L-R, the rate the team itself measured over its
recent path (not one period's noisy slope). The window is exponential, about ``memory``
periods, each period weighted by its duration.
"""

from __future__ import annotations

import numpy as np

from robots.estimators.kick_meter import RunningMean

__all__ = ["SeparationRate"]


class SeparationRate:
    """The time-weighted mean of the flow's log-stretch rate of the straddlers' separation
    across ``normal``, over about ``memory`` (> 1) periods; 0 before any period."""

    def __init__(self, memory: float) -> None:
        self._mean = RunningMean(memory)

    def add(self, left: np.ndarray, right: np.ndarray, flow_left: np.ndarray,
            flow_right: np.ndarray, normal: np.ndarray, dt: float) -> None:
        """Take one period of ``dt`` (> 0): the straddlers' positions and measured flows
        (2,), the unit ``normal`` from left to right. A period whose straddlers are not
        apart along ``normal`` tells nothing and is skipped."""
        separation = float((right - left) @ normal)
        if not separation > 0.0 or not dt > 0.0:
            return
        self._mean.add(float((flow_right - flow_left) @ normal) / separation, dt)

    @property
    def rate(self) -> float:
        """lam, in 1 / time: > 0 where the flow separates the straddlers (repulsion)."""
        return self._mean.value
