"""The zero level of a scalar field on a regular grid: its value between nodes and its contour.

A boundary given as a field (a stream function's separatrix value subtracted, a signed distance,
anything a user computed) is the set where the field is zero. ``LevelSet.value`` interpolates
the field bilinearly (NaN outside the grid and in cells touching a NaN node); ``zero_contours``
gives the zero level as polylines by marching squares (contourpy, the contour generator of
matplotlib), closed ones with their first vertex repeated at the end.
"""

from __future__ import annotations

import numpy as np
from contourpy import LineType, contour_generator

from testbed.flows.base import Box, FlowError

__all__ = ["LevelSet", "zero_contours"]


def _axis(values, name: str) -> np.ndarray:
    axis = np.asarray(values, dtype=float)
    if axis.ndim != 1 or len(axis) < 2 or not np.all(np.isfinite(axis)) \
            or not np.all(np.diff(axis) > 0):
        raise FlowError(f"'{name}' must be a strictly increasing 1-D array of at least 2 finite "
                        f"values, got shape {axis.shape}")
    return axis


def zero_contours(x: np.ndarray, y: np.ndarray, field: np.ndarray) -> list[np.ndarray]:
    """The zero level of ``field`` (ny, nx) on nodes ``x`` (nx), ``y`` (ny) as (n, 2)
    polylines; NaN nodes are masked out."""
    field = np.asarray(field, dtype=float)
    mask = ~np.isfinite(field)
    z = np.ma.array(np.where(mask, 0.0, field), mask=mask) if mask.any() else field
    generator = contour_generator(x, y, z, line_type=LineType.Separate)
    return [np.asarray(line, dtype=float) for line in generator.lines(0.0) if len(line) >= 2]


class LevelSet:
    """A scalar field on nodes ``x`` (nx), ``y`` (ny), ``field`` (ny, nx), and its zero level."""

    def __init__(self, x, y, field) -> None:
        self.x, self.y = _axis(x, "x"), _axis(y, "y")
        self.field = np.asarray(field, dtype=float)
        if self.field.shape != (len(self.y), len(self.x)):
            raise FlowError(f"'field' must have shape (ny, nx) = ({len(self.y)}, {len(self.x)}), "
                            f"got {self.field.shape}")
        self.box = Box(self.x[0], self.x[-1], self.y[0], self.y[-1])
        self.lines = zero_contours(self.x, self.y, self.field)
        if not self.lines:
            raise FlowError("the field has no zero level on its grid")

    def value(self, xy: np.ndarray) -> np.ndarray:
        """The field (...) at points ``xy`` (..., 2), bilinear; NaN outside the grid."""
        pts = np.asarray(xy, dtype=float)
        px, py = pts[..., 0], pts[..., 1]
        i = np.clip(np.searchsorted(self.x, px, side="right") - 1, 0, len(self.x) - 2)
        j = np.clip(np.searchsorted(self.y, py, side="right") - 1, 0, len(self.y) - 2)
        u = (px - self.x[i]) / (self.x[i + 1] - self.x[i])
        v = (py - self.y[j]) / (self.y[j + 1] - self.y[j])
        f = self.field
        out = (1 - u) * (1 - v) * f[j, i] + u * (1 - v) * f[j, i + 1] \
            + (1 - u) * v * f[j + 1, i] + u * v * f[j + 1, i + 1]
        return np.where(self.box.contains(pts), out, np.nan)

    def gradient(self, xy: np.ndarray, h: float | None = None) -> np.ndarray:
        """The field's gradient (..., 2) at ``xy`` by central differences of ``value``."""
        h = 0.5 * min(np.diff(self.x).min(), np.diff(self.y).min()) if h is None else h
        pts = np.asarray(xy, dtype=float)
        ex, ey = np.array([h, 0.0]), np.array([0.0, h])
        return np.stack([self.value(pts + ex) - self.value(pts - ex),
                         self.value(pts + ey) - self.value(pts - ey)], axis=-1) / (2 * h)
