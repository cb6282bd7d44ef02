"""Outputs that cannot destroy anything (docs/design.md, "The run directory"): every output
directory carries the testbed's marker, ``--force`` replaces only such a directory and never the
current directory, the home directory, ``/`` or a parent of them, default names are unique, and
folders and files follow the umask. Every case goes through ``testbed.cli.main``."""

from __future__ import annotations

import json
import os
import stat
import time
import tomllib
from datetime import datetime

import pytest

from testbed.cli import main
from testbed.run.recorder import MARKER, atomic_directory, unique_directory
from tests.cli_checks import cli, one_line, tree

RUN = ["run", "star", "--set", "duration=1", "--quiet"]
SPEC = """
name = "tiny"
seeds = 1
metrics = ["straddle_fraction"]
scenario = "star"
set = ["duration=1"]
[grid]
"strategy.d_min" = [0.3]
"""








def _user_dir(path, text="my thesis"):
    """A directory the testbed did not write, with a user's file in it."""
    path.mkdir(parents=True, exist_ok=True)
    (path / "thesis.tex").write_text(text)
    return path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """One short run directory written by the testbed."""
    out = tmp_path_factory.mktemp("written") / "run"
    assert main([*RUN, "--out", str(out)]) == 0
    return out


def test_a_run_directory_carries_the_marker_saying_what_wrote_it_and_when(run_dir):
    marker = tomllib.loads((run_dir / MARKER).read_text())
    assert marker["written_by"].startswith("lcs-testbed ")
    created = datetime.fromisoformat(marker["created"])
    assert abs(time.time() - created.timestamp()) < 3600


def test_force_never_replaces_the_current_directory(tmp_path, capsys, monkeypatch):
    work = _user_dir(tmp_path / "w")
    (work / MARKER).write_text("")  # even one that looks like the testbed's
    monkeypatch.chdir(work)
    code, err = cli([*RUN, "--out", ".", "--force"], capsys)
    assert code == 2
    one_line(err, "current directory")
    assert (work / "thesis.tex").read_text() == "my thesis"
    assert tree(tmp_path) == {"w", "w/thesis.tex", f"w/{MARKER}"}


def test_force_never_replaces_a_parent_of_the_current_directory(tmp_path, capsys, monkeypatch):
    parent = _user_dir(tmp_path / "parent")
    (parent / MARKER).write_text("")
    work = _user_dir(parent / "w")
    monkeypatch.chdir(work)
    for out in (parent, ".."):
        code, err = cli([*RUN, "--out", out, "--force"], capsys)
        assert code == 2
        one_line(err, "current directory")
    assert (parent / "thesis.tex").read_text() == (work / "thesis.tex").read_text() == "my thesis"
    assert tree(tmp_path) == {"parent", "parent/thesis.tex", f"parent/{MARKER}", "parent/w",
                               "parent/w/thesis.tex"}


def test_force_never_replaces_the_home_directory_or_the_root(tmp_path, capsys, monkeypatch):
    home = _user_dir(tmp_path / "home")
    (home / MARKER).write_text("")
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(_user_dir(tmp_path / "elsewhere"))
    for out in (home, "/"):
        code, err = cli(["ftle", "saddle", "--grid", "5x5", "--T", "1", "--out", out,
                          "--force"], capsys)
        assert code == 2
        one_line(err, "refusing to replace", "home directory")
    assert (home / "thesis.tex").read_text() == "my thesis"


def test_force_never_replaces_a_directory_the_testbed_did_not_write(tmp_path, capsys):
    mine = _user_dir(tmp_path / "mine")
    code, err = cli([*RUN, "--out", mine, "--force"], capsys)
    assert code == 2
    one_line(err, "did not write it", MARKER)
    assert tree(tmp_path) == {"mine", "mine/thesis.tex"}


def test_force_replaces_a_directory_the_testbed_wrote_and_nothing_else(tmp_path, capsys):
    out = tmp_path / "run"
    assert main([*RUN, "--out", str(out)]) == 0
    code, err = cli([*RUN, "--out", out], capsys)
    assert code == 2
    one_line(err, "already exists", "--force")
    first = (out / "summary.json").stat().st_ino
    assert main([*RUN, "--out", str(out), "--force"]) == 0
    assert (out / "summary.json").stat().st_ino != first  # written again
    assert (out / MARKER).is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["run"], "no temporary folder is left"


