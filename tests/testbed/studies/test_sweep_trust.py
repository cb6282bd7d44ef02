"""Sweeps and compare you can trust (testbed.studies.sweep, testbed.studies.compare): exit 1 with
counts when a point errored, one writer per results table, ``--resume`` only for the same spec,
``--retry-errors`` for the error rows alone, compare resuming like a sweep, the cases that do
not fit the arena marked not applicable, and an interrupt that leaves complete rows only.

A point errors here because its scenario file is moved away after the spec was loaded: the
error is the engine's real one, and moving the file back lets the same spec run it.
"""

from __future__ import annotations

import logging
import os
import signal
import stat
import subprocess
import sys
import time

import pytest

from testbed.cli import main
from testbed.figures.quantities import read_rows
from testbed.settings.scenario import shipped_scenarios
from testbed.studies import sweep_cluster, sweep_points
from testbed.studies.compare import (
    SUITES,
    Case,
    Row,
    Suite,
    arena_misfit,
    compare,
    not_applicable,
    write_tables,
)
from testbed.studies.interrupts import interrupt_first
from testbed.studies.sweep import run_sweep
from testbed.studies.sweep_spec import load_spec
from tests.cli_checks import one_line

TWO_BLOCKS = """
name = "two"
seeds = 2
[[block]]
scenario = "star"
set = ["duration=1"]
[[block]]
scenario = "mine.toml"
label = "mine"
set = ["duration=1"]
"""

ONLY_MINE = """
name = "mine"
seeds = 2
scenario = "mine.toml"
set = ["duration=1"]
"""

GRID = """
name = "grid"
seeds = {seeds}
scenario = "star"
set = ["duration={duration}"]
[grid]
"strategy.d_min" = [0.3, 0.25]
"""

DIVERGING = """
name = "diverging"
seeds = 1
scenario = "saddle"
set = ["duration=20", 'start.kind="explicit"',
       "start.positions=[[4.2, 2.0], [4.5, 2.0], [4.7, 2.0]]"]
"""
"""All three robots start right of the saddle's stable manifold: the team leaves the domain
(tests/testbed/run/test_runs.py checks the run against the exact solution)."""

QUIET = ["--workers", "1", "--quiet"]


class Interrupted(Exception):
    """Stands for a crash in the middle of a sweep."""


def _rows(out):
    return read_rows(out / "results.csv")


def _write(tmp_path, text, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _mine(tmp_path):
    """A copy of the shipped star scenario as a file the spec names."""
    path = tmp_path / "mine.toml"
    path.write_text(shipped_scenarios()["star"].read_text())
    return path




def test_errored_points_exit_1_with_counts_and_retry_errors_reruns_only_them(tmp_path, capsys):
    spec_path, scn = _write(tmp_path, TWO_BLOCKS), _mine(tmp_path)
    spec, out = load_spec(str(spec_path)), tmp_path / "out"
    scn.rename(tmp_path / "hidden.toml")
    result = run_sweep(spec, out, workers=1, progress=False, figures=False)
    assert (result.total, result.ran, result.errored) == (4, 4, 2)
    assert result.statuses == {"completed": 2, "error": 2}
    before = _rows(out)
    assert all(r["status"] == "error" and "mine.toml" in r["error"]
               for r in before if r["block"] == "mine")
    (tmp_path / "hidden.toml").rename(scn)

    argv = ["sweep", str(spec_path), "--out", str(out), *QUIET]
    assert main([*argv, "--resume"]) == 1, "a resumed table that holds errors still fails"
    assert "testbed sweep: 2 of 4 points errored" in capsys.readouterr().err
    assert _rows(out) == before, "nothing ran: every point has a row"

    assert main([*argv, "--retry-errors"]) == 0
    assert "errored" not in capsys.readouterr().err
    after = _rows(out)
    assert sorted(r["point_id"] for r in after) == sorted(p.point_id for p in spec.points)
    kept = [r for r in before if r["status"] == "completed"]
    assert after[:2] == kept, "the completed rows are kept as they were (same wall time)"
    assert [r["status"] for r in after[2:]] == ["completed", "completed"]
    assert {r["block"] for r in after[2:]} == {"mine"}
    assert not list(out.glob(".results.csv.*")), "the table was rewritten atomically"


def test_a_sweep_in_which_every_point_failed_exits_1(tmp_path, capsys):
    spec_path, scn = _write(tmp_path, ONLY_MINE), _mine(tmp_path)
    spec, out = load_spec(str(spec_path)), tmp_path / "out"
    scn.rename(tmp_path / "hidden.toml")
    result = run_sweep(spec, out, workers=1, progress=False, figures=False)
    assert (result.ran, result.errored, result.statuses) == (2, 2, {"error": 2})
    (tmp_path / "hidden.toml").rename(scn)
    assert main(["sweep", str(spec_path), "--out", str(out), "--resume", *QUIET]) == 1
    assert "testbed sweep: 2 of 2 points errored" in capsys.readouterr().err


def test_a_run_that_diverged_is_a_result_not_an_error(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(_write(tmp_path, DIVERGING)), "--out", str(out), *QUIET]) == 0
    (row,) = _rows(out)
    assert row["status"] == "diverged" and row["error"] == ""
    assert float(row["straddle_fraction"]) == 0.0


