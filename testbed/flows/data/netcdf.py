"""CF NetCDF velocity files, read lazily with xarray (dask-backed).

The engine is chosen by the file's signature (``netcdf_engine``): NetCDF4 (HDF5 underneath) by
h5netcdf, NetCDF3 classic and 64-bit offset by scipy; anything else is refused in one line.
``open_netcdf`` opens the file with ``chunks="auto"`` (every variable a dask array, nothing read),
selects the velocity variables, the depth level, the region and the time window on the
coordinates alone, and returns the cut still lazy (``NetcdfCut``); ``read_netcdf`` then loads
that cut only, so a file larger than memory is never read whole.

- Velocity: the variables of CF ``standard_name`` ``eastward_sea_water_velocity`` and
  ``northward_sea_water_velocity`` (or their ``surface_`` forms), or those named by ``u_var``,
  ``v_var``; converted to m/s from their ``units``: m/s, cm/s, mm/s (in the spellings ``m/s``,
  ``m s-1``, ``m s^-1``, ``m.s-1``) or knots (``knots``, ``kt``, ``kn``; 1852/3600 m/s).
- Coordinates, found by ``standard_name``, ``axis``, ``units`` or name: ``x``/``y`` in metres (or
  km; no units: metres), or longitude/latitude in degrees, mapped to metres on the local tangent
  plane about (``origin_lon``, ``origin_lat``) by the equirectangular projection of the WGS84 mean
  sphere, R = 6371008.8 m: x = R cos(lat0) (lon - lon0) pi / 180 (lon - lon0 wrapped into
  [-180, 180)), y = R (lat - lat0) pi / 180. A decreasing axis is reversed.
- Time: CF times decoded by xarray with cftime (every CF calendar, ``noleap`` included), in
  seconds since ``epoch`` (a date in the file's calendar, "2020-01-01 00:00"), or, without one,
  since the first kept time. ``time_window`` [t0, t1] is in seconds since ``epoch``, or without
  one since the file's first time. No time axis: a steady field.
- Depth: the level nearest to ``depth`` (in the file's depth units); a file with several levels
  needs ``depth``.
- ``region`` [xmin, xmax, ymin, ymax] is in the file's coordinates (degrees for a lon/lat file);
  region and time window keep the nodes that cover them (``testbed.flows.data.grid.covering``).
- Fill values (land) are NaN: no-go cells.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from testbed.flows.data.grid import Grid, check_size, covering, fail

__all__ = ["EARTH_RADIUS", "NetcdfCut", "lonlat_to_metres", "netcdf_engine", "open_netcdf",
           "read_netcdf", "speed_factor"]

EARTH_RADIUS = 6371008.8
"""The WGS84 mean radius (m) of the sphere of the tangent-plane projection."""

STANDARD_NAMES = {
    "u": ("eastward_sea_water_velocity", "surface_eastward_sea_water_velocity"),
    "v": ("northward_sea_water_velocity", "surface_northward_sea_water_velocity"),
}
KNOT = 1852.0 / 3600.0

log = logging.getLogger(__name__)

SIGNATURES = (
    (b"\x89HDF\r\n\x1a\n", "h5netcdf"),  # NetCDF4 / HDF5
    (b"CDF\x01", "scipy"),  # NetCDF3 classic
    (b"CDF\x02", "scipy"),  # NetCDF3 64-bit offset
)
"""The xarray engine of each file signature (the first bytes of the file)."""


def _speed_units() -> dict[str, float]:
    table = {"knots": KNOT, "knot": KNOT, "kt": KNOT, "kn": KNOT, "kts": KNOT}
    for prefix, factor in (("m", 1.0), ("cm", 0.01), ("mm", 0.001)):
        for form in ("{}/s", "{} s-1", "{} s^-1", "{}.s-1", "{} s**-1", "{}/sec", "{}s-1"):
            table[form.format(prefix)] = factor
    for name, factor in (("meter", 1.0), ("metre", 1.0), ("centimeter", 0.01),
                         ("centimetre", 0.01), ("millimeter", 0.001), ("millimetre", 0.001)):
        for plural in ("", "s"):
            table[f"{name}{plural}/second"] = factor
            table[f"{name}{plural} per second"] = factor
    return table


SPEED_UNITS = _speed_units()
"""Velocity units read (lower case, spaces collapsed) and their factor to m/s."""
LENGTH_UNITS = {"": 1.0, "m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0,
                "km": 1000.0, "kilometer": 1000.0, "kilometers": 1000.0, "kilometre": 1000.0,
                "kilometres": 1000.0}
"""Units of x/y coordinates in metres and their factor to metres."""


def speed_factor(units: str) -> float | None:
    """The factor from ``units`` to m/s, or None for units it does not know."""
    return SPEED_UNITS.get(" ".join(str(units).lower().split()))


def lonlat_to_metres(lon, lat, origin_lon: float, origin_lat: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) in metres of (lon, lat) in degrees on the tangent plane about the origin
    (module docstring)."""
    rad = math.pi / 180.0
    dlon = (np.asarray(lon, dtype=float) - origin_lon + 180.0) % 360.0 - 180.0
    x = EARTH_RADIUS * math.cos(origin_lat * rad) * dlon * rad
    y = EARTH_RADIUS * (np.asarray(lat, dtype=float) - origin_lat) * rad
    return x, y


