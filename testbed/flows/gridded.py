"""A velocity field given on a regular grid, read from a file and interpolated trilinearly.

The file (``GriddedParams.path``) is read into one in-memory ``testbed.flows.data.Grid`` by the
reader of its ``format`` (``"auto"``: by the name, ``.nc``/``.nc4``/``.cdf`` NetCDF, a glob
pattern or ``.txt``/``.dat``/``.vec`` PIV, any other ``.npz``):

- ``.npz`` (``testbed.flows.data.npz``, what ``sample_grid`` writes): arrays ``t`` (nt,), ``x``
  (nx,), ``y`` (ny,), ``u``, ``v`` (nt, ny, nx), in the flow's own units;
- NetCDF (``testbed.flows.data.netcdf``): CF velocity, lon/lat or x/y, CF times, depth levels,
  read lazily, in metres, seconds and m/s;
- PIV (``testbed.flows.data.piv``): OpenPIV-style text files, one per frame, ``frame_interval``
  apart.

``region`` [xmin, xmax, ymin, ymax] (the file's coordinates) and ``time_window`` [t0, t1] (the
file's times; NetCDF: seconds, see its reader) keep the nodes that cover them; a NetCDF file is
cut before it is read. ``GriddedFlow.from_grid(grid)`` interpolates a grid made in memory.

Axes: strictly increasing and uniform, nx, ny >= 2; nt = 1 makes a steady field, valid at every
time. Interpolation is linear in x, y and t (bilinear in space for nt = 1), exact at the nodes.
A NaN node (land, a masked PIV vector) makes every cell it is a corner of a no-go cell: the
interpolant is NaN there; a robot that reaches one runs aground (``testbed.sim.faults``) and
ground truth takes it as leaving the domain (``testbed.groundtruth.integrate``); a grid with no
cell free of NaN is refused. Outside the grid
(space, or time when nt > 1) the checked Python API either raises FlowError (``extrapolate =
"error"``, naming the time or point and the grid's span) or holds the nearest edge value
(``extrapolate="clamp"``). The compiled kernel cannot raise: it always clamps, and it returns NaN
for NaN inputs; a run is checked against the grid's time span before it starts
(``testbed.run.world``), and PIM escape times are capped at its end (``time_span``).
"""

from __future__ import annotations

import math
import os
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from testbed.flows._kernels import as_points, leading_shape, stack_matrix, stack_vector
from testbed.flows.base import Box, CompiledFlow, Flow, FlowError
from testbed.flows.compiled import cached_jit
from testbed.flows.data import Grid, read_netcdf, read_npz, read_piv
from testbed.flows.data.grid import fail

__all__ = ["EXTRAPOLATE", "FORMATS", "GriddedFlow", "GriddedParams", "grid_format",
           "sample_grid"]

Extrapolate = Literal["error", "clamp"]
EXTRAPOLATE = typing.get_args(Extrapolate)
"""What the Python API does outside the grid."""
Format = Literal["auto", "npz", "netcdf", "piv"]
FORMATS = typing.get_args(Format)
"""The readers of ``GriddedParams.format``."""

_SUFFIXES = {".npz": "npz", ".nc": "netcdf", ".nc4": "netcdf", ".cdf": "netcdf",
             ".txt": "piv", ".dat": "piv", ".vec": "piv"}
_NETCDF_KEYS = ("u_var", "v_var", "depth", "origin_lon", "origin_lat", "epoch")
"""Settings read by the NetCDF reader only (``frame_interval``: the PIV reader only)."""

_HEADER = 9
"""Packed parameters: [nt, ny, nx, t0, dt, y0, dy, x0, dx, u.ravel(), v.ravel()]."""

_EDGE_RTOL = 1e-9
"""Points this close to the edge (relative to the span) count as inside."""


def grid_format(path: str, format: str = "auto") -> str:
    """The reader of ``path``: ``format`` itself, or for ``"auto"`` the one its name says (a
    glob pattern is PIV frames; any other name is read as ``.npz``)."""
    if format != "auto":
        return format
    if any(c in Path(path).name for c in "*?["):
        return "piv"
    return _SUFFIXES.get(Path(path).suffix.lower(), "npz")


