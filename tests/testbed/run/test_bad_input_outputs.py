"""Bad input around run directories and scenario tables (docs/design.md "Settings" and "The run
directory"): a name that would be a path, ``--force`` over a user's file, an empty ``--out``, what
a killed run leaves, the record tables of a resolved scenario and the origin of a bad start. Each
case is one line on stderr naming where the value came from, and exit code 2, with nothing
written or lost."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import tomllib

import pytest

from testbed.cli import main
from testbed.run.recorder import MARKER
from testbed.settings.scenario import shipped_scenarios
from tests.cli_checks import cli, one_line, tree

RUN = ["run", "star", "--set", "duration=1", "--quiet", "--no-report"]








# --- a name is a name --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["../../escaped", "/elsewhere/x", "a/b", "..", "", "a\\b"])
@pytest.mark.parametrize("command", ["run", "check"])
def test_a_scenario_name_that_is_a_path_is_refused(tmp_path, monkeypatch, capsys, command, name):
    work = tmp_path / "w"
    work.mkdir()
    monkeypatch.chdir(work)
    argv = [*RUN] if command == "run" else ["check", "star", "--set", "duration=1"]
    code, err = cli([*argv, "--set", f"name={name!r}".replace("'", '"')], capsys)
    assert code == 2
    one_line(err, "--set name=", "key 'name'", "plain name")
    assert tree(tmp_path) == {"w"}


def test_a_scenario_file_whose_name_is_a_path_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scenario = tmp_path / "mine.toml"
    shipped = shipped_scenarios()["star"].read_text()
    scenario.write_text(shipped.replace('name = "star"', 'name = "../../escaped"'))
    code, err = cli([*RUN[:1], scenario, *RUN[2:]], capsys)
    assert code == 2
    one_line(err, str(scenario), "key 'name'")
    assert tree(tmp_path) == {"mine.toml"}


@pytest.mark.parametrize("name", ["../../x", "/abs/x", ".."])
def test_a_sweep_name_that_is_a_path_is_refused(tmp_path, monkeypatch, capsys, name):
    monkeypatch.chdir(tmp_path)
    spec = tmp_path / "spec.toml"
    spec.write_text(f'name = "{name}"\nscenario = "star"\nset = ["duration=1"]\n'
                    '[grid]\n"strategy.d_min" = [0.3]\n')
    code, err = cli(["sweep", spec, "--workers", "1", "--quiet"], capsys)
    assert code == 2
    one_line(err, str(spec), "key 'name'", "plain name")
    assert tree(tmp_path) == {"spec.toml"}


# --- --force never takes a user's file ---------------------------------------------------------

def test_force_refuses_a_run_directory_holding_a_users_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main([*RUN, "--out", "R"]) == 0
    (tmp_path / "R" / "notes.txt").write_text("what I saw")
    before = {p: p.read_bytes() for p in (tmp_path / "R").iterdir()}
    code, err = cli([*RUN, "--out", "R", "--force"], capsys)
    assert code == 2
    one_line(err, "--force", "R/notes.txt", "did not write")
    assert {p: p.read_bytes() for p in (tmp_path / "R").iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["R"], "no temporary folder is left"


def test_force_replaces_what_the_testbed_added_later(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main([*RUN[:-1], "--out", "R"]) == 0  # with its report.html, written after the run
    first = (tmp_path / "R" / "summary.json").read_text()
    marker = tomllib.loads((tmp_path / "R" / MARKER).read_text())
    assert "report.html" in marker["files"] and "summary.json" in marker["files"]
    assert main([*RUN, "--set", "seed=1", "--out", "R", "--force"]) == 0
    assert (tmp_path / "R" / "summary.json").read_text() != first
    assert not (tmp_path / "R" / "report.html").exists()  # --no-report: the old one went too


# --- an empty --out ----------------------------------------------------------------------------

@pytest.mark.parametrize("argv", [
    RUN, ["demo"], ["reproduce"], ["sweep", "radio"], ["compare"], ["ftle", "double-gyre"],
    ["pim", "double-gyre"], ["frames", "arena-star"], ["video", "R"],
    ["localization-study"]])
def test_an_empty_out_is_refused(tmp_path, monkeypatch, capsys, argv):
    monkeypatch.chdir(tmp_path)
    code, err = cli([*argv, "--out", ""], capsys)
    assert code == 2
    one_line(err, "--out", "empty")
    assert tree(tmp_path) == set()


# --- what a killed run leaves ------------------------------------------------------------------

def _start_and_kill(tmp_path) -> None:
    """Start a long run with ``--out R`` in ``tmp_path``, SIGKILL it once it is writing."""
    proc = subprocess.Popen([sys.executable, "-m", "testbed", "run", "star", "--set",
                             "duration=3000", "--out", "R", "--quiet"], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while not list(tmp_path.glob(".R.*")):
            assert proc.poll() is None, "the run ended before it was killed"
            assert time.monotonic() < deadline, "no temporary folder within 30 s"
            time.sleep(0.02)
        time.sleep(0.3)
        assert proc.poll() is None, "the run ended before it was killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        proc.kill()
        proc.wait()


@pytest.mark.parametrize("force", [[], ["--force"]])
def test_a_run_again_after_a_killed_one_recovers_what_it_left(tmp_path, monkeypatch, capsys,
                                                              force):
    _start_and_kill(tmp_path)
    assert list(tmp_path.glob(".R.*")), "the killed run left its temporary folder"
    (tmp_path / "mine").mkdir()  # a user's folder beside it stays
    monkeypatch.chdir(tmp_path)
    code, err = cli([*RUN, "--out", "R", *force], capsys)
    assert code == 0, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["R", "mine"]
    assert (tmp_path / "R" / "summary.json").is_file()


def test_a_users_empty_directory_is_still_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "R").mkdir()
    code, err = cli([*RUN, "--out", "R"], capsys)
    assert code == 2
    one_line(err, "R already exists")
    code, err = cli([*RUN, "--out", "R", "--force"], capsys)
    assert code == 2
    one_line(err, "did not write it")
    assert tree(tmp_path) == {"R"}


def test_a_live_runs_temporary_folder_is_left_alone(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    live = tmp_path / ".R.live"
    live.mkdir()
    (live / MARKER).write_text(f'pid = {os.getpid()}\nhost = "{socket.gethostname()}"\n')
    assert main([*RUN, "--out", "R"]) == 0
    assert (live / MARKER).is_file()


# --- the record tables of a resolved scenario --------------------------------------------------

@pytest.mark.parametrize(("table", "words"), [
    ("[dropped]\nanything = 1\n", ["key 'dropped.anything'", "TABLE.KEY"]),
    ('[dropped]\n"nowhere.key" = 1\n', ["key 'dropped.nowhere.key'", "TABLE.KEY"]),
    ("[dropped.strategy]\nlookahead = 1\n", ["key 'dropped.strategy'", "TABLE.KEY"]),
    ('[provenance]\nnumpy = 1\n', ["key 'provenance.numpy'", "string"]),
    ('[provenance]\nanything = "x"\n', ["key 'provenance.anything'", "numpy"]),
    ('[provenance]\ngit_dirty = "no"\n', ["key 'provenance.git_dirty'", "true or false"]),
    ('[provenance.data."flow.path"]\npath = "/x"\n', ["key 'provenance.data.flow.path'",
                                                     "sha256"]),
    ('provenance = 3\n', ["key 'provenance'", "table"]),
])
def test_record_tables_accept_only_what_the_testbed_writes(tmp_path, capsys, table, words):
    scenario = tmp_path / "s.toml"
    shipped = shipped_scenarios()["star"].read_text()
    # a table goes after the file's own tables, a top-level key before them
    scenario.write_text(shipped + "\n" + table if table.startswith("[") else table + shipped)
    code, err = cli(["check", scenario], capsys)
    assert code == 2
    one_line(err, str(scenario), *words)


def test_a_run_directorys_scenario_runs_again_with_its_record_tables(tmp_path, monkeypatch,
                                                                     capsys):
    monkeypatch.chdir(tmp_path)
    assert main([*RUN, "--set", 'strategy.name="drifter"', "--out", "R"]) == 0
    resolved = tomllib.loads((tmp_path / "R" / "scenario.toml").read_text())
    assert resolved["dropped"] and resolved["provenance"]
    code, err = cli(["check", tmp_path / "R" / "scenario.toml"], capsys)
    assert code == 0, err


# --- a bad start names the --set argument ------------------------------------------------------

@pytest.mark.parametrize("override", [["start.points=[[nan, 1.0]]"],
                                      ['start.kind="explicit"',
                                       "start.positions=[[nan, 1], [1, 1], [2, 2]]"]])
def test_a_nan_start_from_set_names_the_set_argument(capsys, override):
    argv = ["check", "star"]
    for item in override:
        argv += ["--set", item]
    code, err = cli(argv, capsys)
    assert code == 2
    one_line(err, f"--set {override[-1]}", "finite number")
    assert "star.toml" not in err


def test_an_explicit_start_switched_on_by_set_without_positions_names_that_set(capsys):
    code, err = cli(["check", "star", "--set", 'start.kind="explicit"'], capsys)
    assert code == 2
    one_line(err, '--set start.kind="explicit"', "key 'start.positions'")
    assert "star.toml" not in err
