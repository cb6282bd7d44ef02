"""Provenance of a run (docs/design.md "The run directory"): the data files a scenario names are
resolved against the file that names them and recorded with their sha256, which a replay checks;
the run records the git commit of the checkout it ran from; a run directory's scenario.toml
replays from any directory."""

import hashlib
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import testbed
from testbed.cli import main
from testbed.errors import UsageError
from testbed.flows import SaddleFlow, sample_grid
from testbed.flows.saddle import SaddleParams
from testbed.run.rundir import provenance
from testbed.settings.scenario import load_scenario, resolved_table

SCENARIO = """
name = "gridded-saddle"
duration = 2.0

[flow]
slug = "gridded"
path = "{path}"

[truth]
kind = "pim"
region = [1.2, 3.6, 0.5, 5.0]
half_width = 1.0
every = 10.0
horizon = 15.0
levels = 5

[strategy]
d_min = 0.3
d_max = 0.6

[start]
points = [[2.4, 4.5]]
"""

CHECKOUT = Path(testbed.__file__).resolve().parents[1]


def _grid(folder: Path, name: str = "saddle", rate: float = 0.2) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    return sample_grid(SaddleFlow(SaddleParams(rate=rate)), folder / name, 25, 28)


def _scenario(folder: Path, path: str = "saddle.npz") -> Path:
    scenario = folder / "scen.toml"
    scenario.write_text(SCENARIO.format(path=path))
    return scenario


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(CHECKOUT), *args], capture_output=True, text=True,
                          check=True).stdout.strip()


def test_a_path_in_a_scenario_file_is_relative_to_that_file(tmp_path, monkeypatch):
    grid = _grid(tmp_path / "scenarios")
    scenario = _scenario(tmp_path / "scenarios")
    _grid(tmp_path / "elsewhere", rate=0.3)  # a same-named file in the current directory
    monkeypatch.chdir(tmp_path / "elsewhere")
    scn = load_scenario(str(scenario))
    assert scn.flow.params.path == str(grid.resolve())
    data = resolved_table(scn, {})["provenance"]["data"]
    assert data == {"flow.path": {"path": str(grid.resolve()), "sha256": _sha256(grid)}}


def test_a_path_set_on_the_command_line_is_relative_to_the_current_directory(tmp_path,
                                                                             monkeypatch):
    _grid(tmp_path / "scenarios")
    scenario = _scenario(tmp_path / "scenarios")
    here = _grid(tmp_path / "elsewhere", "faster", rate=0.3)
    monkeypatch.chdir(tmp_path / "elsewhere")
    scn = load_scenario(str(scenario), ['flow.path="faster.npz"'])
    assert scn.data_files["flow.path"].path == str(here.resolve())
    assert scn.data_files["flow.path"].sha256 == _sha256(here)
    with pytest.raises(UsageError, match="^--set flow.path=\"missing.npz\": key 'flow.path': "
                                         "cannot read data file .*missing.npz"):
        load_scenario(str(scenario), ['flow.path="missing.npz"'])


def test_a_replay_refuses_a_data_file_that_changed(tmp_path, monkeypatch, capsys):
    grid = _grid(tmp_path)
    resolved = tmp_path / "resolved.toml"
    resolved.write_text(tomli_w.dumps(resolved_table(load_scenario(str(_scenario(tmp_path))),
                                                     {})))
    recorded = _sha256(grid)
    _grid(tmp_path, rate=0.3)
    changed = _sha256(grid)
    assert changed != recorded
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    assert main(["run", str(resolved), "--out", "again", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"data file {grid.resolve()} changed" in err
    assert f"sha256 {recorded} recorded, {changed} now" in err
    assert not (tmp_path / "again").exists()
    # an override names another file, which the record does not describe
    assert load_scenario(str(resolved), [f'flow.path="{grid}"']).data_files[
        "flow.path"].sha256 == changed


def test_provenance_without_git_records_the_packages_only(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    found = provenance()
    assert "git_commit" not in found and "git_dirty" not in found
    assert found["numpy"] == np.__version__


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    """A run made from folder A, whose scenario names the grid beside it by a relative path;
    the checkout's commit and state read just before and after it."""
    folder = tmp_path_factory.mktemp("a")
    _grid(folder)
    _scenario(folder)
    status = ("status", "--porcelain", "--untracked-files=no")
    before = _git("rev-parse", "HEAD"), bool(_git(*status))
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(folder)
        assert main(["run", "scen.toml", "--out", "run", "--quiet"]) == 0
    after = _git("rev-parse", "HEAD"), bool(_git(*status))
    return folder / "run", {before, after}


def test_a_run_records_the_commit_of_this_checkout(first_run):
    run, states = first_run
    record = tomllib.loads((run / "scenario.toml").read_text())["provenance"]
    assert (record["git_commit"], record["git_dirty"]) in states
    assert record["numpy"] == np.__version__


def test_a_run_directory_replays_bit_for_bit_from_another_directory(first_run, tmp_path,
                                                                    monkeypatch):
    run, _ = first_run
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(run / "scenario.toml"), "--out", "again", "--quiet"]) == 0
    with np.load(run / "run.npz") as first, np.load(tmp_path / "again" / "run.npz") as again:
        assert first.files == again.files
        for key in first.files:
            assert first[key].dtype == again[key].dtype, key
            assert first[key].tobytes() == again[key].tobytes(), key
