"""Quiet, safe edges of bad input: nothing printed before a command's one-line error (PyBullet's
banner, numpy's warnings), and a sweep that cleans up after itself (docs/design.md "Settings")."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings

import numpy as np

from testbed.arena.quiet_import import import_without_banner
from testbed.cli import main
from tests.cli_checks import one_line
from tests.testbed.flows.test_gridded_data import SADDLE

# --- PyBullet's banner -------------------------------------------------------------------------

def test_an_arena_error_is_one_line_without_pybullets_banner():
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    proc = subprocess.run([sys.executable, "-m", "testbed", "check", "arena-star",
                           "--set", "arena.gui=true"], capture_output=True, text=True, env=env)
    assert proc.returncode == 2
    assert proc.stdout == ""
    one_line(proc.stderr, "gui = true needs a display")


def test_the_quiet_import_drops_the_banner_only(tmp_path, monkeypatch, capfd):
    (tmp_path / "noisy_extension.py").write_text(
        "import ctypes, os\n"
        "ctypes.CDLL(None).printf(b'banner of the build\\n')  # C's buffered stdout\n"
        "os.write(1, b'a line on stdout\\n')\n"
        "os.write(2, b'a real warning\\n')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    module = import_without_banner("noisy_extension", "banner of")
    assert module.__name__ == "noisy_extension"
    out, err = capfd.readouterr()
    assert out == "a line on stdout\n" and err == "a real warning\n"


# --- gridded flows with no value ---------------------------------------------------------------

def _unsteady_grid(tmp_path, keep: tuple[slice, slice] | None = None):
    """An unsteady grid over the arena, NaN everywhere but the nodes ``keep``, as a scenario."""
    t, x, y = np.linspace(0.0, 20.0, 3), np.linspace(0.0, 4.8, 25), np.linspace(0.0, 5.4, 28)
    u = np.full((t.size, y.size, x.size), np.nan)
    if keep is not None:
        u[(slice(None), *keep)] = 0.1
    np.savez(tmp_path / "grid.npz", t=t, x=x, y=y, u=u, v=u)
    scenario = tmp_path / "grid.toml"
    scenario.write_text(SADDLE.format(path="grid.npz"))
    return scenario


def _check_without_warnings(scenario, capsys) -> str:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["check", str(scenario)]) == 2
    assert [str(w.message) for w in caught] == []
    return capsys.readouterr().err


def test_an_all_nan_grid_is_refused_in_one_line_without_warnings(tmp_path, capsys):
    err = _check_without_warnings(_unsteady_grid(tmp_path), capsys)
    one_line(err, "grid.npz", "no cell", "four corners")


def test_a_grid_with_values_only_off_the_samples_is_refused_without_warnings(tmp_path, capsys):
    # one cell with values, in a corner no sample of the flow's rate falls in
    err = _check_without_warnings(_unsteady_grid(tmp_path, (slice(0, 2), slice(0, 2))), capsys)
    one_line(err, "grid.toml", "[truth]")