def test_demo_refuses_a_directory_it_did_not_write(tmp_path, capsys):
    mine = _user_dir(tmp_path / "mine")
    for extra in ([], ["--force"]):
        code, err = cli(["demo", "--out", mine, *extra], capsys)
        assert code == 2
        one_line(err, str(mine))
    assert tree(tmp_path) == {"mine", "mine/thesis.tex"}


def test_two_runs_in_the_same_second_get_two_directories(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(time, "strftime", lambda *_: "20260101-000000")
    printed = []
    for _ in range(2):
        assert main(RUN) == 0
        printed.append(capsys.readouterr().out.splitlines()[0])
    first, second = "runs/star-seed0-20260101-000000", "runs/star-seed0-20260101-000000-2"
    assert printed == [f"run directory: {first}", f"run directory: {second}"]
    assert (tmp_path / first / "summary.json").is_file()
    assert (tmp_path / second / "summary.json").is_file()


def test_a_default_name_is_reserved_exclusively_and_released_when_left_empty(tmp_path):
    base = tmp_path / "runs" / "x"
    with unique_directory(base) as a, unique_directory(base) as b, unique_directory(base) as c:
        assert (a, b, c) == (base, tmp_path / "runs" / "x-2", tmp_path / "runs" / "x-3")
        assert all(p.is_dir() for p in (a, b, c))
        with atomic_directory(b) as tmp:
            (tmp / "result.txt").write_text("kept")
    assert tree(tmp_path) == {"runs", "runs/x-2", "runs/x-2/result.txt", f"runs/x-2/{MARKER}"}


def test_a_run_that_fails_leaves_nothing_not_even_its_default_name(tmp_path, capsys,
                                                                   monkeypatch):
    monkeypatch.chdir(tmp_path)
    # nine robots 2 m apart need more boundary than the sine has: only the world can tell
    code, err = cli(["run", "sine", "--set", "strategy.robots=9", "--set", "start.spacing=2.0",
                      "--quiet"], capsys)
    assert code == 2
    one_line(err, "does not fit")
    assert list(tmp_path.iterdir()) == []


def test_a_block_that_raises_leaves_no_temporary_folder(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError), atomic_directory(out) as tmp:
        (tmp / "half.txt").write_text("half")
        raise RuntimeError("the run broke")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("mask", [0o022, 0o027])
def test_folders_and_files_follow_the_umask(tmp_path, mask, run_dir):
    old = os.umask(mask)
    try:
        out = tmp_path / "run"
        assert main([*RUN, "--out", str(out)]) == 0
        assert main(["video", str(out), "--view", "topdown", "--quiet"]) == 0
        spec = tmp_path / "tiny.toml"
        spec.write_text(SPEC)
        assert main(["sweep", str(spec), "--workers", "1", "--out", str(tmp_path / "sweep"),
                     "--quiet"]) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~mask
    for name in ("summary.json", "run.npz", "video.mp4", MARKER):
        assert stat.S_IMODE((out / name).stat().st_mode) == 0o666 & ~mask, name
    assert stat.S_IMODE((tmp_path / "sweep").stat().st_mode) == 0o777 & ~mask
    assert stat.S_IMODE((tmp_path / "sweep" / "results.csv").stat().st_mode) == 0o666 & ~mask


def test_video_never_overwrites_a_file_and_leaves_no_partial_file(tmp_path, capsys, run_dir):
    out = tmp_path / "run.mp4"
    assert main(["video", str(run_dir), "--view", "topdown", "--out", str(out),
                 "--quiet"]) == 0
    written = out.read_bytes()
    code, err = cli(["video", run_dir, "--view", "topdown", "--out", out, "--quiet"], capsys)
    assert code == 2
    one_line(err, "already exists")
    assert out.read_bytes() == written
    code, err = cli(["video", run_dir, "--view", "sideways", "--out", tmp_path / "b.mp4"],
                     capsys)
    assert code == 2
    assert [p.name for p in tmp_path.iterdir()] == ["run.mp4"], "no temporary file is left"


def _commands(tmp_path, run_dir) -> dict[str, list]:
    """Every command that writes, without its --out."""
    spec = tmp_path / "tiny.toml"
    spec.write_text(SPEC)
    return {
        "run": RUN,
        "demo": ["demo"],
        "frames": ["frames", "arena-star-planar", "--t", "0"],
        "localization-study": ["localization-study", "--modes", "truth", "--duration", "0.5",
                               "--quiet"],
        "compare": ["compare", "--suite", "quick", "--strategies", "paper", "--seeds", "1",
                    "--workers", "1", "--no-figures", "--quiet"],
        "reproduce": ["reproduce", "--quiet"],
        "ftle": ["ftle", "saddle", "--grid", "5x5", "--T", "1"],
        "pim": ["pim", "saddle", "--segment", "1.0,2.2,1.1,3.1"],
        "sweep": ["sweep", str(spec), "--workers", "1", "--quiet"],
        "video": ["video", str(run_dir), "--view", "topdown", "--quiet"],
    }


FORCED = ("run", "demo", "frames", "localization-study", "reproduce", "ftle", "pim")
"""The commands with --force; sweep and compare write into an existing directory only with
--resume, and video never overwrites a file."""


@pytest.mark.parametrize("command", ["run", "demo", "frames", "localization-study", "compare",
                                     "reproduce", "ftle", "pim", "sweep", "video"])
def test_a_bad_out_is_one_line_and_exit_2_with_nothing_written(tmp_path, capsys, command,
                                                               run_dir):
    argv = _commands(tmp_path, run_dir)[command]
    thesis = tmp_path / "thesis.tex"
    thesis.write_text("my thesis")
    before = tree(tmp_path)
    cases = [[thesis], [thesis / "sub"]]
    if command in FORCED:
        cases.append([thesis, "--force"])
    for extra in cases:
        code, err = cli([*argv, "--out", *extra], capsys)
        assert code == 2, extra
        one_line(err, "thesis.tex")
    assert tree(tmp_path) == before
    assert thesis.read_text() == "my thesis"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes in a read-only folder; the case of "
                    "a path under a regular file covers root")
