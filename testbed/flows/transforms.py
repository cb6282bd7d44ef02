"""Wrappers that change a flow's frame: units and placement, and the direction of time.

``ArenaTransform`` fixes one convention (docs/design.md "Scaling"): a flow point x
at flow time t maps to the arena point X = offset + L R(angle) x at arena time
tau = T t, so the arena velocity is U(X, tau) = (L / T) R u(x, t) and the
arena Jacobian is (1 / T) R J R^T. L is arena length per flow length unit,
T arena time per flow time unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from testbed.flows._kernels import as_points
from testbed.flows.base import AnalyticCurve, Box, CompiledFlow, Flow
from testbed.flows.compiled import njit_by_content

__all__ = ["ArenaTransform", "MappedCurve", "ScaledFlow", "TimeReversed"]


@dataclass(frozen=True)
class ArenaTransform:
    """X = offset + length_scale R(angle) x, tau = time_scale t (angle in radians, CCW)."""

    length_scale: float = field(default=1.0, metadata={"gt": 0})
    time_scale: float = field(default=1.0, metadata={"gt": 0})
    offset: tuple[float, float] = (0.0, 0.0)
    angle: float = 0.0

    @classmethod
    def fit(cls, source: Box, target: Box, time_scale: float = 1.0) -> ArenaTransform:
        """The unrotated transform that scales ``source`` uniformly to fit ``target``, centred."""
        scale = min(target.width / source.width, target.height / source.height)
        centre_s = np.array([source.xmin + source.xmax, source.ymin + source.ymax]) / 2
        centre_t = np.array([target.xmin + target.xmax, target.ymin + target.ymax]) / 2
        return cls(scale, time_scale, tuple(float(v) for v in centre_t - scale * centre_s))

    @property
    def rotation(self) -> np.ndarray:
        """R(angle), 2 x 2."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    def to_arena(self, xy: np.ndarray) -> np.ndarray:
        """Arena points X (..., 2) of flow points x (..., 2)."""
        return np.asarray(self.offset) + self.length_scale * as_points(xy) @ self.rotation.T

    def to_flow(self, xy: np.ndarray) -> np.ndarray:
        """Flow points x (..., 2) of arena points X (..., 2)."""
        return ((as_points(xy) - np.asarray(self.offset)) @ self.rotation) / self.length_scale

    def map_box(self, box: Box) -> Box:
        """The arena's axis-aligned bounding box of a flow-frame box."""
        corners = np.array([[box.xmin, box.ymin], [box.xmax, box.ymin],
                            [box.xmin, box.ymax], [box.xmax, box.ymax]])
        mapped = self.to_arena(corners)
        lo, hi = mapped.min(axis=0), mapped.max(axis=0)
        return Box(float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))

    def packed(self) -> np.ndarray:
        """[L, T, offset_x, offset_y, cos(angle), sin(angle)] for compiled kernels."""
        return np.array([self.length_scale, self.time_scale, *self.offset,
                         math.cos(self.angle), math.sin(self.angle)])


class MappedCurve(AnalyticCurve):
    """A flow-frame curve seen in the arena: gamma_arena(X) = gamma(to_flow(X)).

    The sign convention is the inner curve's; gamma keeps its flow-frame values
    (a signed distance becomes a distance in flow units).
    """

    def __init__(self, curve: AnalyticCurve, transform: ArenaTransform, window: Box):
        self.curve, self.transform, self.window = curve, transform, window

    def gamma(self, xy: np.ndarray) -> np.ndarray:
        return self.curve.gamma(self.transform.to_flow(xy))

    def grad(self, xy: np.ndarray) -> np.ndarray:
        tr = self.transform
        return self.curve.grad(tr.to_flow(xy)) @ tr.rotation.T / tr.length_scale

    def hessian(self, xy: np.ndarray) -> np.ndarray:
        tr = self.transform
        rot = tr.rotation
        return rot @ self.curve.hessian(tr.to_flow(xy)) @ rot.T / tr.length_scale**2

    def _sample(self, n: int) -> np.ndarray:
        return self.transform.to_arena(self.curve.polyline(n))


_SCALED: dict = {}
_REVERSED: dict = {}