@dataclass
class NetcdfCut:
    """The cut of a file, not yet read: ``u``, ``v`` lazy (dask-backed) DataArrays of dims
    (time, y, x) in m/s, the axes ``t`` (s), ``x``, ``y`` (m) they will have, the chosen
    ``depth`` level (None without a depth axis), ``path`` and the open ``dataset``."""

    path: str
    dataset: Any
    u: Any
    v: Any
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    depth: float | None

    def load(self) -> Grid:
        """Read the cut (only the cut) into a ``Grid``."""
        check_size(self.path, "times", self.t.size, self.y.size, self.x.size)
        try:
            u, v = (np.asarray(c.values, dtype=float) for c in (self.u, self.v))
        except (OSError, ValueError, RuntimeError) as err:
            raise fail(self.path, f"cannot read the velocity ({err})") from None
        return Grid(self.t, self.x, self.y, u, v, self.path)


def _lower(attrs: dict, key: str) -> str:
    return str(attrs.get(key, "")).strip().lower()


def _role(name: str, coord) -> str | None:
    """What a dimension's coordinate is: time, depth, lon, lat, x, y (or None)."""
    attrs, lname = coord.attrs, name.lower()
    sn, axis, units = _lower(attrs, "standard_name"), _lower(attrs, "axis"), _lower(attrs, "units")
    if sn == "time" or axis == "t" or lname in ("time", "t") or coord.dtype == object \
            or np.issubdtype(coord.dtype, np.datetime64):
        return "time"
    if sn in ("depth", "height") or axis == "z" or lname in ("depth", "lev", "level", "z",
                                                              "deptht", "depthu", "depthv"):
        return "depth"
    if sn == "longitude" or units.startswith("degree") and units.endswith("east") \
            or lname in ("lon", "longitude"):
        return "lon"
    if sn == "latitude" or units.startswith("degree") and units.endswith("north") \
            or lname in ("lat", "latitude"):
        return "lat"
    if sn == "projection_x_coordinate" or axis == "x" or lname == "x":
        return "x"
    if sn == "projection_y_coordinate" or axis == "y" or lname == "y":
        return "y"
    return None


def _velocity(ds, path: str, component: str, named: str):
    key = f"flow.{component}_var"
    if named:
        if named not in ds.data_vars:
            raise fail(path, f"key '{key}': no variable {named!r}; variables: "
                             f"{', '.join(map(str, ds.data_vars))}")
        return ds[named]
    found = [k for k, var in ds.data_vars.items()
             if _lower(var.attrs, "standard_name") in STANDARD_NAMES[component]]
    if len(found) != 1:
        what = "no variable" if not found else f"{len(found)} variables ({', '.join(found)})"
        raise fail(path, f"key '{key}': {what} of standard_name "
                         f"{' or '.join(STANDARD_NAMES[component])}; name the variable with "
                         f"{key} (variables: {', '.join(map(str, ds.data_vars))})")
    return ds[found[0]]


