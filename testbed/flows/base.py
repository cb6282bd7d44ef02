"""The flow contract shared by every velocity field of the testbed, and the contract of the
exact boundary a flow may know.

A flow is the virtual current of docs/design.md: ``velocity(t, xy)`` for points of
shape (..., 2) and a time that broadcasts against the points' leading shape.
Noise is never part of a flow (docs/paper-readings.md P9): simulators and probes add it.
``analytic_boundary`` gives an ``AnalyticCurve`` (the curves are in ``testbed.flows.curves``).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from testbed.errors import InputError

__all__ = ["Box", "Flow", "FlowError", "CompiledFlow", "AnalyticCurve"]


class FlowError(InputError):
    """A bad flow parameter or a query outside what a flow can answer (docs/design.md "Errors")."""


@dataclass(frozen=True)
class Box:
    """An axis-aligned rectangle [xmin, xmax] x [ymin, ymax]."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float

    def __post_init__(self) -> None:
        if not (self.xmin < self.xmax and self.ymin < self.ymax):
            raise FlowError(f"empty box {self}")

    @property
    def width(self) -> float:
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        return self.ymax - self.ymin

    def contains(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Boolean mask of shape (...) for points (..., 2), shrunk by ``margin``."""
        xy = np.asarray(xy, dtype=float)
        return (
            (xy[..., 0] >= self.xmin + margin)
            & (xy[..., 0] <= self.xmax - margin)
            & (xy[..., 1] >= self.ymin + margin)
            & (xy[..., 1] <= self.ymax - margin)
        )

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.xmin, self.xmax, self.ymin, self.ymax)


@dataclass(frozen=True)
class CompiledFlow:
    """A numba-compiled velocity kernel with its packed parameters.

    ``kernel(t, x, y, params) -> (u, v)`` is an ``@numba.njit`` function of
    scalars and a float64 parameter vector; ground truth and the kinematic
    integrator call it from compiled loops.
    """

    kernel: Any
    params: np.ndarray


class Flow(ABC):
    """A 2-D velocity field u(x, t).

    Subclasses set ``slug`` (the stable CLI name), hold their parameters in a
    frozen dataclass ``params``, and implement ``velocity``. ``jacobian``
    defaults to central differences; analytic flows override it.
    """

    slug: ClassVar[str]
    params: Any

    @property
    @abstractmethod
    def domain(self) -> Box:
        """Where the flow is defined (for unbounded flows, a useful window)."""

    @property
    @abstractmethod
    def steady(self) -> bool:
        """True when the velocity does not depend on time."""

    @abstractmethod
    def velocity(self, t: float | np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Velocity of shape (..., 2) at points ``xy`` (..., 2) and time ``t``."""

    def jacobian(self, t: float | np.ndarray, xy: np.ndarray, h: float | None = None) -> np.ndarray:
        """du_i/dx_j of shape (..., 2, 2) by second-order central differences."""
        xy = np.asarray(xy, dtype=float)
        if h is None:
            h = 1e-6 * max(self.domain.width, self.domain.height)
        cols = []
        for j in range(2):
            step = np.zeros(2)
            step[j] = h
            cols.append((self.velocity(t, xy + step) - self.velocity(t, xy - step)) / (2 * h))
        return np.stack(cols, axis=-1)

    @property
    def time_span(self) -> tuple[float, float]:
        """The times at which the flow has values: every time (an analytic flow, a steady
        grid) unless it is data over a time span (an unsteady gridded flow)."""
        return (-math.inf, math.inf)

    def compiled(self) -> CompiledFlow | None:
        """The numba kernel of this flow, or None when it has none."""
        return None

    def analytic_boundary(self, stable: bool = True) -> AnalyticCurve | None:
        """The exact stable (or unstable) manifold as a curve, or None when none is known."""
        return None


class AnalyticCurve(ABC):
    """A curve gamma(x, y) = 0 with gamma signed, its gradient and Hessian.

    ``window`` is the box in which ``polyline`` samples the curve.
    """

    window: Box

    @abstractmethod
    def gamma(self, xy: np.ndarray) -> np.ndarray:
        """Signed gamma of shape (...) at points (..., 2); zero on the curve."""

    @abstractmethod
    def grad(self, xy: np.ndarray) -> np.ndarray:
        """grad gamma of shape (..., 2)."""

    @abstractmethod
    def hessian(self, xy: np.ndarray) -> np.ndarray:
        """Second derivatives of gamma of shape (..., 2, 2)."""

    @abstractmethod
    def _sample(self, n: int) -> np.ndarray:
        """``n`` points on the curve in order along it (closed curves repeat the first)."""

    def polyline(self, n: int = 200) -> np.ndarray:
        """(n, 2) points on the curve, ordered along it, inside ``window`` if the curve is.

        Lines are clipped to the window; a sine spans the window's x range and a
        star is sampled whole, so either leaves the window only where the curve does.
        """
        if int(n) != n or n < 2:
            raise FlowError(f"polyline needs an integer n >= 2 points, got {n!r}")
        return self._sample(int(n))

    def terms_kernel(self) -> tuple[Callable, np.ndarray] | None:
        """A numba ``terms(x, y, p) -> (g, gx, gy, gxx, gxy, gyy)`` and its ``p``, or None."""
        return None
