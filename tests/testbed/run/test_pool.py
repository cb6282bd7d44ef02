"""A batch's files written after it, on a process pool (testbed.run.pool): the same files as
written one after another, each run's map on demand (docs/design.md "The run directory"), and a
fault in a worker that leaves nothing half-written."""

import json
import os

import numpy as np
import pytest

from testbed.cli import main
from testbed.run.batch import execute_batch
from testbed.run.pool import forked_map
from testbed.run.recorder import read_marker
from testbed.settings.scenario import load_scenario

NOISY = ["duration=4", "noise.environmental=0.004", "noise.measurement=0.003",
         "localizer.position_sigma=0.002"]
DATA = ["report.html", "run.csv", "run.nc", "run.npz", "scenario.toml", "summary.json",
        "truth.npz"]


def _failing(i):
    if i == 2:
        raise ValueError(f"task {i} failed in process {os.getpid()}")
    return i, os.getpid()


def test_forked_map_gives_the_results_in_order_from_other_processes():
    found = forked_map(lambda i: (i * i, os.getpid()), 7, 2)
    assert [r for r, _ in found] == [i * i for i in range(7)]
    assert os.getpid() not in {pid for _, pid in found}


def test_a_task_that_fails_in_a_worker_is_raised_here():
    with pytest.raises(ValueError, match="task 2 failed in process"):
        forked_map(_failing, 5, 2)


def test_a_batch_written_on_two_workers_is_the_batch_written_here(tmp_path):
    scns = [load_scenario("star", NOISY, seed) for seed in (0, 1, 2)]
    pooled = execute_batch(scns, tmp_path / "pooled", figures=False, workers=2)
    serial = execute_batch(scns, tmp_path / "serial", figures=False, workers=1)
    for a, b in zip(pooled, serial, strict=True):
        assert a["metrics"] == b["metrics"] and a["status"] == b["status"]
    for seed in (0, 1, 2):
        with np.load(tmp_path / "pooled" / f"seed{seed}" / "run.npz") as a, \
                np.load(tmp_path / "serial" / f"seed{seed}" / "run.npz") as b:
            assert sorted(a.files) == sorted(b.files)
            for key in a.files:
                assert np.array_equal(a[key], b[key]), key
        for name in ("run.csv", "summary.json"):
            pooled_text = (tmp_path / "pooled" / f"seed{seed}" / name).read_text()
            serial_text = (tmp_path / "serial" / f"seed{seed}" / name).read_text()
            if name == "summary.json":  # the wall time is each batch's own
                pooled_text, serial_text = (text[:text.index('"wall_seconds"')]
                                            for text in (pooled_text, serial_text))
            assert pooled_text == serial_text, name


def test_a_seeds_batch_has_its_maps_on_demand_and_the_marker_lists_them(tmp_path, capsys):
    out = tmp_path / "set"
    assert main(["run", "star", "--seeds", "0:3", "--set", "duration=2", "--out", str(out),
                 "--quiet"]) == 0
    assert f"testbed report {out} --figures" in capsys.readouterr().out
    for seed in range(3):
        assert sorted(p.name for p in (out / f"seed{seed}").iterdir()) == DATA
    files = read_marker(out)["files"]
    assert "seed0/report.html" in files and "seed0/trajectories.png" not in files
    assert main(["report", str(out), "--figures", "--quiet"]) == 0
    for seed in range(3):
        run = out / f"seed{seed}"
        assert (run / "trajectories.png").read_bytes().startswith(b"\x89PNG")
        assert 'src="trajectories.png"' in (run / "report.html").read_text()
    # every file the workers added is listed, none lost to another worker's write
    files = read_marker(out)["files"]
    assert all(f"seed{seed}/trajectories.png" in files for seed in range(3))
    listed = sorted(str(p.relative_to(out)) for p in out.rglob("*")
                    if p.name != ".lcs-testbed")
    assert sorted(files) == listed


def test_report_figures_on_a_run_directory_edited_by_hand_is_one_line_and_exit_2(tmp_path,
                                                                                capsys):
    out = tmp_path / "set"
    assert main(["run", "star", "--seeds", "0:2", "--set", "duration=1", "--out", str(out),
                 "--quiet", "--no-report"]) == 0
    capsys.readouterr()
    (out / "seed1" / "scenario.toml").write_text("bad = [\n")
    assert main(["report", str(out), "--figures", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "seed1/scenario.toml: not a scenario file" in err
    (out / "seed1" / "scenario.toml").unlink()
    summary = json.loads((out / "seed0" / "summary.json").read_text())
    del summary["team"]["roles"]
    (out / "seed0" / "summary.json").write_text(json.dumps(summary))
    assert main(["report", str(out / "seed0"), "--figures", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "seed0/summary.json: not a run summary" in err and "roles" in err


def test_run_seeds_figures_draws_each_seeds_map_inside_the_batch(tmp_path):
    out = tmp_path / "set"
    assert main(["run", "star", "--seeds", "2", "--set", "duration=2", "--out", str(out),
                 "--quiet", "--no-report", "--figures"]) == 0
    for seed in range(2):
        names = sorted(p.name for p in (out / f"seed{seed}").iterdir())
        assert names == sorted([*DATA[1:], "trajectories.png"])


def test_a_fault_while_the_batch_is_written_leaves_nothing(tmp_path, monkeypatch):
    import testbed.run.batch as batch

    def broken(path, *args, **kwargs):
        if path.name == "seed1":
            raise OSError("disk full")
        (path / "summary.json").write_text("{}")

    monkeypatch.setattr(batch, "write_run", broken)
    scns = [load_scenario("star", ["duration=1"], seed) for seed in (0, 1, 2)]
    with pytest.raises(OSError, match="disk full"):
        execute_batch(scns, tmp_path / "out", figures=False, workers=2)
    assert list(tmp_path.iterdir()) == []
