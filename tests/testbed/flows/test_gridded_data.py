"""Gridded flows from data: whole-span runs, FTLE and PIM on a grid, NetCDF and PIV
readers, no-go (NaN) cells, and the errors of bad files (testbed.flows.gridded and
testbed.flows.data)."""

import json
import math
import subprocess
import sys
from pathlib import Path

import dask.array
import numpy as np
import pytest
import xarray as xr

import testbed
from testbed.cli import main
from testbed.errors import UsageError
from testbed.flows import Box, FlowError, GriddedFlow, make_flow, sample_grid
from testbed.flows.data import Grid, open_netcdf, read_netcdf, read_piv
from testbed.flows.data.netcdf import netcdf_engine
from testbed.groundtruth.ftle import Grid as FtleGrid
from testbed.groundtruth.ftle import ftle
from testbed.groundtruth.integrate import advect, escape_times, flow_rate
from testbed.run.rundir import execute
from testbed.settings.scenario import load_scenario, resolved_table

CHECKOUT = Path(testbed.__file__).resolve().parents[1]
SHADDEN = {"A": 0.1, "eps": 0.25, "omega": 2 * math.pi / 10}


def _cf(path: Path, u, v, coords: dict, dims=("time", "y", "x"), units="m/s",
        names=("u", "v")) -> Path:
    """A CF file with velocity ``u``, ``v`` of ``dims`` (standard names, ``units``)."""
    data = {name: (dims, np.asarray(c), {"standard_name": sn, "units": units})
            for name, c, sn in zip(names, (u, v), ("eastward_sea_water_velocity",
                                                   "northward_sea_water_velocity"), strict=True)}
    xr.Dataset(data, coords=coords).to_netcdf(path, engine="h5netcdf")
    return path


def _time(values, units="seconds since 2000-01-01 00:00:00", calendar="standard") -> tuple:
    return ("time", np.asarray(values, dtype=float),
            {"standard_name": "time", "units": units, "calendar": calendar})


def _shadden_file(tmp_path: Path, h: float = 0.02, dt: float = 0.05, t1: float = 6.0) -> Path:
    """The Shadden double gyre on x, y in metres and ``seconds since`` times (1 unit = 1 m, 1 s)."""
    flow = make_flow("double-gyre", **SHADDEN)
    x, y = np.arange(0, 2 + h / 2, h), np.arange(0, 1 + h / 2, h)
    t = np.arange(0, t1 + dt / 2, dt)
    tt, yy, xx = np.meshgrid(t, y, x, indexing="ij")
    uv = flow.velocity(tt, np.stack([xx, yy], axis=-1))
    return _cf(tmp_path / "shadden.nc", uv[..., 0], uv[..., 1],
               {"time": _time(t), "y": ("y", y, {"units": "m"}), "x": ("x", x, {"units": "m"})})


# --- the done-when: a gridded copy of the wind-driven gyre reproduces the analytic run ---------

def _before_first_loss(run: Path) -> tuple[float, float]:
    """(straddle fraction, mean C error before the first straddle loss) of a run directory."""
    summary = json.loads((run / "summary.json").read_text())
    with np.load(run / "run.npz") as data:
        t, c_error = data["t"], data["c_error"][:, 0]
    loss = summary["metrics"]["first_straddle_loss_t"]
    before = t < loss if loss is not None else np.ones(len(t), dtype=bool)
    return summary["metrics"]["straddle_fraction"], float(c_error[before].mean())


