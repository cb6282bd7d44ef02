"""One velocity formula for numpy and numba: the machinery behind the analytic flows.

An analytic flow writes its velocity once as ``fn(t, x, y, p) -> (u, v)`` using
only numpy ufuncs and indexing of the float64 parameter vector ``p``. The same
function then runs on arrays (``Flow.velocity``) and, compiled by numba, on
scalars (``Flow.compiled``), so the two cannot drift apart. The ground truth's
lock-step loops compile it once more (``lanes``): inlined, with sin and cos from a
branch-free polynomial that LLVM vectorizes over particles (numba's own call libm one
value at a time, 10x slower on this machine's AVX2 cores).
"""

from __future__ import annotations

import functools
import types
from abc import abstractmethod
from collections.abc import Callable

import numba
import numpy as np

from testbed.flows.base import CompiledFlow, Flow, FlowError
from testbed.flows.compiled import cached_jit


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
    """``fn`` compiled by numba once per process (and cached on disk, ``cached_jit``)."""
    return cached_jit(fn)


# fdlibm's pi/2 in three parts (Cody-Waite reduction) and its k_sin.c / k_cos.c minimax
# polynomials on [-pi/4, pi/4].
_PIO2 = (1.57079632673412561417e+00, 6.07710050630396597660e-11, 2.02226624871116645580e-21)
_S = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
      2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_C = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
      -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)


@numba.njit(inline="always", error_model="numpy")
def sincos(x):
    """(sin x, cos x) in float64, within 2.3e-16 of libm for |x| < 1e5, without branches:
    x = k pi/2 + r, polynomials in r, the quadrant k mod 4 picks and signs them."""
    k = np.rint(x * (2.0 / np.pi))
    r = ((x - k * _PIO2[0]) - k * _PIO2[1]) - k * _PIO2[2]
    z = r * r
    s = r + r * z * (_S[0] + z * (_S[1] + z * (_S[2] + z * (_S[3] + z * (_S[4] + z * _S[5])))))
    c = 1.0 - 0.5 * z + z * z * (
        _C[0] + z * (_C[1] + z * (_C[2] + z * (_C[3] + z * (_C[4] + z * _C[5])))))
    q = k - 4.0 * np.floor(0.25 * k)
    odd = (q == 1.0) | (q == 3.0)
    sin = c if odd else s
    cos = s if odd else c
    return (-sin if q >= 2.0 else sin), (-cos if (q == 1.0) | (q == 2.0) else cos)


@numba.njit(inline="always", error_model="numpy")
def _lane_sin(x):
    return sincos(x)[0]


@numba.njit(inline="always", error_model="numpy")
def _lane_cos(x):
    return sincos(x)[1]


class _LaneNumpy(types.ModuleType):
    """numpy as the formulas see it in ``lanes``: sin and cos are ``sincos``'s."""

    sin = _lane_sin
    cos = _lane_cos

    def __getattr__(self, name):
        return getattr(np, name)


_LANE_NUMPY = _LaneNumpy("numpy")


@functools.cache
def lanes(fn: Callable) -> Callable:
    """``fn`` compiled to be inlined into a loop over particles, ``np.sin`` / ``np.cos``
    read as ``sincos`` so that the loop vectorizes; the same source as ``jit(fn)``."""
    scope = dict(fn.__globals__, np=_LANE_NUMPY)
    clone = types.FunctionType(fn.__code__, scope, fn.__name__, fn.__defaults__, fn.__closure__)
    return numba.njit(inline="always", error_model="numpy")(clone)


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

    def compiled(self, inline: bool = False) -> CompiledFlow:
        """The kernel ``jit(velocity_fn)``; ``inline``: ``lanes(velocity_fn)``, for loops
        that run many particles in lock-step (its sin and cos differ from libm's by 2e-16)."""
        fn = type(self).velocity_fn
        return CompiledFlow(lanes(fn) if inline else jit(fn), self.packed())
