"""Analytic boundaries: signed functions gamma whose zero set is a flow's manifold.

An ``AnalyticCurve`` (the contract, in ``testbed.flows.base``) is the exact ground truth of a
flow that has one (the saddle's lines, the boundary flows' gamma of docs/paper-readings.md
P10), and the "gamma object" a ``BoundaryFlow`` is built from. Sign conventions are stated
per curve; ``polyline`` samples the curve inside its window, in order along it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from testbed.flows._kernels import as_points, jit, stack_matrix, stack_vector
from testbed.flows.base import AnalyticCurve, Box, FlowError

__all__ = ["KernelCurve", "LineCurve", "SineCurve", "StarCurve"]


class KernelCurve(AnalyticCurve):
    """A curve whose gamma, gradient and Hessian come from one shared formula.

    Subclasses set ``terms_fn(x, y, p) -> (g, gx, gy, gxx, gxy, gyy)`` (a
    staticmethod written with numpy ufuncs, also compiled by numba) and ``p``.
    """

    terms_fn: Callable
    p: np.ndarray

    def _terms(self, xy: np.ndarray) -> tuple[tuple[int, ...], tuple]:
        xy = as_points(xy)
        return xy.shape[:-1], self.terms_fn(xy[..., 0], xy[..., 1], self.p)

    def gamma(self, xy: np.ndarray) -> np.ndarray:
        shape, terms = self._terms(xy)
        return np.broadcast_to(terms[0], shape).copy()

    def grad(self, xy: np.ndarray) -> np.ndarray:
        shape, terms = self._terms(xy)
        return stack_vector(shape, terms[1], terms[2])

    def hessian(self, xy: np.ndarray) -> np.ndarray:
        shape, (_, _, _, gxx, gxy, gyy) = self._terms(xy)
        return stack_matrix(shape, gxx, gxy, gxy, gyy)

    def terms_kernel(self) -> tuple[Callable, np.ndarray]:
        return jit(type(self).terms_fn), self.p


def _line_terms(x, y, p):
    nx, ny = p[2], p[3]
    return nx * (x - p[0]) + ny * (y - p[1]), nx, ny, 0.0, 0.0, 0.0


class LineCurve(KernelCurve):
    """The straight line through ``point`` with unit ``normal``: gamma = n . (x - point).

    gamma is the signed distance, positive on the side the normal points to.
    """

    terms_fn = staticmethod(_line_terms)

    def __init__(self, point: tuple[float, float], normal: tuple[float, float], window: Box):
        normal = np.asarray(normal, dtype=float)
        norm = float(np.hypot(*normal))
        if not norm > 0:
            raise FlowError(f"a line needs a nonzero normal, got {tuple(normal)}")
        self.point = np.asarray(point, dtype=float)
        self.normal = normal / norm
        self.window = window
        self.p = np.array([*self.point, *self.normal])

    def _sample(self, n: int) -> np.ndarray:
        direction = np.array([-self.normal[1], self.normal[0]])
        lo, hi = -np.inf, np.inf
        bounds = ((self.window.xmin, self.window.xmax), (self.window.ymin, self.window.ymax))
        for axis, (a, b) in enumerate(bounds):
            if direction[axis] != 0:
                s1 = (a - self.point[axis]) / direction[axis]
                s2 = (b - self.point[axis]) / direction[axis]
                lo, hi = max(lo, min(s1, s2)), min(hi, max(s1, s2))
        if not lo < hi:
            raise FlowError(f"the line through {tuple(self.point)} misses the window {self.window}")
        s = np.linspace(lo, hi, n)
        return self.point + s[:, None] * direction


def _sine_terms(x, y, p):
    y0, amplitude, k, x_phase = p[0], p[1], p[2], p[3]
    phase = k * (x - x_phase)
    sin, cos = np.sin(phase), np.cos(phase)
    g = (y - y0) - amplitude * sin
    return g, -amplitude * k * cos, 1.0, amplitude * k * k * sin, 0.0, 0.0


class SineCurve(KernelCurve):
    """gamma = (y - y0) - A sin(2 pi (x - x_phase) / wavelength) (docs/paper-readings.md P10).

    gamma > 0 above the curve. ``polyline`` spans the window's x range.
    """

    terms_fn = staticmethod(_sine_terms)

    def __init__(
        self, y0: float, amplitude: float, wavelength: float, x_phase: float, window: Box
    ):
        self.y0, self.amplitude, self.wavelength, self.x_phase = y0, amplitude, wavelength, x_phase
        self.window = window
        self.p = np.array([y0, amplitude, 2 * np.pi / wavelength, x_phase], dtype=float)

    def _sample(self, n: int) -> np.ndarray:
        x = np.linspace(self.window.xmin, self.window.xmax, n)
        y = self.y0 + self.amplitude * np.sin(self.p[2] * (x - self.x_phase))
        return np.stack([x, y], axis=-1)


def _star_terms(x, y, p):
    cx, cy, radius, amplitude, lobes, core = p[0], p[1], p[2], p[3], p[4], p[5]
    dx, dy = x - cx, y - cy
    r = np.sqrt(dx * dx + dy * dy)
    theta = np.arctan2(dy, dx)
    c, s = np.cos(theta), np.sin(theta)
    # Inside the core disc the 1/r factors of the polar derivatives are frozen at
    # 1/core: gamma stays exact and every term stays finite at the centre.
    inv = 1.0 / np.maximum(r, core)
    h1 = radius * amplitude * lobes * np.sin(lobes * theta)
    h2 = radius * amplitude * lobes * lobes * np.cos(lobes * theta)
    g = r - radius * (1.0 + amplitude * np.cos(lobes * theta))
    gx = c - h1 * s * inv
    gy = s + h1 * c * inv
    gxx = (s * s + (h2 * s * s + 2.0 * h1 * c * s) * inv) * inv
    gxy = (-c * s - (h2 * c * s + h1 * (c * c - s * s)) * inv) * inv
    gyy = (c * c + (h2 * c * c - 2.0 * h1 * c * s) * inv) * inv
    return g, gx, gy, gxx, gxy, gyy


class StarCurve(KernelCurve):
    """gamma = r - R (1 + c cos(n theta)) about (cx, cy) (docs/paper-readings.md P10).

    gamma > 0 outside the star. The polar gradient has a 1/r singularity at the
    centre: within ``core`` (default 1e-6 R) of it the 1/r factors are held at
    1/core, so gamma, grad and Hessian are finite everywhere (never NaN) and
    exact for r >= core. ``polyline`` is closed (first point repeated last).
    """

    terms_fn = staticmethod(_star_terms)

    def __init__(
        self,
        centre: tuple[float, float],
        radius: float,
        amplitude: float,
        lobes: int,
        window: Box,
        core: float | None = None,
    ):
        if not (radius > 0 and 0 <= amplitude < 1):
            raise FlowError(f"a star needs radius > 0 and 0 <= amplitude < 1, got {radius}, "
                            f"{amplitude}")
        self.centre = np.asarray(centre, dtype=float)
        self.radius, self.amplitude, self.lobes = radius, amplitude, lobes
        self.core = 1e-6 * radius if core is None else core
        self.window = window
        self.p = np.array([*self.centre, radius, amplitude, lobes, self.core], dtype=float)

    def _sample(self, n: int) -> np.ndarray:
        theta = np.linspace(0.0, 2 * np.pi, n)
        r = self.radius * (1 + self.amplitude * np.cos(self.lobes * theta))
        xy = self.centre + r[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
        xy[-1] = xy[0]
        return xy
