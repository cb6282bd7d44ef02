"""``testbed flows``, ``testbed ftle`` and ``testbed pim``: outputs, shapes and errors."""

from __future__ import annotations

import numpy as np
import pytest

from testbed.cli import main
from testbed.flows import FLOWS, flow_parameters


def run(argv, capsys):
    """(exit code, stdout, stderr) of the console script, argparse exits included."""
    try:
        code = main(argv)
    except SystemExit as done:
        code = done.code
    out, err = capsys.readouterr()
    return code, out, err


def test_flows_lists_every_flow_with_its_defaults(capsys):
    code, out, _ = run(["flows"], capsys)
    assert code == 0
    for slug in FLOWS.names():
        assert f"{slug}:" in out
        for name, default in flow_parameters(slug).items():
            shown = "(required)" if default is None else repr(default)
            assert f"    {name} = {shown}" in out


def test_ftle_writes_the_documented_arrays(tmp_path, capsys):
    out_dir = tmp_path / "saddle"
    code, out, err = run(["ftle", "saddle", "--grid", "13x15", "--T", "2", "--out",
                          str(out_dir)], capsys)
    assert (code, err) == (0, "")
    assert str(out_dir / "ftle.npz") in out
    with np.load(out_dir / "ftle.npz") as data:
        assert data["x"].shape == (13,) and data["y"].shape == (15,)
        assert data["ftle"].shape == (15, 13)
        assert np.max(np.abs(data["ftle"] - 0.2)) < 1e-3
        assert float(data["T"]) == 2.0 and not bool(data["backward"])
    assert (out_dir / "ftle.png").stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["saddle"]


def test_ftle_backward_with_parameters(tmp_path, capsys):
    out_dir = tmp_path / "gyre"
    code, _, err = run(["ftle", "double-gyre", "--param", "eps=0", "--param", "A=0.2",
                        "--grid", "21x11", "--T", "2", "--backward", "--out", str(out_dir)],
                       capsys)
    assert (code, err) == (0, "")
    with np.load(out_dir / "ftle.npz") as data:
        assert data["ftle"].shape == (11, 21)
        assert bool(data["backward"])
        np.testing.assert_allclose(data["x"], np.linspace(0, 2, 21))


def test_pim_writes_the_manifold(tmp_path, capsys):
    out_dir = tmp_path / "pim"
    code, out, err = run(["pim", "saddle", "--segment", "1.9,3.5,2.95,3.6", "--region",
                          "0,4.8,0.5,5.4", "--out", str(out_dir)], capsys)
    assert (code, err) == (0, "")
    assert "points" in out
    with np.load(out_dir / "manifold.npz") as data:
        points = data["points"]
    assert points.ndim == 2 and points.shape[1] == 2 and len(points) > 10
    assert np.max(np.abs(points[:, 0] - 2.4)) < 1e-4
    assert (out_dir / "manifold.png").stat().st_size > 0


def test_pim_backward_gives_the_unstable_manifold(tmp_path, capsys):
    out_dir = tmp_path / "unstable"
    code, _, err = run(["pim", "saddle", "--segment", "1.0,2.2,1.1,3.1", "--backward", "--out",
                        str(out_dir)], capsys)
    assert (code, err) == (0, "")
    with np.load(out_dir / "manifold.npz") as data:
        assert np.max(np.abs(data["points"][:, 1] - 2.7)) < 1e-4


BAD = {
    "unknown flow": ["ftle", "nosuch"],
    "param without =": ["ftle", "saddle", "--param", "rate"],
    "unknown param": ["ftle", "saddle", "--param", "speed=1"],
    "bad param value": ["ftle", "saddle", "--param", "rate=-1"],
    "param twice": ["ftle", "saddle", "--param", "rate=1", "--param", "rate=2"],
    "grid word": ["ftle", "saddle", "--grid", "20by10"],
    "grid too small": ["ftle", "saddle", "--grid", "2x10"],
    "negative T": ["ftle", "saddle", "--T", "-1"],
    "T not a number": ["ftle", "saddle", "--T", "soon"],
    "t0 not finite": ["ftle", "saddle", "--t0", "nan"],
    "segment of three numbers": ["pim", "saddle", "--segment", "1,2,3"],
    "segment of words": ["pim", "saddle", "--segment", "a,b,c,d"],
    "missing segment": ["pim", "saddle"],
    "empty region": ["pim", "saddle", "--segment", "1.9,3.5,2.95,3.6", "--region", "3,1,0,5"],
    "not straddling": ["pim", "saddle", "--segment", "2.5,3.5,2.95,3.6"],
    "zero-length segment": ["pim", "saddle", "--segment", "1,1,1,1"],
}


@pytest.mark.parametrize("argv", BAD.values(), ids=BAD.keys())
def test_bad_input_is_exit_code_2_and_one_line(argv, tmp_path, capsys):
    out_dir = tmp_path / "out"
    code, out, err = run([*argv, "--out", str(out_dir)], capsys)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and "error" in err
    assert list(tmp_path.iterdir()) == []


def test_existing_output_needs_force(tmp_path, capsys):
    out_dir = tmp_path / "field"
    argv = ["ftle", "saddle", "--grid", "5x5", "--T", "1", "--out", str(out_dir)]
    assert run(argv, capsys)[0] == 0
    code, _, err = run(argv, capsys)
    assert code == 2 and "already exists" in err and len(err.strip().splitlines()) == 1
    assert run([*argv, "--force"], capsys)[0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["field"]
