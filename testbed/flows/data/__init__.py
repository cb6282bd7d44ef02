"""Readers of gridded flow data, one per format, each returning one in-memory ``Grid``.

``Grid`` (``grid``) is the common object: uniform (t, y, x) axes and u, v (nt, ny, nx), NaN for
no-go cells. ``read_npz`` (``npz``), ``read_netcdf`` / ``open_netcdf`` (``netcdf``: CF files,
lazily), ``read_piv`` (``piv``: OpenPIV-style text frames). ``testbed.flows.gridded`` chooses
the reader and interpolates the grid.
"""

from testbed.flows.data.grid import Grid, covering
from testbed.flows.data.netcdf import open_netcdf, read_netcdf
from testbed.flows.data.npz import read_npz
from testbed.flows.data.piv import read_piv

__all__ = ["Grid", "covering", "open_netcdf", "read_netcdf", "read_npz", "read_piv"]
