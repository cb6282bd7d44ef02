"""The linear saddle, the flow with exact answers for everything."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from testbed.flows._kernels import KernelFlow
from testbed.flows.base import AnalyticCurve, Box
from testbed.flows.curves import LineCurve

__all__ = ["ARENA", "SaddleFlow", "SaddleParams"]

ARENA = Box(0.0, 4.8, 0.0, 5.4)
"""The floor of the paper's hardware testbed (m), the one definition of the arena's size: the
arena flows' domain, and the floor that ``testbed.arena.ArenaSpec``, the camera grid and the
figures take (docs/design.md "Units, frames, rates")."""


@dataclass(frozen=True)
class SaddleParams:
    """x' = rate (x - x0), y' = -rate (y - y0) (docs/paper-readings.md "Arena versions")."""

    rate: float = field(default=0.2, metadata={"gt": 0})
    x0: float = 2.4
    y0: float = 2.7


def _saddle_velocity(t, x, y, p):
    return p[0] * (x - p[1]), -p[0] * (y - p[2])


def _saddle_jacobian(t, x, y, p):
    return p[0], 0.0, 0.0, -p[0]


class SaddleFlow(KernelFlow):
    """A hyperbolic point at (x0, y0): stable manifold x = x0, unstable y = y0.

    Its FTLE is exactly ``rate`` for any integration time.
    """

    slug = "saddle"
    Params = SaddleParams
    velocity_fn = staticmethod(_saddle_velocity)
    jacobian_fn = staticmethod(_saddle_jacobian)

    def __init__(self, params: SaddleParams | None = None):
        self.params = params or SaddleParams()
        self._p = np.array([self.params.rate, self.params.x0, self.params.y0])

    @property
    def domain(self) -> Box:
        return ARENA

    @property
    def steady(self) -> bool:
        return True

    def packed(self) -> np.ndarray:
        return self._p

    def analytic_boundary(self, stable: bool = True) -> AnalyticCurve:
        """Stable: gamma = x - x0 (> 0 right of it); unstable: gamma = y - y0 (> 0 above)."""
        point = (self.params.x0, self.params.y0)
        return LineCurve(point, (1.0, 0.0) if stable else (0.0, 1.0), self.domain)
