"""PIV vector fields: a sequence of OpenPIV-style text files, one per frame.

Each file is a whitespace-separated table, ``#`` comment lines skipped, one row per vector:
``x y u v`` with optional further columns as OpenPIV's ``tools.save`` writes them, ``x y u v
mask`` or ``x y u v flags mask``; a vector whose mask is non-zero is NaN (a no-go cell). The
rows of a frame lie on one regular grid (any order); every frame has the same grid. Frame k is at
t = k ``frame_interval``; one frame is a steady field. Units are the file's (OpenPIV writes what
its scaling made of pixels: metres and m/s after ``scaling.uniform``), not converted.
"""

from __future__ import annotations

import glob
from collections.abc import Sequence

import numpy as np

from testbed.flows.data.grid import Grid, check_size, fail

__all__ = ["piv_files", "read_piv"]


def piv_files(pattern: str) -> list[str]:
    """The files a glob ``pattern`` names, sorted by name (frame order)."""
    return sorted(glob.glob(pattern))


def _frame(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, u, v) of one file, masked vectors NaN, rows in file order."""
    try:
        table = np.loadtxt(path, comments="#", ndmin=2)
    except (OSError, ValueError) as err:
        raise fail(path, f"cannot read the PIV table ({err})") from None
    if table.shape[1] not in (4, 5, 6) or table.shape[0] < 4:
        raise fail(path, f"a PIV file needs columns x y u v [flags] [mask] and at least 4 rows, "
                         f"got {table.shape[1]} column(s) and {table.shape[0]} row(s)")
    x, y, u, v = (table[:, k].copy() for k in range(4))
    if table.shape[1] > 4:
        masked = table[:, -1] != 0
        u[masked] = np.nan
        v[masked] = np.nan
    return x, y, u, v


def _nodes(path: str, coords: np.ndarray, key: str) -> tuple[np.ndarray, np.ndarray]:
    """The sorted distinct node coordinates, as the file writes them, and each row's index
    among them (values within 1e-9 of the span apart are one node)."""
    scale = max(float(np.ptp(coords)), 1.0)
    rounded = np.round(coords / (1e-9 * scale))
    _, first, index = np.unique(rounded, return_index=True, return_inverse=True)
    if first.size < 2:
        raise fail(path, f"'{key}' has fewer than 2 distinct values")
    return coords[first], index


def read_piv(files: str | Sequence[str], frame_interval: float | None) -> Grid:
    """The grid of PIV frames ``files`` (a glob pattern, sorted by name, or a list in frame
    order) with ``frame_interval`` between frames (needed for more than one frame)."""
    names = piv_files(files) if isinstance(files, str) else list(files)
    source = files if isinstance(files, str) else (names[0] if names else "<no files>")
    if not names:
        raise fail(source, "no PIV file matches")
    if len(names) > 1 and not (frame_interval is not None and frame_interval > 0):
        raise fail(source, f"key 'flow.frame_interval': {len(names)} PIV frames need the time "
                           f"between frames (> 0)")
    x, y, _, _ = _frame(names[0])
    xs, ix = _nodes(names[0], x, "x")
    ys, iy = _nodes(names[0], y, "y")
    if len(x) != xs.size * ys.size or len(set(zip(ix, iy, strict=True))) != len(x):
        raise fail(names[0], f"the {len(x)} vectors are not one regular grid of "
                             f"{xs.size} x {ys.size} nodes")
    check_size(source, "frames", len(names), ys.size, xs.size)
    u = np.empty((len(names), ys.size, xs.size))
    v = np.empty_like(u)
    for k, name in enumerate(names):
        fx, fy, fu, fv = _frame(name)
        if fx.shape != x.shape or not (np.array_equal(fx, x) and np.array_equal(fy, y)):
            raise fail(name, f"its vectors are not on the grid of {names[0]}")
        u[k, iy, ix], v[k, iy, ix] = fu, fv
    t = np.arange(len(names)) * (frame_interval or 0.0)
    return Grid(t, xs, ys, u, v, source)
