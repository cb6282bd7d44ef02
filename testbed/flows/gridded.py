"""A velocity field given on a regular grid in an ``.npz`` file, interpolated trilinearly.

File layout (what ``sample_grid`` writes and ``GriddedFlow`` reads):

- ``t`` (nt,): sample times, strictly increasing and uniform; nt = 1 makes a
  steady field, valid at every time;
- ``x`` (nx,), ``y`` (ny,): node coordinates, strictly increasing and uniform,
  nx, ny >= 2;
- ``u``, ``v`` (nt, ny, nx): the velocity components at (t[k], y[j], x[i]).

Interpolation is linear in x, y and t (bilinear in space for nt = 1), exact
at the nodes. Outside the grid (space, or time when nt > 1) the checked
Python API either raises FlowError (``extrapolate="error"``, naming the
coordinate and the span) or holds the nearest edge value
(``extrapolate="clamp"``). The compiled kernel cannot raise: it always clamps,
and it returns NaN for NaN inputs.
"""

from __future__ import annotations

import os
import typing
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numba
import numpy as np

from testbed.flows._kernels import as_points, leading_shape, stack_matrix, stack_vector
from testbed.flows.base import Box, CompiledFlow, Flow, FlowError

__all__ = ["EXTRAPOLATE", "GriddedFlow", "GriddedParams", "sample_grid"]

Extrapolate = Literal["error", "clamp"]
EXTRAPOLATE = typing.get_args(Extrapolate)
"""What the Python API does outside the grid."""

_HEADER = 9
"""Packed parameters: [nt, ny, nx, t0, dt, y0, dy, x0, dx, u.ravel(), v.ravel()]."""

_UNIFORM_RTOL = 1e-8
_EDGE_RTOL = 1e-9
"""Points this close to the edge (relative to the span) count as inside."""


@dataclass(frozen=True)
class GriddedParams:
    """``path`` of the .npz file and the ``extrapolate`` policy (one of EXTRAPOLATE). A scenario
    resolves a ``"data_file"`` field against the file that names it and records its sha256
    (``testbed.settings.scenario``)."""

    path: str = field(metadata={"data_file": True})
    extrapolate: Extrapolate = "error"


@numba.njit(cache=True)
def _locate(q, q0, dq, n):
    """Lower and upper node and weight of coordinate ``q`` on a uniform axis, clamped."""
    if n == 1:
        return 0, 0, 0.0
    s = (q - q0) / dq
    if s <= 0.0:
        return 0, 1, 0.0
    if s >= n - 1:
        return n - 2, n - 1, 1.0
    i = int(s)
    return i, i + 1, s - i


@numba.njit(cache=True)
def _layer(p, base, ny, nx, it, iy0, iy1, wy, ix0, ix1, wx):
    """Bilinear value and x, y slopes of one time layer of the component at ``base``."""
    row0 = base + (it * ny + iy0) * nx
    row1 = base + (it * ny + iy1) * nx
    f00, f01, f10, f11 = p[row0 + ix0], p[row0 + ix1], p[row1 + ix0], p[row1 + ix1]
    value = (1.0 - wy) * ((1.0 - wx) * f00 + wx * f01) + wy * ((1.0 - wx) * f10 + wx * f11)
    ddx = ((1.0 - wy) * (f01 - f00) + wy * (f11 - f10)) / p[8]
    ddy = ((1.0 - wx) * (f10 - f00) + wx * (f11 - f01)) / p[6]
    return value, ddx, ddy


@numba.njit(cache=True)
def _component(p, base, ny, nx, it0, it1, wt, iy0, iy1, wy, ix0, ix1, wx):
    """Value and x, y slopes of the component at ``base``, linear between two time layers."""
    a = _layer(p, base, ny, nx, it0, iy0, iy1, wy, ix0, ix1, wx)
    b = _layer(p, base, ny, nx, it1, iy0, iy1, wy, ix0, ix1, wx)
    return (
        (1.0 - wt) * a[0] + wt * b[0],
        (1.0 - wt) * a[1] + wt * b[1],
        (1.0 - wt) * a[2] + wt * b[2],
    )


