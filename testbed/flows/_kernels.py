"""One velocity formula for numpy and numba: the machinery behind the analytic flows.

An analytic flow writes its velocity once as ``fn(t, x, y, p) -> (u, v)`` using
only numpy ufuncs and indexing of the float64 parameter vector ``p``. The same
function then runs on arrays (``Flow.velocity``) and, compiled by numba, on
scalars (``Flow.compiled``), so the two cannot drift apart.
"""

from __future__ import annotations

import functools
from abc import abstractmethod
from collections.abc import Callable

import numba
import numpy as np

from testbed.flows.base import CompiledFlow, Flow, FlowError


def as_points(xy: np.ndarray) -> np.ndarray:
    """``xy`` as a float array of shape (..., 2), or FlowError."""
    xy = np.asarray(xy, dtype=float)
    if xy.ndim == 0 or xy.shape[-1] != 2:
        raise FlowError(f"points must have shape (..., 2), got shape {xy.shape}")
    return xy


def leading_shape(t: float | np.ndarray, xy: np.ndarray) -> tuple[int, ...]:
    """The shape that time ``t`` and the points' leading axes broadcast to."""
    try:
        return np.broadcast_shapes(np.shape(t), xy.shape[:-1])
    except ValueError:
        raise FlowError(
            f"time of shape {np.shape(t)} does not broadcast against points of shape {xy.shape}"
        ) from None


def stack_vector(shape: tuple[int, ...], u, v) -> np.ndarray:
    """Components broadcast to ``shape`` and stacked to (..., 2)."""
    return np.stack([np.broadcast_to(u, shape), np.broadcast_to(v, shape)], axis=-1)


def stack_matrix(shape: tuple[int, ...], ux, uy, vx, vy) -> np.ndarray:
    """Jacobian entries du/dx, du/dy, dv/dx, dv/dy stacked to (..., 2, 2)."""
    return np.stack([stack_vector(shape, ux, uy), stack_vector(shape, vx, vy)], axis=-2)


@functools.cache
def jit(fn: Callable) -> Callable:
    """``fn`` compiled by numba once per process (and cached on disk)."""
    return numba.njit(cache=True)(fn)


class KernelFlow(Flow):
    """A flow given by a shared formula ``velocity_fn(t, x, y, p) -> (u, v)``.

    Subclasses set ``velocity_fn`` and ``jacobian_fn`` (``-> (ux, uy, vx, vy)``,
    analytic) as staticmethods and return their packed parameters from ``packed``.
    """

    velocity_fn: Callable
    jacobian_fn: Callable

    @abstractmethod
    def packed(self) -> np.ndarray:
        """The float64 parameter vector ``p`` of the shared formulas."""

    def velocity(self, t: float | np.ndarray, xy: np.ndarray) -> np.ndarray:
        xy = as_points(xy)
        shape = leading_shape(t, xy)
        t = np.asarray(t, dtype=float)
        return stack_vector(shape, *self.velocity_fn(t, xy[..., 0], xy[..., 1], self.packed()))

    def jacobian(self, t: float | np.ndarray, xy: np.ndarray, h: float | None = None) -> np.ndarray:
        """The analytic du_i/dx_j (..., 2, 2); ``h`` is ignored (no differencing)."""
        xy = as_points(xy)
        shape = leading_shape(t, xy)
        t = np.asarray(t, dtype=float)
        return stack_matrix(shape, *self.jacobian_fn(t, xy[..., 0], xy[..., 1], self.packed()))

    def compiled(self) -> CompiledFlow:
        return CompiledFlow(jit(type(self).velocity_fn), self.packed())
