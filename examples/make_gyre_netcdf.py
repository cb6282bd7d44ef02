"""Write a CF NetCDF file of the wind-driven double gyre sampled on a lon/lat grid.

The flow is the one of the shipped ``double-gyre`` scenario (A = 10, mu = 0.005, eps = 0.1,
omega = 2 pi / 10, s = 50) read as an ocean current: one flow length unit is 1 km and one flow
time unit is 1 day, so the gyres span 100 km x 50 km and the current reaches about 43 cm/s. The
nodes are uniform in metres on the tangent plane about (``--origin-lon``, ``--origin-lat``), the
domain's south-west corner, under the equirectangular projection the reader inverts
(``testbed.flows.data.netcdf``), so the file's lon/lat axes are uniform. Velocities are stored as
CF-packed int16 in cm/s (``eastward_sea_water_velocity``, ``northward_sea_water_velocity``, one
depth level at 0 m), times in ``seconds since 2020-01-01``.

    python examples/make_gyre_netcdf.py testbed/scenarios/data/gyre.nc

wrote the file that the ``gyre-netcdf`` scenario runs on (its defaults: 2 km spacing, a layer
every 6 hours over 15 days; about 200 kB).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import xarray as xr

from testbed.flows import make_flow
from testbed.flows.data.netcdf import EARTH_RADIUS

KM, DAY = 1000.0, 86400.0


def gyre_dataset(spacing_km: float = 2.0, step_days: float = 0.25, days: float = 15.0,
                 origin_lon: float = -70.0, origin_lat: float = 40.0) -> xr.Dataset:
    """The sampled gyre as a CF dataset (module docstring)."""
    flow = make_flow("wind-double-gyre", A=10.0, mu=0.005, eps=0.1, omega=2 * math.pi / 10,
                     psi=0.0, s=50.0)
    box = flow.domain
    x = np.linspace(box.xmin, box.xmax, int(round(box.width / spacing_km)) + 1)
    y = np.linspace(box.ymin, box.ymax, int(round(box.height / spacing_km)) + 1)
    t = np.linspace(0.0, days, int(round(days / step_days)) + 1)
    tt, yy, xx = np.meshgrid(t, y, x, indexing="ij")
    uv = flow.velocity(tt, np.stack([xx, yy], axis=-1)) * (KM / DAY) * 100.0  # cm/s
    rad = math.pi / 180.0
    lon = origin_lon + x * KM / (EARTH_RADIUS * math.cos(origin_lat * rad)) / rad
    lat = origin_lat + y * KM / EARTH_RADIUS / rad
    dims = ("time", "depth", "lat", "lon")
    attrs = {"units": "cm/s"}
    return xr.Dataset(
        {
            "uo": (dims, uv[:, None, :, :, 0],
                   {**attrs, "standard_name": "eastward_sea_water_velocity"}),
            "vo": (dims, uv[:, None, :, :, 1],
                   {**attrs, "standard_name": "northward_sea_water_velocity"}),
        },
        coords={
            "time": ("time", t * DAY, {"standard_name": "time", "axis": "T",
                                       "units": "seconds since 2020-01-01 00:00:00",
                                       "calendar": "standard"}),
            "depth": ("depth", [0.0], {"standard_name": "depth", "units": "m",
                                       "positive": "down"}),
            "lat": ("lat", lat, {"standard_name": "latitude", "units": "degrees_north"}),
            "lon": ("lon", lon, {"standard_name": "longitude", "units": "degrees_east"}),
        },
        attrs={"Conventions": "CF-1.8",
               "title": "Wind-driven double gyre (lcs-testbed double-gyre flow), 1 unit = 1 km, "
                        "1 time unit = 1 day",
               "source": "examples/make_gyre_netcdf.py"},
    )


def write(path: Path, dataset: xr.Dataset) -> None:
    """Write ``dataset`` with CF-packed, compressed velocities, raw times."""
    packed = {"dtype": "int16", "scale_factor": 0.01, "_FillValue": np.int16(-32768),
              "compression": "gzip", "compression_opts": 6, "shuffle": True}
    dataset.to_netcdf(path, engine="h5netcdf",
                      encoding={"uo": packed, "vo": packed, "time": {"dtype": "float64"}})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="the NetCDF file to write")
    parser.add_argument("--spacing-km", type=float, default=2.0)
    parser.add_argument("--step-days", type=float, default=0.25)
    parser.add_argument("--days", type=float, default=15.0)
    parser.add_argument("--origin-lon", type=float, default=-70.0)
    parser.add_argument("--origin-lat", type=float, default=40.0)
    args = parser.parse_args()
    if args.out.exists():
        parser.error(f"{args.out} exists; this script does not overwrite files")
    write(args.out, gyre_dataset(args.spacing_km, args.step_days, args.days, args.origin_lon,
                                 args.origin_lat))
    print(f"wrote {args.out} ({args.out.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