def test_one_process_at_a_time_writes_a_table_and_the_lock_goes_with_it(tmp_path, capsys):
    spec_path = _write(tmp_path, GRID.format(seeds=2, duration=2))
    spec, out = load_spec(str(spec_path)), tmp_path / "out"
    second = []

    def second_writer(row):
        if not second:
            capsys.readouterr()  # the first writer's own output (its Dask dashboard address)
            code = main(["sweep", str(spec_path), "--out", str(out), "--resume", *QUIET])
            second.append((code, capsys.readouterr().err, (out / "results.csv.lock").read_text()))

    result = run_sweep(spec, out, workers=2, progress=False, figures=False, on_row=second_writer)
    (code, err, holder), = second
    assert code == 2
    one_line(err, f"{out / 'results.csv'} is in use (by PID {os.getpid()})")
    assert holder == f"{os.getpid()}\n", "the refused writer left the holder's PID"
    assert result.ran == len(spec.points) == 4, "the first writer went on"
    assert not (out / "results.csv.lock").exists(), "the lock went with the sweep"

    def crash(row):
        raise Interrupted

    other = tmp_path / "other"
    with pytest.raises(Interrupted):
        run_sweep(spec, other, workers=1, progress=False, figures=False, on_row=crash)
    assert len(_rows(other)) == 1
    assert not (other / "results.csv.lock").exists(), "a sweep that failed removed its lock"
    assert main(["sweep", str(spec_path), "--out", str(other), "--resume", *QUIET]) == 0, \
        "a sweep that failed released its lock"
    assert len(_rows(other)) == 4


def test_resume_refuses_a_spec_whose_points_changed(tmp_path, capsys):
    spec_path, out = _write(tmp_path, GRID.format(seeds=1, duration=1)), tmp_path / "out"
    argv = ["sweep", str(spec_path), "--out", str(out), *QUIET]
    assert main(argv) == 0
    written = {name: (out / name).read_bytes() for name in ("results.csv", "spec.toml",
                                                             "spec.sha256")}
    spec_path.write_text(GRID.format(seeds=2, duration=1))
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 2
    one_line(capsys.readouterr().err, "--resume: the spec's points differ from those of the "
              f"sweep in {out}")
    assert main([*argv, "--retry-errors"]) == 2
    assert {name: (out / name).read_bytes() for name in written} == written, "nothing mixed"

    spec_path.write_text("# the same points, another comment\n" + GRID.format(seeds=1,
                                                                               duration=1))
    assert main([*argv, "--resume"]) == 0
    assert (out / "spec.toml").read_bytes() == written["spec.toml"], "the first spec is kept"


