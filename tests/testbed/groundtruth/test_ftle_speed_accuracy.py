"""The fast FTLE path's accuracy (its speed is benchmarks/ftle_double_gyre.py's job): the
vectorizable sin and cos, the lock-step kernel against the exact one, fixed DOP853 steps against
their error model on the linear saddle (an exact answer), and the benchmark gyre against scipy."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from testbed.cli import main
from testbed.flows import make_flow, sample_grid
from testbed.flows._kernels import sincos
from testbed.groundtruth import Grid, advect, ftle, ftle_from_flow_map, ftle_series
from testbed.groundtruth.integrate import (
    _dop853_error,
    dop853_steps,
    integration_box,
    scheme_for,
)

RATE, X0, Y0 = 0.2, 2.4, 2.7
ENGINES = ("numba", "numpy")


@pytest.fixture(scope="module")
def saddle():
    return make_flow("saddle")


@pytest.fixture(scope="module")
def gyre():
    return make_flow("double-gyre", A=0.1, eps=0.25, omega=math.pi / 5)


@numba.njit
def _sincos_loop(z):
    s, c = np.empty_like(z), np.empty_like(z)
    for i in range(z.size):
        s[i], c[i] = sincos(z[i])
    return s, c


def test_sincos_is_libm_to_the_last_bits():
    z = np.concatenate([np.linspace(-1e5, 1e5, 400_001), np.linspace(-7, 7, 100_001),
                        np.pi / 4 * np.arange(-40, 41)])
    s, c = _sincos_loop(z)
    assert np.max(np.abs(s - np.sin(z))) <= 2.3e-16
    assert np.max(np.abs(c - np.cos(z))) <= 2.3e-16


def test_lockstep_kernel_is_the_formula(gyre):
    exact, inline = gyre.compiled(), gyre.compiled(inline=True)
    rng = np.random.default_rng(0)
    for t, x, y in rng.uniform([-20, -2, -1], [20, 4, 2], size=(200, 3)):
        u, v = inline.kernel(t, x, y, inline.params)
        ue, ve = exact.kernel(t, x, y, exact.params)
        assert abs(u - ue) <= 1e-15 and abs(v - ve) <= 1e-15
        np.testing.assert_allclose(gyre.velocity(t, [x, y]), [ue, ve], rtol=0, atol=1e-15)


def test_analytic_flows_take_dop853_and_gridded_ones_rk4(saddle, tmp_path):
    gridded = make_flow("gridded", path=str(sample_grid(saddle, tmp_path / "saddle", 9, 9)))
    assert scheme_for(saddle) == "dop853"
    assert scheme_for(gridded) == "rk4"
    assert scheme_for(saddle, "rk4") == "rk4"
    with pytest.raises(Exception, match="scheme must be one of"):
        scheme_for(saddle, "euler")


def test_dop853_steps_are_the_longest_the_model_allows(saddle):
    for tol in (1e-4, 1e-6, 1e-9):
        n, h = dop853_steps(saddle, 0.0, 10.0, tol=tol)
        assert h == pytest.approx(10.0 / n)
        assert RATE * _dop853_error(RATE * h) <= tol
        assert n == 1 or RATE * _dop853_error(RATE * 10.0 / (n - 1)) > tol
    assert dop853_steps(saddle, 0.0, -10.0, tol=1e-6) == (n := dop853_steps(
        saddle, 0.0, 10.0, tol=1e-6)[0], -10.0 / n)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("backward", [False, True])
def test_saddle_ftle_is_the_stability_function_exactly(saddle, engine, backward):
    # The saddle's flow map is linear, so its grid differences are exact and its FTLE by
    # fixed DOP853 steps is log R(r h) / h at every node: the error model, within tol of r.
    grid = Grid.covering(saddle.domain, 15)
    tol = 1e-4
    field = ftle(saddle, grid, 0.0, 5.0, backward=backward, tol=tol, engine=engine)
    n, h = dop853_steps(saddle, 0.0, 5.0, tol, integration_box(saddle))
    expected = RATE * (1 - _dop853_error(RATE * h)) if n > 0 else RATE
    assert 0 < RATE - field.min() <= tol
    np.testing.assert_allclose(field, expected, rtol=0, atol=1e-11)


@pytest.mark.parametrize("engine", ENGINES)
def test_dop853_stops_a_particle_where_it_crosses_the_wall(saddle, engine):
    # x(t) = 2.4 + 1.6 e^(0.2 t) reaches x = 4.8 at t = ln(1.5) / 0.2 = 2.03 and y stays y0.
    got = advect(saddle, [[4.0, Y0], [X0, 3.0]], 0.0, 5.0, boundary="stop", tol=1e-8,
                 engine=engine, scheme="dop853")
    assert got[0, 0] == pytest.approx(4.8, abs=1e-12)
    assert got[0, 1] == pytest.approx(Y0, abs=1e-12)
    assert got[1, 1] == pytest.approx(Y0 + 0.3 * math.exp(-1.0), abs=5e-8)  # tol T


def test_dop853_holds_a_particle_at_a_nan_cell(saddle, tmp_path):
    # The saddle sampled on a grid with land (NaN) at x <= 1.8, y <= 3.8: a particle above it
    # drifts down onto it and is held where that step began, finite, as by RK4.
    path = sample_grid(saddle, tmp_path / "saddle", 25, 28)
    arrays = dict(np.load(path))
    for key in ("u", "v"):
        arrays[key][:, 0:20, 0:10] = np.nan
    np.savez(path, **arrays)
    flow = make_flow("gridded", path=str(path))
    start = np.array([[1.5, 4.5], [3.0, 4.5]])
    end = advect(flow, start, 0.0, 10.0, scheme="dop853", engine="numba")
    assert np.all(np.isfinite(end))
    assert end[0, 1] > 4.0 - 0.2 and np.isfinite(flow.velocity(0.0, end[0])).all()
    assert end[1, 0] > 3.0  # east of the manifold it goes on east


@pytest.fixture(scope="module")
def gyre_reference(gyre):
    grid = Grid(gyre.domain, 41, 21)
    start = grid.points().reshape(-1, 2)
    sol = solve_ivp(lambda t, z: gyre.velocity(t, z.reshape(-1, 2)).ravel(), (0.0, 16.0),
                    start.ravel(), method="DOP853", rtol=1e-12, atol=1e-12)
    phi = sol.y[:, -1].reshape(grid.ny, grid.nx, 2)
    return grid, ftle_from_flow_map(phi, grid.x, grid.y, 16.0)


def test_default_gyre_ftle_meets_the_benchmark_error_everywhere(gyre, gyre_reference):
    # The benchmark's goal is numbacs' 2e-4 on 201 x 101; every interior node of a coarser grid
    # of the same gyre is within a quarter of it, and a 10x tighter tol is 10x closer.
    grid, ref = gyre_reference
    interior = (slice(1, -1), slice(1, -1))
    default = np.abs(ftle(gyre, grid, 0.0, 16.0) - ref)[interior].max()
    tight = np.abs(ftle(gyre, grid, 0.0, 16.0, tol=1e-6) - ref)[interior].max()
    assert default <= 5e-5
    assert tight <= default / 10


# --- time series -----------------------------------------------------------------------------


def test_series_is_the_separate_fields_bit_for_bit(gyre):
    grid = Grid(gyre.domain, 21, 11)
    t0s = [0.0, 2.5, 5.0]
    series = ftle_series(gyre, grid, t0s, 8.0, backward=True)
    assert series.shape == (3, grid.ny, grid.nx)
    for k, t0 in enumerate(t0s):
        assert np.array_equal(series[k], ftle(gyre, grid, t0, 8.0, backward=True))
    assert not np.array_equal(series[0], series[1])  # the gyre moves


def test_steady_series_repeats_its_one_field(saddle):
    grid = Grid.covering(saddle.domain, 9)
    series = ftle_series(saddle, grid, [0.0, 1.0], 5.0)
    assert np.array_equal(series[0], series[1])
    assert np.array_equal(series[1], ftle(saddle, grid, 1.0, 5.0))


def _cli(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as done:
        code = done.code
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_series_writes_one_field_per_t0(gyre, tmp_path, capsys):
    out_dir = tmp_path / "series"
    code, out, err = _cli(["ftle", "double-gyre", "--grid", "21x11", "--T", "8",
                           "--t0", "0:1:0.25", "--out", str(out_dir)], capsys)
    assert code == 0, err
    assert "4 fields" in out
    with np.load(out_dir / "ftle.npz") as data:
        np.testing.assert_array_equal(data["t0"], [0.0, 0.25, 0.5, 0.75])  # STOP excluded
        assert data["ftle"].shape == (4, 11, 21)
        grid = Grid(gyre.domain, 21, 11)
        assert np.array_equal(data["ftle"][2], ftle(make_flow("double-gyre"), grid, 0.5, 8.0))
    single = tmp_path / "single"
    assert _cli(["ftle", "double-gyre", "--grid", "21x11", "--T", "8", "--t0", "0.5",
                 "--out", str(single)], capsys)[0] == 0
    with np.load(single / "ftle.npz") as data:
        assert data["ftle"].shape == (11, 21) and data["t0"].shape == ()


BAD_T0 = {
    "word": "soon",
    "two parts": "0:10",
    "four parts": "0:10:1:2",
    "empty part": "0::1",
    "zero step": "0:10:0",
    "negative step": "0:10:-1",
    "stop before start": "10:0:1",
    "not finite": "0:inf:1",
    "nan": "nan",
    "too many fields": "0:1000:0.001",
}


@pytest.mark.parametrize("text", BAD_T0.values(), ids=BAD_T0.keys())
def test_bad_t0_is_exit_2_in_one_line(text, tmp_path, capsys):
    code, out, err = _cli(["ftle", "saddle", "--grid", "101x101", "--t0", text, "--out",
                           str(tmp_path / "out")], capsys)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "--t0" in err
    assert list(tmp_path.iterdir()) == []