def test_a_gridded_copy_of_the_wind_driven_gyre_reproduces_the_analytic_run(tmp_path):
    scn = load_scenario("double-gyre", seed=0)
    flow = make_flow(scn.flow.slug, **{k: getattr(scn.flow.params, k)
                                       for k in ("A", "mu", "eps", "omega", "psi", "s")})
    box = flow.domain
    path = sample_grid(flow, tmp_path / "gyre.npz",
                       np.linspace(box.xmin, box.xmax, round(box.width / 0.25) + 1),
                       np.linspace(box.ymin, box.ymax, round(box.height / 0.25) + 1),
                       np.linspace(0.0, 20.0, 201))
    grid = [f"flow.slug = {json.dumps('gridded')}", f"flow.path = {json.dumps(str(path))}"]
    execute(scn, tmp_path / "analytic", figures=False)
    gridded = load_scenario("double-gyre", grid, seed=0)
    summary = execute(gridded, tmp_path / "gridded", figures=False)
    assert summary["status"] == "completed" and summary["faults"] == []
    straddle_a, error_a = _before_first_loss(tmp_path / "analytic")
    straddle_g, error_g = _before_first_loss(tmp_path / "gridded")
    assert straddle_g == pytest.approx(straddle_a, rel=0.01)
    assert error_g == pytest.approx(error_a, rel=0.01)
    # FTLE with the default settings over the grid's first 3 time units, which start at t0 = 0:
    # the flow-rate step no longer probes t0 - 1e-6
    out = tmp_path / "ftle"
    assert main(["ftle", "gridded", "--param", f"path={path}", "--T", "3", "--grid", "41x21",
                 "--out", str(out)]) == 0
    assert any(out.iterdir())


def test_the_flow_rate_never_probes_outside_the_integration_interval(tmp_path):
    flow = make_flow("gridded", path=str(sample_grid(make_flow("double-gyre", **SHADDEN),
                                                     tmp_path / "g", 21, 11,
                                                     np.linspace(0, 2, 21))))
    assert flow_rate(flow, 0.0, 2.0) > 0  # forward from the first layer
    assert flow_rate(flow, 2.0, -2.0) > 0  # backward from the last
    with pytest.raises(FlowError, match=r"t = 2\.5 is outside the grid's t span \[0, 2\]"):
        flow_rate(flow, 0.5, 2.0)


# --- NetCDF ------------------------------------------------------------------------------------

def test_a_netcdf_shadden_gyre_gives_the_analytic_ftle_within_the_interpolation_error(tmp_path):
    nc = make_flow("gridded", path=str(_shadden_file(tmp_path)))
    analytic = make_flow("double-gyre", **SHADDEN)
    nodes = FtleGrid.covering(analytic.domain, 81)
    sigma_nc = ftle(nc, nodes, 0.0, 5.0)
    sigma = ftle(analytic, nodes, 0.0, 5.0, boundary="stop")
    # the file holds the analytic field at its nodes: the interpolant of a sampled .npz (times
    # decoded through CF dates are exact to a microsecond)
    npz = make_flow("gridded", path=str(sample_grid(analytic, tmp_path / "s", nc.x, nc.y, nc.t)))
    assert np.allclose(sigma_nc, ftle(npz, nodes, 0.0, 5.0), rtol=0, atol=1e-9)
    # and the analytic FTLE up to the trilinear interpolation error of a 0.02 x 0.05 grid
    # (measured: median 1.6e-4, 95th percentile 6.4e-4, max 1.6e-3, on a field of range 0.81)
    inner = (slice(2, -2), slice(2, -2))
    diff = np.abs(sigma_nc - sigma)[inner]
    assert np.median(diff) < 5e-4 and np.percentile(diff, 95) < 2e-3 and diff.max() < 5e-3
    assert np.corrcoef(sigma_nc[inner].ravel(), sigma[inner].ravel())[0, 1] > 0.9999


def test_lon_lat_map_to_metres_on_the_tangent_plane(tmp_path):
    lon, lat = np.array([10.0, 10.1, 10.2]), np.array([50.0, 50.1])
    u = np.ones((1, 2, 3))
    path = _cf(tmp_path / "ll.nc", u, 2 * u, {
        "time": _time([0.0]),
        "lat": ("lat", lat, {"standard_name": "latitude", "units": "degrees_north"}),
        "lon": ("lon", lon, {"standard_name": "longitude", "units": "degrees_east"})},
        dims=("time", "lat", "lon"))
    grid = read_netcdf(str(path), origin_lon=10.0, origin_lat=50.0)
    # by hand: x = R cos(50 deg) (0.2 deg) pi / 180 = 6371008.8 * 0.6427876 * 0.0034906585 m,
    # y = R (0.1 deg) pi / 180 = 6371008.8 * 0.0017453293 m
    assert grid.x[-1] == pytest.approx(14294.96, abs=0.01)
    assert grid.y[-1] == pytest.approx(11119.51, abs=0.01)
    assert grid.x[0] == 0.0 and grid.y[0] == 0.0
    with pytest.raises(FlowError, match="ll.nc: key 'flow.origin_lon': a lon/lat file needs"):
        read_netcdf(str(path))