@numba.njit(cache=True)
def _interpolate(t, x, y, p):
    """(u, du/dx, du/dy, v, dv/dx, dv/dy) of the trilinear interpolant, clamped."""
    nt, ny, nx = int(p[0]), int(p[1]), int(p[2])
    it0, it1, wt = _locate(t, p[3], p[4], nt)
    iy0, iy1, wy = _locate(y, p[5], p[6], ny)
    ix0, ix1, wx = _locate(x, p[7], p[8], nx)
    u = _component(p, _HEADER, ny, nx, it0, it1, wt, iy0, iy1, wy, ix0, ix1, wx)
    v = _component(p, _HEADER + nt * ny * nx, ny, nx, it0, it1, wt, iy0, iy1, wy, ix0, ix1, wx)
    return u[0], u[1], u[2], v[0], v[1], v[2]


@numba.njit(cache=True)
def gridded_kernel(t, x, y, p):
    """The compiled velocity: clamps outside the grid, NaN in -> NaN out."""
    if x != x or y != y or (p[0] > 1 and t != t):
        return np.nan, np.nan
    u, _, _, v, _, _ = _interpolate(t, x, y, p)
    return u, v


@numba.njit(cache=True)
def _interpolate_many(t, x, y, p):
    out = np.empty((t.size, 6))
    for i in range(t.size):
        if x[i] != x[i] or y[i] != y[i] or (p[0] > 1 and t[i] != t[i]):
            out[i, :] = np.nan
        else:
            terms = _interpolate(t[i], x[i], y[i], p)
            for k in range(6):
                out[i, k] = terms[k]
    return out


def _fail(path, message: str) -> FlowError:
    return FlowError(f"gridded flow {path}: {message}")