def test_resume_refuses_a_table_that_records_no_spec_hash(tmp_path, capsys):
    spec_path, out = _write(tmp_path, GRID.format(seeds=1, duration=1)), tmp_path / "out"
    argv = ["sweep", str(spec_path), "--out", str(out), *QUIET]
    assert main(argv) == 0
    (out / "spec.sha256").unlink()
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 2
    one_line(capsys.readouterr().err, "records no spec.sha256")


def test_compare_resumes_and_retries_like_a_sweep(tmp_path, monkeypatch, capsys):
    scn = _mine(tmp_path)
    suite = Suite("mine", "one case from a file", (Case("mine-1s", str(scn), ("duration=1.0",)),))
    monkeypatch.setitem(SUITES, "mine", suite)
    out, hidden = tmp_path / "cmp", tmp_path / "hidden.toml"

    def hide(row):
        if scn.exists():
            scn.rename(hidden)

    monkeypatch.setattr(sweep_points, "BATCH", 1)  # one point a task: the first row hides the file
    (row,), _ = compare(["paper"], suite, (0, 1), out, workers=1, figures=False, on_row=hide)
    assert (row.runs, row.failed) == (2, 1) and "mine.toml" in row.errors[0]
    hidden.rename(scn)
    argv = ["compare", "--suite", "mine", "--strategies", "paper", "--out", str(out),
            "--no-figures", *QUIET]
    capsys.readouterr()
    assert main([*argv, "--seeds", "2", "--resume"]) == 1
    assert "testbed compare: 1 of 2 runs failed" in capsys.readouterr().err
    assert main([*argv, "--seeds", "3", "--resume"]) == 2, "other seeds are another spec"
    assert main([*argv, "--seeds", "2", "--retry-errors"]) == 0
    assert [r["status"] for r in _rows(out)] == ["completed", "completed"]
    assert "| mine-1s | **100.0% /" in (out / "table.md").read_text()


ARENA_FLOOR = "its domain [0, 100] x [0, 50] is not on the 4.8 x 5.4 m arena floor"
NOISE = "it has environmental noise, which the arena's robots do not emulate"


def test_the_cases_of_the_default_suite_that_do_not_fit_the_arena():
    labels = [c.label for c in SUITES["default"].cases]
    expected = {label: ARENA_FLOOR if "gyre" in label else NOISE
                for label in labels if "gyre" in label or label.endswith("+noise")}
    assert len(expected) == 8 and len(labels) == 14
    assert not_applicable(SUITES["default"], "pybullet") == expected
    assert not_applicable(SUITES["default"], "kinematic") == {}
    assert not_applicable(SUITES["default"], None) == {}
    assert arena_misfit(Case("arena-gyre", "arena-double-gyre")) == "", \
        "a gyre mapped onto the floor by its transform fits"


def test_compare_on_pybullet_runs_what_fits_and_marks_the_rest_not_applicable(
        tmp_path, monkeypatch, capsys):
    suite = Suite("arena", "a fit, a domain off the floor, and noise", (
        Case("saddle-2s", "saddle", ("duration=2.0",)),
        Case("gyre-2s", "double-gyre-static", ("duration=2.0",)),
        Case("saddle-2s+noise", "saddle", ("duration=2.0", "noise.environmental=0.005")),
    ))
    monkeypatch.setitem(SUITES, "arena", suite)
    out = tmp_path / "cmp"
    assert main(["compare", "--suite", "arena", "--strategies", "paper", "--seeds", "1",
                 "--backend", "pybullet", "--out", str(out), "--no-figures", *QUIET]) == 0
    (run,) = _rows(out)
    assert (run["block"], run["status"]) == ("saddle-2s", "completed")
    assert 'backend = "pybullet"' in (out / "runs/paper/saddle-2s-seed0/scenario.toml").read_text()
    text = (out / "table.md").read_text()
    assert "| gyre-2s | n/a |" in text and "| saddle-2s+noise | n/a |" in text
    assert "| **cases** | 1 hold, 1 accurate of 1 (2 n/a) |" in text
    assert f"- gyre-2s: {ARENA_FLOOR}" in text and f"- saddle-2s+noise: {NOISE}" in text
    assert "| paper | saddle-2s | 100.0% |" in text and "| paper | gyre-2s |" not in text
    table = read_rows(out / "table.csv")
    assert [(r["case"], r["status"]) for r in table] == [
        ("saddle-2s", "ok"), ("gyre-2s", f"not applicable: {ARENA_FLOOR}"),
        ("saddle-2s+noise", f"not applicable: {NOISE}")]


