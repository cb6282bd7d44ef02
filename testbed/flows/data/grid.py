"""The in-memory grid every reader returns, and the cut of a grid to a region and time window.

``Grid(t, x, y, u, v, source)``: ``t`` (nt,) sample times, strictly increasing and uniform (nt = 1
is a steady field); ``x`` (nx,), ``y`` (ny,) node coordinates, strictly increasing and uniform,
nx, ny >= 2. Uniform means every value within ``UNIFORM_TOLERANCE`` of a step of the uniform axis
through the first and last (text files round coordinates), and each axis is snapped onto that
uniform axis (its first and last values, which the interpolant reads, kept as they are).
``u``, ``v`` (nt, ny, nx) the velocity at (t[k], y[j], x[i]), NaN where the field has no value
(land, masked PIV vectors: no-go cells). ``source`` names where it came from in
error messages. ``GriddedFlow.from_grid`` interpolates one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from testbed.flows.base import FlowError

__all__ = ["MAX_GRID_VALUES", "UNIFORM_TOLERANCE", "Grid", "check_size", "covering", "fail"]

MAX_GRID_VALUES = 50_000_000
"""The most values (times x nodes) a grid may hold per velocity component: 0.4 GB each, u and v
together 0.8 GB in memory. The readers check it before they read the values."""

UNIFORM_TOLERANCE = 0.01
"""How far, in steps, an axis value may lie from the uniform axis through its ends."""


def fail(source: str, message: str) -> FlowError:
    """The one-line error of a gridded flow read from ``source``."""
    return FlowError(f"gridded flow {source}: {message}")


def check_size(source: str, what: str, times: int, ny: int, nx: int) -> None:
    """Refuse (FlowError) a grid of more than ``MAX_GRID_VALUES`` values per component, before
    they are read; ``what`` names the times (``frames``, ``times``) in the message."""
    if times * ny * nx > MAX_GRID_VALUES:
        raise fail(source, f"{times} {what} x {ny} x {nx} nodes = {times * ny * nx} values, more "
                           f"than the {MAX_GRID_VALUES} a grid may hold")


def _axis(source: str, key: str, axis, minimum: int) -> np.ndarray:
    axis = np.asarray(axis)
    if axis.ndim != 1 or axis.size < minimum or not np.issubdtype(axis.dtype, np.number):
        raise fail(source, f"'{key}' must be a 1-D numeric array of at least {minimum} "
                           f"value(s), got dtype {axis.dtype} shape {axis.shape}")
    axis = axis.astype(float)
    if not np.all(np.isfinite(axis)):
        raise fail(source, f"'{key}' has non-finite values")
    steps = np.diff(axis)
    if np.any(steps <= 0):
        raise fail(source, f"'{key}' must be strictly increasing")
    uniform = np.linspace(axis[0], axis[-1], axis.size)
    off = np.abs(axis - uniform)
    if steps.size and off.max() > UNIFORM_TOLERANCE * steps.mean():
        k = int(np.argmax(off))
        raise fail(source, f"'{key}' must be uniformly spaced: value {k} ({axis[k]:.6g}) is "
                           f"{off[k] / steps.mean():.3g} steps off the uniform axis, allowed "
                           f"{UNIFORM_TOLERANCE:g} (steps range {steps.min():.6g} .. "
                           f"{steps.max():.6g})")
    return uniform


def _component(source: str, key: str, values, shape: tuple[int, ...]) -> np.ndarray:
    values = np.asarray(values)
    if values.shape != shape or not np.issubdtype(values.dtype, np.number):
        raise fail(source, f"'{key}' must be numeric of shape (nt, ny, nx) = {shape}, "
                           f"got dtype {values.dtype} shape {values.shape}")
    values = values.astype(float)
    if np.any(np.isinf(values)):
        raise fail(source, f"'{key}' has infinite values (NaN marks a no-go cell)")
    return values


@dataclass(frozen=True)
class Grid:
    """A (t, y, x) velocity grid, checked on construction (module docstring)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    v: np.ndarray
    source: str = "<in memory>"

    def __post_init__(self) -> None:
        src = self.source
        set_ = object.__setattr__
        set_(self, "t", _axis(src, "t", self.t, 1))
        set_(self, "x", _axis(src, "x", self.x, 2))
        set_(self, "y", _axis(src, "y", self.y, 2))
        shape = (self.t.size, self.y.size, self.x.size)
        set_(self, "u", _component(src, "u", self.u, shape))
        set_(self, "v", _component(src, "v", self.v, shape))

    @property
    def steady(self) -> bool:
        return self.t.size == 1

    def cut(self, region: tuple[float, float, float, float] | None,
            time_window: tuple[float, float] | None) -> Grid:
        """The nodes that cover ``region`` [xmin, xmax, ymin, ymax] and ``time_window``
        [t0, t1] (``covering``); None keeps an axis whole."""
        keep = [slice(None)] * 3
        if time_window is not None:
            keep[0] = covering(self.source, "flow.time_window", self.t, *time_window)
        if region is not None:
            keep[2] = covering(self.source, "flow.region (x)", self.x, *region[:2])
            keep[1] = covering(self.source, "flow.region (y)", self.y, *region[2:])
        it, iy, ix = keep
        return Grid(self.t[it], self.x[ix], self.y[iy], self.u[it, iy, ix], self.v[it, iy, ix],
                    self.source)


def covering(source: str, key: str, axis: np.ndarray, lo: float, hi: float) -> slice:
    """The nodes of the increasing ``axis`` that cover [lo, hi]: the nodes inside it and the
    nearest node beyond each end, where the axis has one. At least two nodes where the axis
    has two, so that a window between two nodes keeps the cell around it."""
    axis = np.asarray(axis, dtype=float)
    if hi < axis[0] or lo > axis[-1]:
        raise fail(source, f"key '{key}': [{lo:.6g}, {hi:.6g}] does not meet the file's span "
                           f"[{axis[0]:.6g}, {axis[-1]:.6g}]")
    first = max(int(np.searchsorted(axis, lo, side="right")) - 1, 0)
    last = min(int(np.searchsorted(axis, hi, side="left")), axis.size - 1)
    if last == first and axis.size > 1:
        last = min(first + 1, axis.size - 1)
        first = last - 1
    return slice(first, last + 1)