def test_an_out_in_a_read_only_folder_is_one_line_and_exit_2(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        code, err = cli([*RUN, "--out", locked / "run"], capsys)
    finally:
        locked.chmod(0o755)
    assert code == 2
    one_line(err, "not writable")
    assert list(locked.iterdir()) == []


@pytest.mark.parametrize("command", ["sweep", "compare"])
def test_resume_writes_only_into_a_directory_the_testbed_wrote(tmp_path, capsys, command,
                                                               run_dir):
    argv = _commands(tmp_path, run_dir)[command]
    mine = _user_dir(tmp_path / "mine")
    code, err = cli([*argv, "--out", mine], capsys)
    assert code == 2
    one_line(err, "already exists", "--resume")
    code, err = cli([*argv, "--out", mine, "--resume"], capsys)
    assert code == 2
    one_line(err, "not written by the testbed")
    assert tree(mine) == {"thesis.tex"}
    out = tmp_path / "study"
    assert main([*argv, "--out", str(out)]) == 0
    assert (out / MARKER).is_file() and (out / "results.csv").is_file()
    assert main([*argv, "--out", str(out), "--resume"]) == 0


def test_a_run_that_loses_prints_its_verdict_first_and_writes_it_first(tmp_path, capsys):
    # star-strong loses the straddle at t = 38.3 and still runs to its end (docs/paper-readings.md
    # "What the literal tracker can and cannot do")
    out = tmp_path / "lost"
    assert main(["run", "star-strong", "--set", "duration=39", "--out", str(out), "--quiet",
                 "--no-report"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == f"run directory: {out}"
    assert printed[1].startswith("  lost at t = 38.30 ("), printed[1]
    assert "status completed" in printed[1]
    summary = json.loads((out / "summary.json").read_text())
    assert next(iter(summary)) == "verdict" and summary["verdict"]["held"] is False
    assert summary["verdict"]["label"] == "lost at t = 38.30"


def test_each_seed_of_a_batch_prints_its_verdict_first(tmp_path, capsys):
    assert main([*RUN, "--seeds", "2", "--out", str(tmp_path / "b"), "--no-report"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert [line for line in printed if line.startswith("  seed ")] == [
        f"  seed {seed}: holds (100.0% straddle); status completed, 0 fault(s)"
        for seed in (0, 1)]
