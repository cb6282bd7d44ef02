"""run.nc: the run's time series as CF NetCDF trajectories, read back by xarray and cf_xarray
equal to run.npz, with units and the run's metadata (testbed.run.netcdf_series)."""

from __future__ import annotations

import sys

import cf_xarray  # noqa: F401  (the .cf accessor)
import numpy as np
import pytest
import xarray as xr

from testbed import __version__
from testbed.cli import main
from testbed.figures.style import Units
from testbed.run.netcdf_series import NETCDF_FIELDS, write_netcdf


def _as_npz(ds: xr.Dataset, key: str) -> np.ndarray:
    """The ``run.npz`` array ``key`` rebuilt from ``run.nc`` by ``NETCDF_FIELDS``."""
    if key == "t":
        return ds["time"].values
    spec = NETCDF_FIELDS.get(key)
    if spec is None:
        return ds[key].values
    parts = [ds[name].transpose(spec.per, "time").values.T for name in spec.names]
    return np.stack(parts, axis=-1) if len(parts) > 1 else parts[0]


def _read_back(run) -> tuple[xr.Dataset, dict[str, np.ndarray]]:
    ds = xr.open_dataset(run / "run.nc")
    with np.load(run / "run.npz") as npz:
        series = dict(npz)
    return ds, series


def _assert_equal_to_npz(ds: xr.Dataset, series: dict[str, np.ndarray]) -> None:
    for key, values in series.items():
        back = _as_npz(ds, key)
        assert back.shape == values.shape, key
        assert back.dtype == values.dtype or (back.dtype.kind == values.dtype.kind == "i"), key
        np.testing.assert_array_equal(back, values, err_msg=key)


def test_run_nc_reads_back_equal_to_run_npz_with_units_and_metadata(tmp_path, monkeypatch):
    run = tmp_path / "run"
    argv = ["run", "star", "--set", "duration=4", "--set", "noise.measurement=0.01", "--seed",
            "7", "--out", str(run), "--quiet"]
    monkeypatch.setattr(sys, "argv", ["testbed", *argv])  # the command the history records
    assert main(argv) == 0
    assert (run / "run.nc").read_bytes()[:4] == b"CDF\x02"
    ds, series = _read_back(run)
    with ds:
        _assert_equal_to_npz(ds, series)
        assert set(series) - {"t"} <= set(NETCDF_FIELDS)  # every kinematic key has its variables
        assert ds.sizes == {"trajectory": 3, "time": 40, "team": 1, "tracker": 1}
        assert list(ds["role"].values) == ["L", "C", "R"]
        units = {name: ds[name].attrs.get("units") for name in ds.variables}
        assert units["time"] == "s" and units["true_x"] == units["estimate_y"] == "m"
        assert units["measured_u"] == units["V"] == "m s-1" and units["theta"] == "rad"
        assert units["c_error"] == units["estimate_error"] == "m"
        assert units["mode"] is None and units["straddle_ok"] is None
        assert all(ds[name].attrs.get("long_name") for name in ds.variables)
        assert ds["mode"].attrs["flag_meanings"].split() == ["passive", "active", "tracker",
                                                             "hold"]
        assert ds.attrs["Conventions"] == "CF-1.8" and ds.attrs["featureType"] == "trajectory"
        assert (ds.attrs["scenario"], int(ds.attrs["seed"])) == ("star", 7)
        assert ds.attrs["testbed_version"] == __version__ and ds.attrs["status"] == "completed"
        assert ds.attrs["control_period"] == pytest.approx(0.1)
        assert ds.attrs["history"].endswith(f"testbed run star --set duration=4 --set "
                                            f"noise.measurement=0.01 --seed 7 --out {run} "
                                            f"--quiet")
        # what a CF-aware tool finds by the conventions alone
        assert ds.cf.cf_roles == {"trajectory_id": ["trajectory"]}
        assert ds.cf["T"].name == "time" and ds.cf.standard_names["time"] == ["time"]


def test_a_run_in_paper_units_says_so_and_an_arena_run_splits_its_wheels(tmp_path):
    gyre = tmp_path / "gyre"
    assert main(["run", "double-gyre", "--set", "duration=1", "--out", str(gyre),
                 "--quiet"]) == 0
    ds, series = _read_back(gyre)
    with ds:
        _assert_equal_to_npz(ds, series)
        assert ds["time"].attrs["units"] == ds["true_x"].attrs["units"] == "1"
        assert ds["measured_u"].attrs["units"] == "1"
    arena = tmp_path / "arena"
    assert main(["run", "arena-star", "--set", "duration=1", "--out", str(arena),
                 "--quiet"]) == 0
    ds, series = _read_back(arena)
    with ds:
        _assert_equal_to_npz(ds, series)
        assert {"wheel_speed", "motor_torque", "drive_saturated"} <= set(series)
        assert ds["wheel_speed_left"].attrs["units"] == "rad s-1"
        assert ds["motor_torque_right"].attrs["units"] == "N m"
        assert ds.attrs["backend"] == "pybullet"


def test_a_series_the_table_does_not_name_is_written_whole(tmp_path):
    t = np.arange(4) * 0.5
    series = {"t": t, "true_xy": np.zeros((4, 2, 2)), "battery": np.arange(8.0).reshape(4, 2),
              "odometry": np.arange(24, dtype=np.int64).reshape(4, 2, 3)}
    write_netcdf(tmp_path / "run.nc", series, ["L", "R"], [slice(0, 2)], Units("m", "s"),
                 {"scenario": "made", "git_commit": None})
    with xr.open_dataset(tmp_path / "run.nc") as ds:
        _assert_equal_to_npz(ds, series)
        assert ds["odometry"].dims == ("time", "odometry_axis1", "odometry_axis2")
        assert "units" not in ds["battery"].attrs
        assert ds.attrs["scenario"] == "made" and "git_commit" not in ds.attrs