def _scaled_kernel(inner):
    if inner not in _SCALED:

        @njit_by_content
        def kernel(t, x, y, p):
            length, time, c, s = p[0], p[1], p[4], p[5]
            dx, dy = x - p[2], y - p[3]
            u, v = inner(t / time, (c * dx + s * dy) / length, (c * dy - s * dx) / length, p[6:])
            k = length / time
            return k * (c * u - s * v), k * (s * u + c * v)

        _SCALED[inner] = kernel
    return _SCALED[inner]


def _reversed_kernel(inner):
    if inner not in _REVERSED:

        @njit_by_content
        def kernel(t, x, y, p):
            u, v = inner(-t, x, y, p)
            return -u, -v

        _REVERSED[inner] = kernel
    return _REVERSED[inner]


class ScaledFlow(Flow):
    """``flow`` mapped into the arena by ``transform`` (convention in the module docstring).

    Compiled kernel parameters: ``transform.packed()`` followed by the inner ones.
    """

    slug = "scaled"

    def __init__(self, flow: Flow, transform: ArenaTransform):
        self.flow, self.transform = flow, transform
        self.params = transform
        self._domain = transform.map_box(flow.domain)

    @property
    def domain(self) -> Box:
        return self._domain

    @property
    def steady(self) -> bool:
        return self.flow.steady

    @property
    def time_span(self) -> tuple[float, float]:
        lo, hi = self.flow.time_span
        return lo * self.transform.time_scale, hi * self.transform.time_scale

    def velocity(self, t: float | np.ndarray, xy: np.ndarray) -> np.ndarray:
        tr = self.transform
        uv = self.flow.velocity(np.asarray(t, dtype=float) / tr.time_scale, tr.to_flow(xy))
        return (tr.length_scale / tr.time_scale) * uv @ tr.rotation.T

    def jacobian(self, t: float | np.ndarray, xy: np.ndarray, h: float | None = None) -> np.ndarray:
        """(1 / T) R J R^T; ``h`` (arena units) is passed on in flow units."""
        tr = self.transform
        inner_h = None if h is None else h / tr.length_scale
        jac = self.flow.jacobian(np.asarray(t, dtype=float) / tr.time_scale, tr.to_flow(xy),
                                 inner_h)
        return tr.rotation @ jac @ tr.rotation.T / tr.time_scale

    def compiled(self) -> CompiledFlow | None:
        inner = self.flow.compiled()
        if inner is None:
            return None
        p = np.concatenate([self.transform.packed(), inner.params])
        return CompiledFlow(_scaled_kernel(inner.kernel), p)

    def analytic_boundary(self, stable: bool = True) -> AnalyticCurve | None:
        """The inner flow's curve composed with the inverse map (``MappedCurve``)."""
        curve = self.flow.analytic_boundary(stable)
        return None if curve is None else MappedCurve(curve, self.transform, self.domain)


class TimeReversed(Flow):
    """u_rev(x, t) = -u(x, -t): the unstable manifold B_U of ``flow`` is the stable
    manifold of this one (paper Sec. II), so ``analytic_boundary`` swaps them."""

    slug = "time-reversed"

    def __init__(self, flow: Flow):
        self.flow = flow
        self.params = flow.params

    @property
    def domain(self) -> Box:
        return self.flow.domain

    @property
    def steady(self) -> bool:
        return self.flow.steady

    @property
    def time_span(self) -> tuple[float, float]:
        lo, hi = self.flow.time_span
        return -hi, -lo

    def velocity(self, t: float | np.ndarray, xy: np.ndarray) -> np.ndarray:
        return -self.flow.velocity(-np.asarray(t, dtype=float), xy)

    def jacobian(self, t: float | np.ndarray, xy: np.ndarray, h: float | None = None) -> np.ndarray:
        return -self.flow.jacobian(-np.asarray(t, dtype=float), xy, h)

    def compiled(self) -> CompiledFlow | None:
        inner = self.flow.compiled()
        if inner is None:
            return None
        return CompiledFlow(_reversed_kernel(inner.kernel), inner.params)

    def analytic_boundary(self, stable: bool = True) -> AnalyticCurve | None:
        return self.flow.analytic_boundary(not stable)