@pytest.mark.parametrize(("units", "factor"), [("m/s", 1.0), ("cm/s", 0.01), ("m s-1", 1.0),
                                               ("mm s-1", 0.001), ("knots", 1852 / 3600)])
def test_velocity_units_are_converted_to_metres_per_second(tmp_path, units, factor):
    u = np.full((1, 2, 2), 10.0)
    path = _cf(tmp_path / "u.nc", u, -u, {"time": _time([0.0]), "y": ("y", [0.0, 1.0]),
                                          "x": ("x", [0.0, 1.0])}, units=units)
    grid = read_netcdf(str(path))
    assert np.allclose(grid.u, 10.0 * factor) and np.allclose(grid.v, -10.0 * factor)


def test_cf_calendars_decode_to_seconds_since_the_epoch(tmp_path):
    u = np.zeros((3, 2, 2))
    coords = {"time": _time([0.0, 24.0, 48.0], "hours since 2004-02-27 00:00", "noleap"),
              "y": ("y", [0.0, 1.0]), "x": ("x", [0.0, 1.0])}
    path = _cf(tmp_path / "noleap.nc", u, u, coords)
    assert np.array_equal(read_netcdf(str(path)).t, [0.0, 86400.0, 172800.0])
    # 2004 is a leap year, but not in the noleap calendar: Feb 27 is 2 days before Mar 1
    t = read_netcdf(str(path), epoch="2004-03-01").t
    assert np.array_equal(t, [-172800.0, -86400.0, 0.0])
    with pytest.raises(FlowError, match="key 'flow.epoch'"):
        read_netcdf(str(path), epoch="not a date")


def test_the_reader_is_lazy_and_cuts_region_time_and_depth_before_reading(tmp_path):
    t, z = np.arange(10) * 3600.0, np.array([0.5, 10.0, 50.0])
    y, x = np.arange(20.0) * 100, np.arange(30.0) * 100
    tt, zz, yy, xx = np.meshgrid(t, z, y, x, indexing="ij")
    u = xx + 1e-3 * tt + 1e5 * zz  # tells each node apart
    path = _cf(tmp_path / "big.nc", u, -u, {
        "time": _time(t), "depth": ("depth", z, {"standard_name": "depth", "units": "m"}),
        "y": ("y", y, {"units": "m"}), "x": ("x", x, {"units": "m"})},
        dims=("time", "depth", "y", "x"))
    cut = open_netcdf(str(path), depth=8.0, region=(250.0, 1000.0, 0.0, 300.0),
                      time_window=(3600.0, 7200.0))
    try:
        assert isinstance(cut.dataset["u"].data, dask.array.Array)  # the file, never read
        assert isinstance(cut.u.data, dask.array.Array)  # the cut, not yet read
        assert cut.u.shape == (2, 4, 9) and cut.depth == 10.0  # nearest level
        grid = cut.load()
    finally:
        cut.dataset.close()
    assert np.array_equal(grid.x, x[2:11]) and np.array_equal(grid.y, y[:4])
    assert np.array_equal(grid.t, [0.0, 3600.0])  # seconds since the first kept time
    assert np.allclose(grid.u, u[1:3, 1, :4, 2:11])
    with pytest.raises(FlowError, match="key 'flow.depth': 3 depth levels"):
        read_netcdf(str(path))