def _to_ms(var, path: str, component: str):
    units = var.attrs.get("units")
    if units is None:
        raise fail(path, f"variable {var.name!r} (flow.{component}_var) has no 'units' attribute")
    factor = speed_factor(units)
    if factor is None:
        raise fail(path, f"variable {var.name!r} (flow.{component}_var): unknown units "
                         f"{units!r}; known: m/s, cm/s, mm/s, knots")
    return var * factor if factor != 1.0 else var


def _seconds(dates, ref) -> np.ndarray:
    return np.array([(d - ref).total_seconds() for d in dates], dtype=float)


def _epoch(path: str, epoch: str, calendar: str):
    import cftime

    try:
        return cftime.num2date(0.0, f"seconds since {epoch}", calendar=calendar,
                               only_use_cftime_datetimes=True)
    except (ValueError, TypeError) as err:
        raise fail(path, f"key 'flow.epoch': {epoch!r} is not a date in the file's "
                         f"{calendar!r} calendar ({err})") from None


def _flip_increasing(var, dim: str, values: np.ndarray):
    """``var`` and ``values`` with the ``dim`` axis reversed when it decreases."""
    if values.size > 1 and values[0] > values[-1]:
        return var.isel({dim: slice(None, None, -1)}), values[::-1]
    return var, values


