"""The ``.npz`` layout of a gridded flow: arrays ``t`` (nt,), ``x`` (nx,), ``y`` (ny,) and ``u``,
``v`` (nt, ny, nx), in the flow's own units (no conversion), as ``sample_grid`` writes them and
``testbed.flows.data.grid.Grid`` holds them."""

from __future__ import annotations

import zipfile

import numpy as np

from testbed.flows.data.grid import Grid, fail

__all__ = ["read_npz"]

KEYS = ("t", "x", "y", "u", "v")


def read_npz(path: str) -> Grid:
    """The grid stored in the .npz archive ``path`` (module docstring)."""
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise fail(path, f"cannot read the file ({err})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise fail(path, "not an .npz archive of named arrays (t, x, y, u, v)")
    with data:
        missing = [key for key in KEYS if key not in data.files]
        if missing:
            raise fail(path, f"missing array(s) {', '.join(missing)}; needed: t (nt,), "
                             f"x (nx,), y (ny,), u and v (nt, ny, nx)")
        try:
            arrays = {key: np.asarray(data[key]) for key in KEYS}
        except (OSError, ValueError, zipfile.BadZipFile) as err:
            raise fail(path, f"cannot read the arrays ({err})") from None
    return Grid(**arrays, source=path)
