"""Double gyres: the paper's wind-driven model (P8) and the Shadden et al. benchmark.

Both come from one stream-function formula on [0, 2s] x [0, s]:
f = eps sin(w t + psi) x^2 / s + (1 - 2 eps sin(w t + psi)) x,
u = -pi A sin(pi f / s) cos(pi y / s) - mu x,
v =  pi A cos(pi f / s) sin(pi y / s) df/dx - mu y.
The standard gyre is the case s = 1, mu = 0, psi = 0. Noise is not part of
the flow (P9).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from testbed.flows._kernels import KernelFlow
from testbed.flows.base import Box

__all__ = ["DoubleGyreFlow", "DoubleGyreParams", "WindDoubleGyreFlow", "WindDoubleGyreParams"]

_SMALL_EPS = {"gt": -0.5, "lt": 0.5, "doc": "|eps| < 0.5 so that f stays monotone in x"}


def _gyre_velocity(t, x, y, p):
    amplitude, mu, eps, omega, psi, s = p[0], p[1], p[2], p[3], p[4], p[5]
    a = eps * np.sin(omega * t + psi)
    f = a * x * x / s + (1.0 - 2.0 * a) * x
    dfdx = 2.0 * a * x / s + 1.0 - 2.0 * a
    k = np.pi / s
    u = -np.pi * amplitude * np.sin(k * f) * np.cos(k * y) - mu * x
    v = np.pi * amplitude * np.cos(k * f) * np.sin(k * y) * dfdx - mu * y
    return u, v


def _gyre_jacobian(t, x, y, p):
    amplitude, mu, eps, omega, psi, s = p[0], p[1], p[2], p[3], p[4], p[5]
    a = eps * np.sin(omega * t + psi)
    f = a * x * x / s + (1.0 - 2.0 * a) * x
    dfdx = 2.0 * a * x / s + 1.0 - 2.0 * a
    d2fdx2 = 2.0 * a / s
    k = np.pi / s
    sf, cf, sy, cy = np.sin(k * f), np.cos(k * f), np.sin(k * y), np.cos(k * y)
    pa = np.pi * amplitude
    ux = -pa * k * cf * dfdx * cy - mu
    uy = pa * k * sf * sy
    vx = pa * sy * (cf * d2fdx2 - k * sf * dfdx * dfdx)
    vy = pa * k * cf * cy * dfdx - mu
    return ux, uy, vx, vy


class _GyreFlow(KernelFlow):
    """Shared behaviour of the two double gyres; subclasses set ``_p`` and ``domain``."""

    velocity_fn = staticmethod(_gyre_velocity)
    jacobian_fn = staticmethod(_gyre_jacobian)
    _p: np.ndarray

    @property
    def steady(self) -> bool:
        return self.params.eps == 0 or self.params.omega == 0

    def packed(self) -> np.ndarray:
        return self._p


@dataclass(frozen=True)
class WindDoubleGyreParams:
    """The paper's eq. (doubleGyre) in paper units (docs/paper-readings.md P8)."""

    A: float = field(default=10.0, metadata={"gt": 0})
    mu: float = field(default=0.005, metadata={"ge": 0})
    eps: float = field(default=0.1, metadata=_SMALL_EPS)
    omega: float = 2 * np.pi / 10
    psi: float = 0.0
    s: float = field(default=50.0, metadata={"gt": 0})


class WindDoubleGyreFlow(_GyreFlow):
    """The wind-driven double gyre with dissipation mu, corrected as in docs/paper-readings.md P8.

    f(0) = 0 and f(2s) = 2s for all t, so with mu = 0 no flow crosses the walls;
    mu > 0 adds the paper's -mu (x, y) drift toward the origin.
    """

    slug = "wind-double-gyre"
    Params = WindDoubleGyreParams

    def __init__(self, params: WindDoubleGyreParams | None = None):
        self.params = q = params or WindDoubleGyreParams()
        self._p = np.array([q.A, q.mu, q.eps, q.omega, q.psi, q.s])

    @property
    def domain(self) -> Box:
        return Box(0.0, 2 * self.params.s, 0.0, self.params.s)


@dataclass(frozen=True)
class DoubleGyreParams:
    """The benchmark double gyre of Shadden, Lekien, Marsden (2005), on [0, 2] x [0, 1]."""

    A: float = field(default=0.1, metadata={"gt": 0})
    eps: float = field(default=0.25, metadata=_SMALL_EPS)
    omega: float = 2 * np.pi / 10


class DoubleGyreFlow(_GyreFlow):
    """psi = A sin(pi f) sin(pi y), u = -dpsi/dy, v = dpsi/dx (Shadden et al. 2005, eq. 13).

    The sign convention of Shadden et al. and the common FTLE codes: for A > 0
    the left gyre turns clockwise, the right one counter-clockwise.
    """

    slug = "double-gyre"
    Params = DoubleGyreParams

    def __init__(self, params: DoubleGyreParams | None = None):
        self.params = q = params or DoubleGyreParams()
        self._p = np.array([q.A, 0.0, q.eps, q.omega, 0.0, 1.0])

    @property
    def domain(self) -> Box:
        return Box(0.0, 2.0, 0.0, 1.0)