def test_bad_netcdf_files_are_one_line_errors_naming_the_file_and_key(tmp_path, capsys):
    coords = {"time": _time([0.0]), "y": ("y", [0.0, 1.0]), "x": ("x", [0.0, 1.0])}
    u = np.ones((1, 2, 2))
    furlongs = _cf(tmp_path / "furlongs.nc", u, u, coords, units="furlongs/fortnight")
    with pytest.raises(FlowError, match=r"furlongs.nc: variable 'u' \(flow.u_var\): unknown "
                                        r"units 'furlongs/fortnight'; known: m/s"):
        read_netcdf(str(furlongs))
    plain = tmp_path / "plain.nc"
    xr.Dataset({"water_u": (("time", "y", "x"), u, {"units": "m/s"})},
               coords=coords).to_netcdf(plain, engine="h5netcdf")
    with pytest.raises(FlowError, match="plain.nc: key 'flow.u_var': no variable of "
                                        "standard_name eastward_sea_water_velocity"):
        read_netcdf(str(plain))
    with pytest.raises(FlowError, match="key 'flow.u_var': no variable 'uo'; variables: "
                                        "water_u"):
        read_netcdf(str(plain), u_var="uo", v_var="water_u")
    argv = ["ftle", "gridded", "--param", f"path={furlongs}", "--out", str(tmp_path / "f")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "unknown units" in err and "Traceback" not in err


def test_netcdf_settings_are_refused_for_other_formats(tmp_path):
    path = sample_grid(make_flow("double-gyre", **SHADDEN), tmp_path / "g", 5, 3,
                       np.linspace(0, 1, 3))
    with pytest.raises(UsageError, match="key 'u_var' is read only for NetCDF files"):
        make_flow("gridded", path=str(path), u_var="uo")
    with pytest.raises(UsageError, match="key 'frame_interval' is read only for PIV files"):
        make_flow("gridded", path=str(path), frame_interval=1.0)


# --- the shipped NetCDF scenario and the example script ---------------------------------------

def test_the_example_script_writes_the_file_the_gyre_netcdf_scenario_runs_on(tmp_path):
    nc = tmp_path / "gyre.nc"
    subprocess.run([sys.executable, str(CHECKOUT / "examples" / "make_gyre_netcdf.py"), str(nc)],
                   check=True, capture_output=True)
    shipped = load_scenario("gyre-netcdf", seed=0)
    made = load_scenario("gyre-netcdf", [f"flow.path = {json.dumps(str(nc))}"], seed=0)
    assert made.flow.params.path == str(nc)
    shipped_flow, made_flow = (GriddedFlow(s.flow.params) for s in (shipped, made))
    assert np.array_equal(shipped_flow.grid.u, made_flow.grid.u)
    assert np.array_equal(shipped_flow.x, made_flow.x) and np.array_equal(shipped_flow.t,
                                                                          made_flow.t)
    # the file spans 100 km x 50 km and 15 days; cm/s read as m/s, at most about 43 cm/s
    assert made_flow.domain.xmax == pytest.approx(1e5) and made_flow.domain.ymax == pytest.approx(
        5e4)
    assert made_flow.t[-1] == 15 * 86400.0 and 0.4 < np.abs(made_flow.grid.v).max() < 0.45
    # the run: the double-gyre scenario in km and days
    summary = execute(made, tmp_path / "run", figures=False)
    assert summary["status"] == "completed" and summary["metrics"]["straddle_fraction"] > 0.5
    data = resolved_table(made, {})["provenance"]["data"]["flow.path"]
    assert data["path"] == str(nc)


@pytest.mark.parametrize("kind", ["NETCDF3_CLASSIC", "NETCDF3_64BIT"])
def test_a_netcdf3_copy_of_the_shipped_file_gives_the_same_flow(tmp_path, kind):
    shipped = load_scenario("gyre-netcdf", seed=0)
    copy = tmp_path / "gyre3.nc"
    with xr.open_dataset(shipped.flow.params.path, engine="h5netcdf", decode_cf=False) as raw:
        assert raw["uo"].dtype == np.int16  # the packed values are copied as they are
        raw.to_netcdf(copy, engine="scipy", format=kind)
    assert copy.read_bytes()[:4] == (b"CDF\x01" if kind == "NETCDF3_CLASSIC" else b"CDF\x02")
    assert netcdf_engine(str(copy)) == "scipy"
    assert netcdf_engine(shipped.flow.params.path) == "h5netcdf"
    made = load_scenario("gyre-netcdf", [f"flow.path = {json.dumps(str(copy))}"], seed=0)
    four, three = (GriddedFlow(s.flow.params) for s in (shipped, made))
    for axis in ("t", "x", "y"):
        assert np.array_equal(getattr(four, axis), getattr(three, axis))
    assert np.array_equal(four.grid.u, three.grid.u) and np.array_equal(four.grid.v, three.grid.v)
    points = np.array([[1.0e4, 2.0e4], [7.3e4, 4.1e4]])
    assert np.array_equal(four.velocity(3.3e5, points), three.velocity(3.3e5, points))
    assert np.abs(three.grid.u).max() > 0.1  # cm/s unpacked and converted, not raw int16


def test_a_file_that_is_neither_netcdf4_nor_netcdf3_is_one_line_naming_it(tmp_path, capsys):
    text = tmp_path / "notes.nc"
    text.write_text("u v\n1 2\n")
    with pytest.raises(FlowError, match=r"notes.nc: is neither NetCDF4 \(HDF5\) nor NetCDF3: "
                                        r"its first bytes are b'u v\\n'"):
        read_netcdf(str(text))
    cdf5 = tmp_path / "big.nc"
    cdf5.write_bytes(b"CDF\x05" + bytes(60))
    with pytest.raises(FlowError, match="big.nc: is NetCDF3 CDF-5"):
        read_netcdf(str(cdf5))
    argv = ["ftle", "gridded", "--param", f"path={text}", "--out", str(tmp_path / "f")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "neither NetCDF4" in err and "Traceback" not in err
    assert not (tmp_path / "f").exists()


# --- PIV ---------------------------------------------------------------------------------------

def _piv_frame(path: Path, t: float, mask_at=None) -> None:
    x, y = np.meshgrid(np.arange(4) * 0.01, np.arange(3) * 0.01)
    u, v = x + t, -y
    mask = np.zeros_like(x)
    if mask_at is not None:
        mask[mask_at] = 1
    rows = np.column_stack([a.ravel() for a in (x, y, u, v, np.zeros_like(x), mask)])
    np.savetxt(path, rows[::-1], header="x y u v flags mask")  # any row order


def test_piv_frames_are_one_grid_and_masked_vectors_are_nan(tmp_path):
    for k in range(3):
        _piv_frame(tmp_path / f"frame_{k:03d}.txt", k * 0.5, mask_at=(1, 2) if k == 1 else None)
    grid = read_piv(str(tmp_path / "frame_*.txt"), frame_interval=0.5)
    assert grid.u.shape == (3, 3, 4) and np.array_equal(grid.t, [0.0, 0.5, 1.0])
    assert np.allclose(grid.x, [0, 0.01, 0.02, 0.03]) and np.allclose(grid.y, [0, 0.01, 0.02])
    assert np.isnan(grid.u[1, 1, 2]) and np.isnan(grid.v[1, 1, 2])
    assert np.isnan(grid.u).sum() == 1
    assert grid.u[2, 0, 3] == pytest.approx(0.03 + 1.0)
    flow = make_flow("gridded", path=str(tmp_path / "frame_*.txt"), frame_interval=0.5)
    assert flow.velocity(0.25, np.array([0.005, 0.005]))[0] == pytest.approx(0.005 + 0.25)
    with pytest.raises(FlowError, match="key 'flow.frame_interval': 3 PIV frames"):
        read_piv(str(tmp_path / "frame_*.txt"), None)


# --- no-go cells -------------------------------------------------------------------------------

def _saddle_with_land(tmp_path: Path) -> Path:
    """The arena saddle on a 0.2 m grid with a coast (NaN nodes) west of its stable manifold
    x = 2.4: nodes x <= 1.8, y <= 3.8, so no-go cells reach x = 2.0 and y = 4.0 and whatever
    leaves D = [1.2, 3.6] x [0.5, 5] westward from near the manifold runs aground first."""
    path = sample_grid(make_flow("saddle", rate=0.2), tmp_path / "saddle", 25, 28)
    arrays = dict(np.load(path))
    land = (slice(None), slice(0, 20), slice(0, 10))
    arrays["u"][land] = np.nan
    arrays["v"][land] = np.nan
    np.savez(path, **arrays)
    return path


SADDLE = """
name = "saddle-land"
duration = 12.0

[flow]
slug = "gridded"
path = "{path}"

[truth]
kind = "pim"
region = [1.2, 3.6, 0.5, 5.0]
half_width = 0.1
every = 10.0
horizon = 15.0
levels = 5

[strategy]
d_min = 0.5
d_max = 1.0

[start]
points = [[2.4, 4.5]]
"""


def test_a_robot_that_reaches_a_nan_cell_runs_aground_and_stops(tmp_path):
    scenario = tmp_path / "land.toml"
    scenario.write_text(SADDLE.format(path=_saddle_with_land(tmp_path).name))
    summary = execute(load_scenario(str(scenario), seed=0), tmp_path / "run", figures=False)
    aground = [f for f in summary["faults"] if f["kind"] == "aground"]
    assert len(aground) == 1 and aground[0]["robot"] == 0  # L, on the land's side
    assert "no-go cell" in aground[0]["detail"]
    with np.load(tmp_path / "run" / "run.npz") as data:
        t, xy = data["t"], data["true_xy"]
    after = t >= aground[0]["t"]
    assert after.sum() > 10 and np.all(xy[after, 0] == xy[after][0, 0])  # it stays put
    assert np.ptp(xy[after, 1], axis=0).max() > 0.1  # C and R go on
    assert np.all(np.isfinite(xy))


def test_ground_truth_takes_a_nan_cell_as_leaving_the_domain(tmp_path):
    flow = make_flow("gridded", path=str(_saddle_with_land(tmp_path)))
    start = np.array([[1.5, 4.5], [3.0, 4.5]])  # above the land, and east of the manifold
    end = advect(flow, start, 0.0, 10.0)
    assert np.all(np.isfinite(end))
    assert end[0, 1] > 4.0 - 0.2 and np.isfinite(flow.velocity(0.0, end[0])).all()
    # the numpy engine's RK4 stages may probe past the wall: it needs the clamping flow
    clamped = make_flow("gridded", path=flow.params.path, extrapolate="clamp")
    for engine, f in (("numba", flow), ("numpy", clamped)):
        times, walls = escape_times(f, start, 0.0, flow.domain, 50.0, engine=engine)
        assert walls[0] == 4 and 0 <= times[0] < 10  # NO_GO, to one RK4 step
        assert walls[1] == 1  # leaves by xmax
    sigma = ftle(flow, FtleGrid.covering(flow.domain, 41), 0.0, 5.0)
    assert np.isfinite(sigma).mean() > 0.9


def test_a_pybullet_robot_that_reaches_a_nan_cell_stops(tmp_path):
    from testbed.sim.pybullet_sim import PyBulletSimulator

    x, y = np.linspace(0, 4.8, 25), np.linspace(0, 5.4, 28)
    u = np.full((1, 28, 25), 0.1)
    u[0, :, 15:] = np.nan  # land east of x = 2.8
    flow = GriddedFlow.from_grid(Grid(np.zeros(1), x, y, u, np.zeros_like(u)))
    sim = PyBulletSimulator(flow, 2)
    try:
        sim.reset(np.array([[2.0, 1.0, 0.0], [0.5, 3.0, math.pi]]), 0.0)
        for _ in range(100):
            pose = sim.poses()
            sim.step(np.array([0.0, 0.0]), np.array([0.0, math.pi]), pose)
    finally:
        sim.close()
    kinds = [(f.robot, f.kind) for f in sim.faults]
    assert kinds.count((0, "aground")) == 1 and (1, "aground") not in kinds
    end = sim.poses()
    assert 2.5 < end[0, 0] < 2.85  # carried east by the current, stopped at the land
    assert end[1, 0] > 0.5 + 0.1 * 10 * 0.8  # robot 1 drifts on in the current


# --- leaving the grid --------------------------------------------------------------------------

def test_a_run_longer_than_the_grid_is_refused_naming_the_time_and_span(tmp_path, capsys):
    sample_grid(make_flow("saddle", rate=0.2), tmp_path / "saddle", 25, 28, np.linspace(0, 5, 6))
    scenario = tmp_path / "short.toml"
    scenario.write_text(SADDLE.format(path="saddle.npz"))
    with pytest.raises(UsageError, match=r"the run's time \[0, 12\] is not covered by the flow "
                                         r"\(key 'duration'\): .*t = 12 is outside the grid's t "
                                         r"span \[0, 5\]"):
        load_and_build(scenario)
    assert main(["run", str(scenario), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "t span [0, 5]" in err
    assert not (tmp_path / "run").exists()


def load_and_build(scenario: Path) -> None:
    from testbed.run.world import build_world

    with build_world(load_scenario(str(scenario))):
        pass


def test_a_robot_leaving_the_grid_is_a_fault_naming_the_point_and_the_span():
    from testbed.sim.kinematic import KinematicSimulator
    from testbed.sim.settings import KinematicSettings

    x, y = np.linspace(0, 4.8, 25), np.linspace(0, 5.4, 28)
    u = np.zeros((1, 28, 25))
    flow = GriddedFlow.from_grid(Grid(np.zeros(1), x, y, u, u))
    sim = KinematicSimulator(flow, KinematicSettings(), 0.1, 0.0, np.random.default_rng(0))
    sim.reset(np.array([[4.7, 1.0, 0.0], [2.0, 1.0, 0.0]]), 0.0)
    for _ in range(3):
        sim.step(np.array([1.0, 0.0]), np.zeros(2), sim.poses())
    faults = [(f.robot, f.kind, f.detail) for f in sim.faults]
    assert faults == [(0, "left_domain", "at (4.9, 1), outside the flow's domain [0, 4.8] x "
                                         "[0, 5.4]")]


def test_piv_frames_named_by_a_glob_are_recorded_with_one_sha256(tmp_path):
    import hashlib

    for k in range(2):
        _piv_frame(tmp_path / f"frame_{k}.txt", k * 0.5)
    scenario = tmp_path / "piv.toml"
    scenario.write_text(SADDLE.replace('path = "{path}"', 'path = "frame_*.txt"\n'
                                                         'frame_interval = 0.5'))
    scn = load_scenario(str(scenario))
    lines = "".join(f"{hashlib.sha256((tmp_path / f'frame_{k}.txt').read_bytes()).hexdigest()}"
                    f"  frame_{k}.txt\n" for k in range(2))
    data = resolved_table(scn, {})["provenance"]["data"]["flow.path"]
    assert data == {"path": str(tmp_path / "frame_*.txt"),
                    "sha256": hashlib.sha256(lines.encode()).hexdigest()}
    (tmp_path / "frame_*.txt").with_name("frame_2.txt").write_text("")
    assert load_scenario(str(scenario)).data_files["flow.path"].sha256 != data["sha256"]


def test_pim_escape_times_stop_at_the_end_of_the_data(tmp_path):
    from testbed.groundtruth.pim import default_t_max, refine_triple

    path = sample_grid(make_flow("saddle", rate=0.2), tmp_path / "saddle", 25, 28,
                       np.linspace(0, 30, 31))
    flow = make_flow("gridded", path=str(path))
    assert math.isfinite(default_t_max(flow, 30.0, flow.domain))  # its rate from [29, 30]
    region = Box(1.4, 3.4, 0.5, 5.4)  # the segment's ends leave it within the 5 s left
    triple = refine_triple(flow, [[2.0, 4.5], [2.8, 4.5]], t=25.0, region=region, t_max=15.0,
                           tol=1e-3)
    assert triple.t_max == 5.0  # capped at the grid's last time, never asked beyond it
    assert abs(triple.centre[0] - 2.4) < 0.05