@dataclass(frozen=True)
class GriddedParams:
    """``path`` of the data file (a glob pattern for PIV frames) and the ``extrapolate`` policy
    (one of EXTRAPOLATE); the reader (``format``) and its settings as in the module docstring
    and the readers': ``region``, ``time_window`` (every format), ``u_var``, ``v_var``,
    ``depth``, ``origin_lon``, ``origin_lat``, ``epoch`` (NetCDF), ``frame_interval`` (PIV). A
    scenario resolves a ``"data_file"`` field against the file that names it and records its
    sha256 (``testbed.settings.scenario``)."""

    path: str = field(metadata={"data_file": True})
    extrapolate: Extrapolate = "error"
    format: Format = "auto"
    region: tuple[float, float, float, float] | None = None
    time_window: tuple[float, float] | None = None
    u_var: str = ""
    v_var: str = ""
    depth: float | None = None
    origin_lon: float | None = field(default=None, metadata={"ge": -180.0, "le": 360.0})
    origin_lat: float | None = field(default=None, metadata={"gt": -90.0, "lt": 90.0})
    epoch: str = ""
    frame_interval: float | None = field(default=None, metadata={"gt": 0.0})

    def violations(self) -> list[tuple[str, str]]:
        found = []
        if self.region is not None and not (self.region[0] < self.region[1]
                                            and self.region[2] < self.region[3]):
            found.append(("region", "must be [xmin, xmax, ymin, ymax] with xmin < xmax and "
                                    "ymin < ymax"))
        if self.time_window is not None and not self.time_window[0] <= self.time_window[1]:
            found.append(("time_window", "must be [t0, t1] with t0 <= t1"))
        kind = grid_format(self.path, self.format)
        defaults = GriddedParams(self.path)
        unread = [k for k in _NETCDF_KEYS if kind != "netcdf"
                  and getattr(self, k) != getattr(defaults, k)]
        if kind != "piv" and self.frame_interval is not None:
            unread.append("frame_interval")
        found += [(k, f"is read only for {'PIV' if k == 'frame_interval' else 'NetCDF'} files, "
                      f"not for format {kind!r}") for k in unread]
        return found


def read_grid(params: GriddedParams) -> Grid:
    """The grid of ``params.path`` by its format's reader, cut to the region and time window."""
    kind = grid_format(params.path, params.format)
    if kind == "netcdf":
        return read_netcdf(params.path, u_var=params.u_var, v_var=params.v_var,
                           depth=params.depth, origin_lon=params.origin_lon,
                           origin_lat=params.origin_lat, region=params.region,
                           time_window=params.time_window, epoch=params.epoch)
    if kind == "piv":
        grid = read_piv(params.path, params.frame_interval)
    else:
        grid = read_npz(params.path)
    if params.region is None and params.time_window is None:
        return grid
    return grid.cut(params.region, params.time_window)


@cached_jit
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


@cached_jit
def _layer(p, base, ny, nx, it, iy0, iy1, wy, ix0, ix1, wx):
    """Bilinear value and x, y slopes of one time layer of the component at ``base``."""
    row0 = base + (it * ny + iy0) * nx
    row1 = base + (it * ny + iy1) * nx
    f00, f01, f10, f11 = p[row0 + ix0], p[row0 + ix1], p[row1 + ix0], p[row1 + ix1]
    value = (1.0 - wy) * ((1.0 - wx) * f00 + wx * f01) + wy * ((1.0 - wx) * f10 + wx * f11)
    ddx = ((1.0 - wy) * (f01 - f00) + wy * (f11 - f10)) / p[8]
    ddy = ((1.0 - wx) * (f10 - f00) + wx * (f11 - f01)) / p[6]
    return value, ddx, ddy


@cached_jit
def _component(p, base, ny, nx, it0, it1, wt, iy0, iy1, wy, ix0, ix1, wx):
    """Value and x, y slopes of the component at ``base``, linear between two time layers."""
    a = _layer(p, base, ny, nx, it0, iy0, iy1, wy, ix0, ix1, wx)
    b = _layer(p, base, ny, nx, it1, iy0, iy1, wy, ix0, ix1, wx)
    return (
        (1.0 - wt) * a[0] + wt * b[0],
        (1.0 - wt) * a[1] + wt * b[1],
        (1.0 - wt) * a[2] + wt * b[2],
    )


