"""The paper's kinematic model, eq. (kinematics), for a whole team at once.

x_i' = V_i (cos theta_i, sin theta_i) + u(x_i, t) + sigma dW_i: the commands
are held over each control period; the drift is integrated by fixed-step RK4
and the environmental noise added by Euler-Maruyama (docs/paper-readings.md P9).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numba
import numpy as np

from testbed.flows.base import Flow
from testbed.sim.base import Simulator
from testbed.sim.settings import substeps

__all__ = ["KinematicSimulator"]


@functools.cache
def _integrator(kernel):
    """RK4 drift plus Euler-Maruyama increments ``dw`` (n_sub, N, 2), in place, compiled
    once per process for ``kernel``: closing over the kernel spares numba the typing of
    a function argument at every call (a fifth of the loop's time)."""

    @numba.njit
    def integrate(p, xy, vel, t, h, dw):
        n_sub, n_robots = dw.shape[0], xy.shape[0]
        for k in range(n_sub):
            tk = t + k * h
            for i in range(n_robots):
                x, y = xy[i, 0], xy[i, 1]
                vx, vy = vel[i, 0], vel[i, 1]
                u1, v1 = kernel(tk, x, y, p)
                u2, v2 = kernel(tk + 0.5 * h, x + 0.5 * h * (u1 + vx), y + 0.5 * h * (v1 + vy), p)
                u3, v3 = kernel(tk + 0.5 * h, x + 0.5 * h * (u2 + vx), y + 0.5 * h * (v2 + vy), p)
                u4, v4 = kernel(tk + h, x + h * (u3 + vx), y + h * (v3 + vy), p)
                xy[i, 0] = x + h * (vx + (u1 + 2.0 * u2 + 2.0 * u3 + u4) / 6.0) + dw[k, i, 0]
                xy[i, 1] = y + h * (vy + (v1 + 2.0 * v2 + 2.0 * v3 + v4) / 6.0) + dw[k, i, 1]

    return integrate


def _integrate_numpy(flow: Flow, xy, vel, t, h, dw):
    """The same scheme as ``_integrator`` for flows without a kernel."""
    for k in range(dw.shape[0]):
        tk = t + k * h
        k1 = flow.velocity(tk, xy) + vel
        k2 = flow.velocity(tk + 0.5 * h, xy + 0.5 * h * k1) + vel
        k3 = flow.velocity(tk + 0.5 * h, xy + 0.5 * h * k2) + vel
        k4 = flow.velocity(tk + h, xy + h * k3) + vel
        xy += h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0 + dw[k]


@dataclass
class KinematicSimulator(Simulator):
    """Point robots of eq. (kinematics); the heading is the commanded theta.

    environmental_sigma: the noise intensity sigma (units / sqrt(time)) of
    the white noise eta of eq. (doubleGyre), sigma = sqrt(2 I).
    """

    flow: Flow
    control_period: float
    rk4_step: float
    environmental_sigma: float
    rng: np.random.Generator
    use_compiled: bool = True
    _xy: np.ndarray = field(init=False, repr=False)
    _heading: np.ndarray = field(init=False, repr=False)
    _t0: float = field(init=False, default=0.0)
    _steps: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        self._n_sub = substeps(self.control_period, self.rk4_step)
        self._compiled = self.flow.compiled() if self.use_compiled else None

    def reset(self, poses: np.ndarray, t0: float) -> None:
        poses = np.asarray(poses, dtype=float)
        self._xy = poses[:, :2].copy()
        self._heading = poses[:, 2].copy()
        self._t0, self._steps = float(t0), 0
        self.faults.clear()

    def step(self, speed: np.ndarray, heading: np.ndarray, localized: np.ndarray) -> None:
        vel = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=-1)
        h = self.rk4_step
        dw = np.zeros((self._n_sub, len(self._xy), 2))
        if self.environmental_sigma > 0:
            dw = self.environmental_sigma * np.sqrt(h) * self.rng.standard_normal(dw.shape)
        if self._compiled is not None:
            _integrator(self._compiled.kernel)(self._compiled.params, self._xy, vel, self.t, h, dw)
        else:
            _integrate_numpy(self.flow, self._xy, vel, self.t, h, dw)
        self._heading = np.asarray(heading, dtype=float).copy()
        self._steps += 1

    @property
    def t(self) -> float:
        # counted in whole periods so that long runs do not accumulate rounding
        return self._t0 + self._steps * self.control_period

    def poses(self) -> np.ndarray:
        return np.column_stack([self._xy, self._heading])