def netcdf_engine(path: str) -> str:
    """The xarray engine that reads ``path``, by its signature (``SIGNATURES``); a FlowError
    naming what the file is not when it is neither NetCDF4 nor NetCDF3 (CDF-5, the 64-bit data
    variant of NetCDF3, is not read: scipy's reader does not know it)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError as err:
        raise fail(path, f"cannot open as NetCDF ({err.strerror})") from None
    for magic, engine in SIGNATURES:
        if head.startswith(magic):
            log.debug("%s: signature %r, read by xarray's %s engine", path, magic, engine)
            return engine
    if head.startswith(b"CDF\x05"):
        raise fail(path, "is NetCDF3 CDF-5 (64-bit data), which is not read; convert it to "
                         "NetCDF4 (nccopy -k nc4 IN OUT)")
    raise fail(path, f"is neither NetCDF4 (HDF5) nor NetCDF3: its first bytes are {head[:4]!r}")


def open_netcdf(path: str, *, u_var: str = "", v_var: str = "", depth: float | None = None,
                origin_lon: float | None = None, origin_lat: float | None = None,
                region: tuple[float, float, float, float] | None = None,
                time_window: tuple[float, float] | None = None, epoch: str = "") -> NetcdfCut:
    """The lazy cut of ``path`` (module docstring); nothing of the velocity is read. The
    caller closes ``NetcdfCut.dataset``."""
    import xarray as xr

    engine = netcdf_engine(path)
    try:
        ds = xr.open_dataset(path, engine=engine, chunks="auto",
                             decode_times=xr.coders.CFDatetimeCoder(use_cftime=True))
    except (OSError, ValueError, TypeError, KeyError) as err:
        raise fail(path, f"cannot open as NetCDF ({type(err).__name__}: {err})") from None
    try:
        return _cut(ds, path, u_var, v_var, depth, origin_lon, origin_lat, region, time_window,
                    epoch)
    except BaseException:
        ds.close()
        raise


def _cut(ds, path, u_var, v_var, depth, origin_lon, origin_lat, region, time_window, epoch
         ) -> NetcdfCut:
    u, v = _velocity(ds, path, "u", u_var), _velocity(ds, path, "v", v_var)
    if u.dims != v.dims:
        raise fail(path, f"{u.name!r} has dims {u.dims} but {v.name!r} has {v.dims}")
    roles: dict[str, str] = {}
    for dim in u.dims:
        role = _role(str(dim), ds[dim]) if dim in ds.coords else None
        if role is None or role in roles:
            raise fail(path, f"variable {u.name!r}: dimension {dim!r} is not one of time, "
                             f"depth, x/lon, y/lat (each once; dims {u.dims})")
        roles[role] = str(dim)
    geographic = "lon" in roles or "lat" in roles
    xdim, ydim = roles.get("lon" if geographic else "x"), roles.get("lat" if geographic else "y")
    if xdim is None or ydim is None or ("x" in roles or "y" in roles) and geographic:
        raise fail(path, f"variable {u.name!r}: needs x and y in metres, or lon and lat "
                         f"(dims {u.dims})")
    level = None
    if "depth" in roles:
        levels = np.asarray(ds[roles["depth"]].values, dtype=float)
        if depth is None and levels.size > 1:
            raise fail(path, f"key 'flow.depth': {levels.size} depth levels "
                             f"({', '.join(f'{d:g}' for d in levels[:8])}"
                             f"{', ...' if levels.size > 8 else ''}); choose one")
        index = 0 if depth is None else int(np.argmin(np.abs(levels - depth)))
        level = float(levels[index])
        u, v = (c.isel({roles["depth"]: index}) for c in (u, v))
    elif depth is not None:
        raise fail(path, f"key 'flow.depth': variable {u.name!r} has no depth axis")
    if geographic:
        if origin_lon is None or origin_lat is None:
            raise fail(path, "key 'flow.origin_lon': a lon/lat file needs the origin of its "
                             "tangent plane, flow.origin_lon and flow.origin_lat (degrees)")
    elif origin_lon is not None or origin_lat is not None:
        raise fail(path, "key 'flow.origin_lon': the file's coordinates are x/y in metres; "
                         "origin_lon and origin_lat are read only for lon/lat files")
    axes = {}
    for dim, key in ((xdim, "x"), (ydim, "y")):
        values = np.asarray(ds[dim].values, dtype=float)
        u, _ = _flip_increasing(u, dim, values)
        v, values = _flip_increasing(v, dim, values)
        if region is not None:
            keep = covering(path, f"flow.region ({key})", values,
                            *(region[:2] if key == "x" else region[2:]))
            u, v, values = u.isel({dim: keep}), v.isel({dim: keep}), values[keep]
        if not geographic:
            unit = _lower(ds[dim].attrs, "units")
            if unit not in LENGTH_UNITS:
                raise fail(path, f"coordinate {dim!r}: unknown units {unit!r}; known: m, km")
            values = values * LENGTH_UNITS[unit]
        axes[key] = values
    if geographic:
        axes["x"], _ = lonlat_to_metres(axes["x"], origin_lat, origin_lon, origin_lat)
        _, axes["y"] = lonlat_to_metres(origin_lon, axes["y"], origin_lon, origin_lat)
    if "time" in roles:
        tdim = roles["time"]
        dates = ds[tdim].values
        calendar = ds[tdim].encoding.get("calendar", "standard")
        if dates.size and not hasattr(dates[0], "calendar"):
            raise fail(path, f"coordinate {tdim!r}: times not decoded (CF 'units' such as "
                             f"'seconds since 2000-01-01' needed)")
        ref = _epoch(path, epoch, calendar) if epoch else dates[0]
        seconds = _seconds(dates, ref)
        if time_window is not None:
            keep = covering(path, "flow.time_window", seconds, *time_window)
            u, v, seconds = u.isel({tdim: keep}), v.isel({tdim: keep}), seconds[keep]
        t = seconds if epoch else seconds - seconds[0]
        u, v = (c.transpose(tdim, ydim, xdim) for c in (u, v))
    else:
        if epoch or time_window is not None:
            raise fail(path, f"key 'flow.{'epoch' if epoch else 'time_window'}': variable "
                             f"{u.name!r} has no time axis")
        t = np.zeros(1)
        u, v = (c.transpose(ydim, xdim).expand_dims("time") for c in (u, v))
    u, v = _to_ms(u, path, "u"), _to_ms(v, path, "v")
    return NetcdfCut(path, ds, u, v, t, axes["x"], axes["y"], level)


def read_netcdf(path: str, **settings) -> Grid:
    """The cut of ``path`` read into a ``Grid`` (``open_netcdf``'s keywords); the file is
    closed afterwards."""
    cut = open_netcdf(path, **settings)
    try:
        return cut.load()
    finally:
        cut.dataset.close()
