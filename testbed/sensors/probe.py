"""The flow probe: each robot's measurement of the current where it truly is."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from testbed.flows.base import Flow

__all__ = ["FlowProbe"]


@dataclass
class FlowProbe:
    """Measured velocity u(x_i, t) + measurement noise (PAPER-NOTES P9).

    sigma is the intensity (units / sqrt(time)) of a white noise averaged over
    one sampling period, so each sample's standard deviation is
    sigma / sqrt(period): the same white noise eta as the environmental one,
    seen by the probe instead of felt by the body.
    """

    flow: Flow
    sigma: float
    period: float
    rng: np.random.Generator

    def measure(self, t: float, xy: np.ndarray) -> np.ndarray:
        uv = self.flow.velocity(t, xy)
        if self.sigma > 0:
            uv = uv + self.sigma / np.sqrt(self.period) * self.rng.standard_normal(uv.shape)
        return uv