def test_ctrl_c_during_a_sweep_closes_its_cluster_and_leaves_complete_rows(tmp_path):
    spec_path = _write(tmp_path, GRID.format(seeds=4, duration=10))
    spec, out = load_spec(str(spec_path)), tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "testbed", "sweep", str(spec_path),
                             "--workers", "2", "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "results.csv").is_file() and len(_rows(out)) >= 1:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    for debris in ("Traceback", "release unlocked lock", "Invalid bounding box",
                   "leaked semaphore"):
        assert debris not in err, err
    assert not (out / "results.csv.lock").exists(), "the interrupted sweep removed its lock"
    rows = _rows(out)
    assert 1 <= len(rows) < len(spec.points), "interrupted mid-sweep"
    assert all(r["status"] == "completed" for r in rows)
    result = run_sweep(spec, out, workers=1, resume=True, progress=False, figures=False)
    assert result.skipped == len(rows) and result.errored == 0
    assert sorted(r["point_id"] for r in _rows(out)) == sorted(p.point_id for p in spec.points)


def test_the_embedded_clusters_workers_log_only_critical_errors():
    # a worker's heartbeat to the scheduler a Ctrl-C closed printed its traceback after the
    # interrupt's one line (CI, test_ctrl_c_during_a_sweep...)
    client, cluster = sweep_cluster.open_client(None, 1)
    try:
        levels = client.run(lambda: logging.getLogger("distributed.worker").getEffectiveLevel())
    finally:
        sweep_cluster.close_client(client, cluster)
    assert list(levels.values()) == [logging.CRITICAL]


def test_a_close_after_an_interrupt_leaves_no_traceback_from_dask_or_tornado():
    # CI caught it once: an as_completed task still waiting on the scheduler when the client
    # closed, logged by tornado.application (its own level, under Dask's logging set-up) with
    # its traceback, after the one-line interrupt
    import distributed  # noqa: F401  (its logging set-up)

    class Kept(logging.Handler):
        def __init__(self):
            super().__init__()
            self.records = []

        def emit(self, record):
            self.records.append(record)

    names = [n for n in logging.root.manager.loggerDict if n.split(".")[0] in
             ("distributed", "tornado")]
    before = {n: logging.getLogger(n).disabled for n in names}
    kept, loggers = Kept(), [logging.getLogger(n) for n in ("tornado.application",
                                                             "distributed.client")]
    for logger in loggers:
        logger.addHandler(kept)
    try:
        sweep_cluster.close_client(None, None, quiet=True)
        for logger in loggers:
            logger.error("Exception in callback\nTraceback (most recent call last): ...")
        assert kept.records == []
    finally:
        for logger in loggers:
            logger.removeHandler(kept)
        for n, disabled in before.items():
            logging.getLogger(n).disabled = disabled


def test_tables_replace_the_old_ones_whole_and_follow_the_umask(tmp_path):
    (tmp_path / "table.md").write_text("old")
    os.chmod(tmp_path / "table.md", 0o600)
    text = write_tables([Row("paper", "x", 0, 0, not_applicable="off the floor")], tmp_path,
                        "T", seeds=1)
    assert (tmp_path / "table.md").read_text() == text and "| x | n/a |" in text
    mask = os.umask(0o022)
    os.umask(mask)
    for name in ("table.md", "table.csv"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o666 & ~mask
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv", "table.md"]


def test_an_interrupt_that_a_library_turned_into_another_error_is_what_is_raised():
    with pytest.raises(KeyboardInterrupt), interrupt_first():
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise ValueError("Invalid bounding box") from None
    with pytest.raises(ValueError, match="a plain error"), interrupt_first():
        raise ValueError("a plain error")