def _read(path: str) -> dict[str, np.ndarray]:
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise _fail(path, f"cannot read the file ({err})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise _fail(path, "not an .npz archive of named arrays (t, x, y, u, v)")
    with data:
        try:
            return {key: np.asarray(data[key]) for key in data.files}
        except (OSError, ValueError, zipfile.BadZipFile) as err:
            raise _fail(path, f"cannot read the arrays ({err})") from None


def _axis(path, arrays: dict, key: str, minimum: int) -> np.ndarray:
    axis = arrays[key]
    if axis.ndim != 1 or axis.size < minimum or not np.issubdtype(axis.dtype, np.number):
        raise _fail(path, f"'{key}' must be a 1-D numeric array of at least {minimum} "
                          f"value(s), got dtype {axis.dtype} shape {axis.shape}")
    axis = axis.astype(float)
    if not np.all(np.isfinite(axis)):
        raise _fail(path, f"'{key}' has non-finite values")
    steps = np.diff(axis)
    if np.any(steps <= 0):
        raise _fail(path, f"'{key}' must be strictly increasing")
    if steps.size and np.ptp(steps) > _UNIFORM_RTOL * steps.mean():
        raise _fail(path, f"'{key}' must be uniformly spaced (steps range "
                          f"{steps.min():.6g} .. {steps.max():.6g})")
    return axis


class GriddedFlow(Flow):
    """Trilinear interpolation of a gridded (t, y, x) velocity file (see the module docstring)."""

    slug = "gridded"
    Params = GriddedParams

    def __init__(self, params: GriddedParams):
        self.params = params
        path = params.path
        arrays = _read(path)
        missing = [key for key in ("t", "x", "y", "u", "v") if key not in arrays]
        if missing:
            raise _fail(path, f"missing array(s) {', '.join(missing)}; needed: t (nt,), "
                              f"x (nx,), y (ny,), u and v (nt, ny, nx)")
        self.t = _axis(path, arrays, "t", 1)
        self.x = _axis(path, arrays, "x", 2)
        self.y = _axis(path, arrays, "y", 2)
        shape = (self.t.size, self.y.size, self.x.size)
        components = []
        for key in ("u", "v"):
            c = arrays[key]
            if c.shape != shape or not np.issubdtype(c.dtype, np.number):
                raise _fail(path, f"'{key}' must be numeric of shape (nt, ny, nx) = {shape}, "
                                  f"got dtype {c.dtype} shape {c.shape}")
            if np.any(np.isinf(c)):
                raise _fail(path, f"'{key}' has infinite values (NaN marks a no-go cell)")
            components.append(c.astype(float).ravel())
        dt = (self.t[-1] - self.t[0]) / (self.t.size - 1) if self.t.size > 1 else 1.0
        dy = (self.y[-1] - self.y[0]) / (self.y.size - 1)
        dx = (self.x[-1] - self.x[0]) / (self.x.size - 1)
        header = [*shape, self.t[0], dt, self.y[0], dy, self.x[0], dx]
        self._p = np.concatenate([np.array(header, dtype=float), *components])
        self._domain = Box(float(self.x[0]), float(self.x[-1]), float(self.y[0]), float(self.y[-1]))

    @property
    def domain(self) -> Box:
        return self._domain

    @property
    def steady(self) -> bool:
        return self.t.size == 1

    @property
    def time_span(self) -> tuple[float, float]:
        """First and last sample time (equal for a steady field, valid at any time)."""
        return float(self.t[0]), float(self.t[-1])

    def _check(self, t: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
        spans = [("x", x, self.x), ("y", y, self.y)]
        if not self.steady:
            spans.append(("t", t, self.t))
        for name, values, axis in spans:
            lo, hi = axis[0], axis[-1]
            tol = _EDGE_RTOL * (hi - lo)
            outside = (values < lo - tol) | (values > hi + tol)
            if np.any(outside):
                first = values[outside].flat[0]
                raise _fail(self.params.path,
                            f"{name} = {first:.6g} is outside the grid's {name} span "
                            f"[{lo:.6g}, {hi:.6g}] ({np.count_nonzero(outside)} of {values.size} "
                            f"point(s)); extrapolate='clamp' holds the edge values instead")

    def _evaluate(self, t, xy) -> tuple[tuple[int, ...], np.ndarray]:
        xy = as_points(xy)
        shape = leading_shape(t, xy)
        tt, x, y = (np.ascontiguousarray(np.broadcast_to(a, shape), dtype=float)
                    for a in (t, xy[..., 0], xy[..., 1]))
        if self.params.extrapolate == "error":
            self._check(tt, x, y)
        return shape, _interpolate_many(tt.ravel(), x.ravel(), y.ravel(), self._p)

    def velocity(self, t: float | np.ndarray, xy: np.ndarray) -> np.ndarray:
        shape, out = self._evaluate(t, xy)
        return stack_vector(shape, out[:, 0].reshape(shape), out[:, 3].reshape(shape))

    def jacobian(self, t: float | np.ndarray, xy: np.ndarray, h: float | None = None) -> np.ndarray:
        """Exact derivatives of the interpolant (..., 2, 2), the cell's slopes; ``h`` is ignored.

        On a cell face the slopes of the cell above are taken; outside the grid
        (clamp) the edge cell's.
        """
        shape, out = self._evaluate(t, xy)
        return stack_matrix(shape, *(out[:, k].reshape(shape) for k in (1, 2, 4, 5)))

    def compiled(self) -> CompiledFlow:
        """``gridded_kernel``: it clamps outside the grid; the Python API is the checked one."""
        return CompiledFlow(gridded_kernel, self._p)


def _sample_axis(values, lo: float, hi: float) -> np.ndarray:
    if np.ndim(values) == 0:
        return np.linspace(lo, hi, int(values))
    return np.asarray(values, dtype=float)


def sample_grid(
    flow: Flow,
    path: str | os.PathLike,
    x: int | np.ndarray,
    y: int | np.ndarray,
    t: np.ndarray | None = None,
) -> Path:
    """Sample ``flow`` on a (t, y, x) grid and write the .npz that GriddedFlow reads.

    ``x`` and ``y`` are node coordinates, or node counts spanning ``flow.domain``;
    ``t`` the sample times (None for a steady flow: one layer at t = 0). Returns
    the written path (numpy appends ``.npz`` when missing).
    """
    box = flow.domain
    xs = _sample_axis(x, box.xmin, box.xmax)
    ys = _sample_axis(y, box.ymin, box.ymax)
    if t is None:
        if not flow.steady:
            raise FlowError(f"{flow.slug} is unsteady: sample_grid needs sample times t")
        t = np.zeros(1)
    ts = np.atleast_1d(np.asarray(t, dtype=float))
    tt, yy, xx = np.meshgrid(ts, ys, xs, indexing="ij")
    uv = flow.velocity(tt, np.stack([xx, yy], axis=-1))
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    np.savez_compressed(path, t=ts, x=xs, y=ys, u=uv[..., 0], v=uv[..., 1])
    return path
