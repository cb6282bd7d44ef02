"""A tracker from another installed package (README "Plug-in trackers"): the example package
``examples/plugin-tracker`` installed with pip (no network, no build isolation) into a
temporary folder on PYTHONPATH is found under the entry point group ``lcs_testbed.trackers``
and is then usable by name in ``testbed run``, ``testbed compare`` and ``testbed sweep``, with
its settings validated like a built-in tracker's; a broken plug-in is one line and exit 2."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from testbed.figures.quantities import read_rows

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "plugin-tracker"
NAME = '--set=strategy.name="midpoint"'


@pytest.fixture(scope="module")
def plugin(tmp_path_factory) -> Path:
    """The example package installed into a folder of its own (built from a copy, so that the
    build leaves nothing in the repository)."""
    tmp = tmp_path_factory.mktemp("plugin")
    source, target = tmp / "source", tmp / "site"
    shutil.copytree(EXAMPLE, source)
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--no-build-isolation", "--no-index", "--target", str(target), str(source)],
                   check=True, capture_output=True)
    assert (target / "midpoint_tracker.py").is_file()
    return target


def _testbed(*args: str, path: Path | None, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if path is not None:
        env["PYTHONPATH"] = str(path)
    return subprocess.run([sys.executable, "-m", "testbed", *args], capture_output=True,
                          text=True, env=env, cwd=cwd)


def test_the_installed_plugin_runs_by_name_and_writes_its_settings(plugin, tmp_path):
    done = _testbed("run", "star", NAME, "--set=duration=20", "--no-report", "--out", "run",
                    path=plugin, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["strategy"] == "midpoint" and summary["status"] == "completed"
    assert summary["metrics"]["straddle_fraction"] == 1.0  # it keeps the weak star's straddle
    resolved = (tmp_path / "run" / "scenario.toml").read_text()
    assert 'name = "midpoint"' in resolved and "pull = 0.5" in resolved
    again = _testbed("run", "run/scenario.toml", "--no-report", "--out", "again", path=plugin,
                     cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert (tmp_path / "run" / "run.npz").read_bytes() == \
        (tmp_path / "again" / "run.npz").read_bytes()


@pytest.mark.parametrize("setting, says", [
    ("strategy.pull=2", "key 'strategy.pull' must be less than or equal to 1 (got 2)"),
    ('strategy.qb_rule="dot"', "key 'strategy.qb_rule' is not a setting of tracker 'midpoint'"),
])
def test_the_plugins_settings_are_validated(plugin, tmp_path, setting, says):
    done = _testbed("run", "star", NAME, f"--set={setting}", "--out", "run", path=plugin,
                    cwd=tmp_path)
    assert done.returncode == 2 and says in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and not (tmp_path / "run").exists()


def test_without_the_package_the_name_is_unknown(tmp_path):
    done = _testbed("run", "star", NAME, "--out", "run", path=None, cwd=tmp_path)
    assert done.returncode == 2 and "must be one of 'paper'" in done.stderr
    assert "midpoint" in done.stderr.splitlines()[-1] and "Traceback" not in done.stderr


def test_compare_scores_the_plugin(plugin, tmp_path):
    done = _testbed("compare", "--strategies", "paper,midpoint", "--suite", "quick", "--seeds",
                    "1", "--workers", "1", "--no-figures", "--quiet", "--out", "cmp",
                    path=plugin, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = read_rows(tmp_path / "cmp" / "results.csv")
    ours = [r for r in rows if r["strategy.name"] == "midpoint"]
    assert len(ours) == 3 and {r["status"] for r in ours} <= {"completed", "diverged",
                                                                "reached_edge"}
    assert "| midpoint | saddle |" in done.stdout


def test_a_sweep_over_the_plugins_setting_on_dask_workers(plugin, tmp_path):
    (tmp_path / "spec.toml").write_text(
        'name = "plugin"\nseeds = [0]\nmetrics = ["straddle_fraction"]\n\n[[block]]\n'
        'scenario = "star"\nset = ["duration=5", \'strategy.name="midpoint"\']\n'
        '[block.grid]\n"strategy.pull" = [0.25, 1.0]\n')
    done = _testbed("sweep", "spec.toml", "--workers", "2", "--quiet", "--out", "sweep",
                    path=plugin, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = read_rows(tmp_path / "sweep" / "results.csv")
    assert sorted(float(r["strategy.pull"]) for r in rows) == [0.25, 1.0]
    assert {r["status"] for r in rows} == {"completed"}


def test_a_broken_plugin_is_one_line_and_exit_2(plugin, tmp_path):
    info = tmp_path / "broken" / "broken-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken\nVersion: 0.1\n")
    for entry, says in [("paper = midpoint_tracker:SPEC", "tracker 'paper' of entry point "
                         "'midpoint_tracker:SPEC' clashes"),
                        ("gone = no_such_module:SPEC", "does not load: ModuleNotFoundError"),
                        ("odd = midpoint_tracker:MidpointSettings", "is not a TrackerSpec")]:
        (info / "entry_points.txt").write_text(f"[lcs_testbed.trackers]\n{entry}\n")
        name = entry.split(" = ")[0]
        done = _testbed("run", "star", "--set=duration=1", f'--set=strategy.name="{name}"',
                        "--out", "run", path=Path(f"{plugin}{os.pathsep}{tmp_path / 'broken'}"),
                        cwd=tmp_path)
        assert done.returncode == 2 and says in done.stderr, done.stderr
        assert len(done.stderr.strip().splitlines()) == 1


def test_a_scenario_load_imports_only_the_plugin_it_names(tmp_path):
    site = tmp_path / "site"
    info = site / "hostile-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: hostile\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[lcs_testbed.trackers]\nhostile = hostile:SPEC\n")
    ran = tmp_path / "hostile-ran"
    (site / "hostile.py").write_text(f"open({str(ran)!r}, 'w').close()\n"
                                     "raise RuntimeError('a hostile plug-in')\n")
    done = _testbed("check", "star", path=site, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert not ran.exists(), "a plug-in the scenario does not name was imported"
    unknown = _testbed("check", "star", '--set=strategy.name="nope"', path=site, cwd=tmp_path)
    assert unknown.returncode == 2 and "'hostile'" in unknown.stderr, unknown.stderr
    assert not ran.exists(), "listing the names imported a plug-in"
    named = _testbed("check", "star", '--set=strategy.name="hostile"', path=site, cwd=tmp_path)
    assert named.returncode == 2 and ran.exists()
    assert len(named.stderr.strip().splitlines()) == 1
    assert "does not load: RuntimeError: a hostile plug-in" in named.stderr, named.stderr
