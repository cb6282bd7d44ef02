"""Boundary flows built around a chosen curve gamma = 0 (docs/paper-readings.md P10).

u = -a grad(phi) - b curl(psi) with phi = -gamma^2 and psi = (0, 0, gamma):
u = 2 a gamma grad(gamma) + b (-gamma_y, gamma_x). The curve is invariant and
repelling, d gamma / dt = 2 a |grad gamma|^2 gamma exactly, and on it the flow
runs along the curve at speed b |grad gamma|; gamma = 0 is the flow's stable
boundary B_S.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from testbed.flows._kernels import as_points, jit, leading_shape, stack_matrix, stack_vector
from testbed.flows.base import AnalyticCurve, Box, CompiledFlow, Flow
from testbed.flows.compiled import njit_by_content
from testbed.flows.curves import SineCurve, StarCurve
from testbed.flows.saddle import ARENA

__all__ = ["BoundaryFlow", "BoundaryParams", "SineFlow", "SineParams", "StarFlow", "StarParams"]


def _boundary_velocity(a, b, g, gx, gy):
    return 2.0 * a * g * gx - b * gy, 2.0 * a * g * gy + b * gx


@dataclass(frozen=True)
class BoundaryParams:
    """Repulsion gain ``a`` (>= 0) and circulation gain ``b`` of P10."""

    a: float = field(default=0.01, metadata={"ge": 0})
    b: float = 0.1


class BoundaryFlow(Flow):
    """The steady P10 flow around any ``AnalyticCurve`` (its "gamma object").

    ``params`` needs attributes ``a`` and ``b``; ``domain`` defaults to the
    curve's window. The Jacobian is analytic from the curve's Hessian H:
    J = 2 a (grad gamma grad gamma^T + gamma H) + b [[-H_xy, -H_yy], [H_xx, H_xy]].
    """

    slug = "boundary"
    Params = BoundaryParams

    def __init__(self, curve: AnalyticCurve, params=None, domain: Box | None = None):
        self.curve = curve
        self.params = params or BoundaryParams()
        self._domain = domain or curve.window

    @property
    def domain(self) -> Box:
        return self._domain

    @property
    def steady(self) -> bool:
        return True

    def velocity(self, t: float | np.ndarray, xy: np.ndarray) -> np.ndarray:
        xy = as_points(xy)
        shape = leading_shape(t, xy)
        g = self.curve.gamma(xy)
        grad = self.curve.grad(xy)
        uv = _boundary_velocity(self.params.a, self.params.b, g, grad[..., 0], grad[..., 1])
        return stack_vector(shape, *uv)

    def jacobian(self, t: float | np.ndarray, xy: np.ndarray, h: float | None = None) -> np.ndarray:
        """The analytic Jacobian (..., 2, 2); ``h`` is ignored."""
        xy = as_points(xy)
        shape = leading_shape(t, xy)
        a, b = self.params.a, self.params.b
        g = self.curve.gamma(xy)[..., None, None]
        grad = self.curve.grad(xy)
        hess = self.curve.hessian(xy)
        hxx, hxy, hyy = hess[..., 0, 0], hess[..., 0, 1], hess[..., 1, 1]
        rotation = stack_matrix(hxx.shape, -hxy, -hyy, hxx, hxy)
        jac = 2 * a * (grad[..., :, None] * grad[..., None, :] + g * hess) + b * rotation
        return np.broadcast_to(jac, (*shape, 2, 2)).copy()

    def compiled(self) -> CompiledFlow | None:
        """A numba kernel when the curve has one; ``p`` = [a, b, *curve parameters]."""
        terms = self.curve.terms_kernel()
        if terms is None:
            return None
        terms_fn, curve_p = terms
        p = np.concatenate([[self.params.a, self.params.b], curve_p])
        return CompiledFlow(_boundary_kernel(terms_fn), p)

    def analytic_boundary(self, stable: bool = True) -> AnalyticCurve | None:
        """Stable: the curve itself (its own sign convention); unstable: None."""
        return self.curve if stable else None


_KERNELS: dict = {}


def _boundary_kernel(terms_fn):
    """The compiled P10 velocity over a compiled gamma, built once per gamma formula."""
    if terms_fn not in _KERNELS:
        combine = jit(_boundary_velocity)

        @njit_by_content
        def kernel(t, x, y, p):
            g, gx, gy, _, _, _ = terms_fn(x, y, p[2:])
            return combine(p[0], p[1], g, gx, gy)

        _KERNELS[terms_fn] = kernel
    return _KERNELS[terms_fn]


@dataclass(frozen=True)
class SineParams:
    """gamma = (y - y0) - amplitude sin(2 pi (x - x_phase) / wavelength) (P10, "Arena versions")."""

    a: float = field(default=0.01, metadata={"ge": 0})
    b: float = 0.1
    amplitude: float = field(default=0.5, metadata={"ge": 0})
    wavelength: float = field(default=2.4, metadata={"gt": 0})
    y0: float = 2.7
    x_phase: float = 0.0


class SineFlow(BoundaryFlow):
    """The paper's sinusoidal boundary in the arena; gamma > 0 above the curve."""

    slug = "sine"
    Params = SineParams

    def __init__(self, params: SineParams | None = None):
        q = params or SineParams()
        super().__init__(SineCurve(q.y0, q.amplitude, q.wavelength, q.x_phase, ARENA), q)


@dataclass(frozen=True)
class StarParams:
    """gamma = r - radius (1 + amplitude cos(lobes theta)) about (cx, cy) (P10)."""

    a: float = field(default=0.01, metadata={"ge": 0})
    b: float = 0.1
    radius: float = field(default=1.5, metadata={"gt": 0})
    amplitude: float = field(default=0.1, metadata={"ge": 0, "lt": 1, "doc": "< 1 so that r > 0"})
    lobes: int = field(default=5, metadata={"ge": 1})
    cx: float = 2.4
    cy: float = 2.7


class StarFlow(BoundaryFlow):
    """The paper's star-shaped boundary (its experiment); gamma > 0 outside the star.

    Near the centre |grad gamma| grows like radius amplitude lobes / r, and the
    velocity with it; see ``StarCurve`` for the finite core.
    """

    slug = "star"
    Params = StarParams

    def __init__(self, params: StarParams | None = None):
        q = params or StarParams()
        curve = StarCurve((q.cx, q.cy), q.radius, q.amplitude, q.lobes, ARENA)
        super().__init__(curve, q)