@cached_jit
def _interpolate(t, x, y, p):
    """(u, du/dx, du/dy, v, dv/dx, dv/dy) of the trilinear interpolant, clamped."""
    nt, ny, nx = int(p[0]), int(p[1]), int(p[2])
    it0, it1, wt = _locate(t, p[3], p[4], nt)
    iy0, iy1, wy = _locate(y, p[5], p[6], ny)
    ix0, ix1, wx = _locate(x, p[7], p[8], nx)
    u = _component(p, _HEADER, ny, nx, it0, it1, wt, iy0, iy1, wy, ix0, ix1, wx)
    v = _component(p, _HEADER + nt * ny * nx, ny, nx, it0, it1, wt, iy0, iy1, wy, ix0, ix1, wx)
    return u[0], u[1], u[2], v[0], v[1], v[2]


@cached_jit
def gridded_kernel(t, x, y, p):
    """The compiled velocity: clamps outside the grid, NaN in -> NaN out."""
    if x != x or y != y or (p[0] > 1 and t != t):
        return np.nan, np.nan
    u, _, _, v, _, _ = _interpolate(t, x, y, p)
    return u, v


@cached_jit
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


def _has_a_cell_with_values(grid: Grid) -> bool:
    """Whether some cell, at some time, has finite u and v at its four corners."""
    finite = np.isfinite(grid.u) & np.isfinite(grid.v)
    cells = finite[:, :-1, :-1] & finite[:, 1:, :-1] & finite[:, :-1, 1:] & finite[:, 1:, 1:]
    return bool(cells.any())


class GriddedFlow(Flow):
    """Trilinear interpolation of a gridded (t, y, x) velocity file (see the module docstring)."""

    slug = "gridded"
    Params = GriddedParams

    def __init__(self, params: GriddedParams):
        self.params = params
        self._load(read_grid(params))

    @classmethod
    def from_grid(cls, grid: Grid, extrapolate: str = "error") -> GriddedFlow:
        """The interpolant of an in-memory ``grid`` (``testbed.flows.data.Grid``)."""
        flow = cls.__new__(cls)
        flow.params = GriddedParams(grid.source, extrapolate)
        flow._load(grid)
        return flow

    def _load(self, grid: Grid) -> None:
        if not _has_a_cell_with_values(grid):
            raise fail(grid.source, "no cell has values at its four corners: every cell is a "
                                    "no-go (NaN) cell, so the grid has no flow to run in")
        self.grid = grid
        self.t, self.x, self.y = grid.t, grid.x, grid.y
        shape = (self.t.size, self.y.size, self.x.size)
        dt = (self.t[-1] - self.t[0]) / (self.t.size - 1) if self.t.size > 1 else 1.0
        dy = (self.y[-1] - self.y[0]) / (self.y.size - 1)
        dx = (self.x[-1] - self.x[0]) / (self.x.size - 1)
        header = [*shape, self.t[0], dt, self.y[0], dy, self.x[0], dx]
        self._p = np.concatenate([np.array(header, dtype=float), grid.u.ravel(), grid.v.ravel()])
        self._domain = Box(float(self.x[0]), float(self.x[-1]), float(self.y[0]), float(self.y[-1]))

    @property
    def domain(self) -> Box:
        return self._domain

    @property
    def steady(self) -> bool:
        return self.t.size == 1

    @property
    def time_span(self) -> tuple[float, float]:
        """First and last sample time; every time for a steady field."""
        return (-math.inf, math.inf) if self.steady else (float(self.t[0]), float(self.t[-1]))

    def _check(self, t: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
        spans = [("x", x, self.x), ("y", y, self.y)]
        if not self.steady:
            spans.append(("t", t, self.t))
        for name, values, axis in spans:
            lo, hi = axis[0], axis[-1]
            tol = _EDGE_RTOL * (hi - lo)
            outside = (values < lo - tol) | (values > hi + tol)
            if np.any(outside):
                k = int(np.flatnonzero(outside.ravel())[0])
                raise fail(self.params.path,
                           f"{name} = {values.flat[k]:.6g} is outside the grid's {name} span "
                           f"[{lo:.6g}, {hi:.6g}] (at t = {t.flat[k]:.6g}, point "
                           f"({x.flat[k]:.6g}, {y.flat[k]:.6g}); {np.count_nonzero(outside)} of "
                           f"{values.size} point(s)); extrapolate='clamp' holds the edge values "
                           f"instead")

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
