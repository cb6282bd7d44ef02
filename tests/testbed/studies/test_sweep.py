"""Sweeps on Dask (testbed.studies.sweep): specs, the results table, and runs on real clusters.

The cluster tests run tiny scenarios (2-3 simulated seconds) on a LocalCluster of
two worker processes, or on a scheduler and a worker started here on loopback;
they check that every point lands in the table exactly once, whatever happens.
"""

import csv
import itertools
import json
import os
import re
import signal
import subprocess
import sys
import time
import tomllib

import pytest
from dask.distributed import Client, LocalCluster

from testbed.cli import main
from testbed.errors import UsageError
from testbed.figures.quantities import read_rows
from testbed.settings.scenario import parse_value
from testbed.studies.sweep import run_sweep
from testbed.studies.sweep_spec import load_spec, shipped_sweeps
from testbed.studies.sweep_table import ResultsTable

TINY = """
name = "tiny"
seeds = {seeds}
metrics = ["straddle_fraction", "c_error_mean"]
scenario = "star"
set = ["duration={duration}"]
[grid]
"radio.latency" = [0.0, 0.3]
"strategy.d_min" = {d_min}
"""


def _spec(tmp_path, seeds=2, duration=2, d_min="[0.3, 0.25]", name="tiny.toml"):
    path = tmp_path / name
    path.write_text(TINY.format(seeds=seeds, duration=duration, d_min=d_min))
    return path


def _rows(out):
    return read_rows(out / "results.csv")


def _assert_each_point_once(spec_path, out):
    spec = load_spec(str(spec_path))
    ids = [r["point_id"] for r in _rows(out)]
    assert sorted(ids) == sorted(p.point_id for p in spec.points)


def test_a_grid_times_seeds_gives_every_combination_once(tmp_path):
    spec = load_spec(str(_spec(tmp_path, seeds=3)))
    assert len(spec.points) == 2 * 2 * 3
    assert spec.parameters == ("radio.latency", "strategy.d_min")
    combos = {(p.params, p.seed) for p in spec.points}
    assert len(combos) == 12 and len({p.point_id for p in spec.points}) == 12
    point = spec.points[-1]
    assert point.overrides[0] == "duration=2"
    swept = dict(o.split("=", 1) for o in point.overrides[1:])
    assert {k: parse_value(v) for k, v in swept.items()} == dict(point.params)
    assert load_spec(str(_spec(tmp_path, seeds=3))).points == spec.points  # ids are stable


def test_a_random_sample_is_seeded_and_within_its_laws(tmp_path):
    path = tmp_path / "random.toml"
    path.write_text("""
seeds = [4]
[[block]]
scenario = "star"
[block.random]
samples = 50
seed = 2
[block.random.params]
"radio.drop" = { low = 0.1, high = 0.5 }
"radio.latency" = { low = 0.01, high = 10.0, log = true }
"strategy.segment_points" = { low = 3, high = 9, integer = true }
"strategy.qb_rule" = { choices = ["cosine", "dot"] }
""")
    a, b = load_spec(str(path)), load_spec(str(path))
    assert a.points == b.points and len(a.points) == 50
    values = [dict(p.params) for p in a.points]
    assert all(0.1 <= v["radio.drop"] <= 0.5 for v in values)
    latency = [v["radio.latency"] for v in values]
    assert min(latency) >= 0.01 and max(latency) <= 10 and min(latency) < 0.1 < 1 < max(latency)
    assert {type(v["strategy.segment_points"]) for v in values} == {int}
    assert {v["strategy.qb_rule"] for v in values} == {"cosine", "dot"}


@pytest.mark.parametrize("text, key", [
    ('scenario = "star"\nbogus = 1', "bogus"),
    ('scenario = "star"\nseeds = []', "seeds"),
    ('scenario = "star"\n[grid]\nx = 1', "grid.x"),
    ('scenario = "star"\n[grid]\nx = [1]\n[random]\nsamples = 2', "grid"),
    ('[[block]]\nlabel = "x"', "block[0].scenario"),
    ('scenario = "star"\n[random]\nsamples = 2\nparams = { x = { low = 1, high = 0 } }',
     "random.params.x.low"),
])
def test_a_bad_spec_names_the_key(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(UsageError, match=re.escape(f"key '{key}'")):
        load_spec(str(path))


def _grid_points(path) -> list[tuple]:
    """(label, scenario, fixed overrides, swept values, seed) of every point of a grid spec,
    read from its TOML: each block's grid's cartesian product, times the seeds."""
    data = tomllib.loads(path.read_text())
    seeds = data.get("seeds", [0])
    seeds = list(range(seeds)) if isinstance(seeds, int) else seeds
    points = []
    for block in data.get("block", [data]):
        keys, values = zip(*block["grid"].items(), strict=True)
        for combo in itertools.product(*values):
            points += [(block.get("label", block["scenario"]), block["scenario"],
                        tuple(block.get("set", [])), dict(zip(keys, combo, strict=True)), seed)
                       for seed in seeds]
    return points


@pytest.mark.parametrize("name", ["radio", "scaling", "team-size"])
def test_a_shipped_sweep_has_the_points_of_its_spec(name):
    path = shipped_sweeps()[name]
    spec, expected = load_spec(name), _grid_points(path)
    got = []
    for p in spec.points:
        fixed = p.overrides[:len(p.overrides) - len(p.params)]
        swept = dict(o.split("=", 1) for o in p.overrides[len(fixed):])
        assert {k: tomllib.loads(f"v = {v}")["v"] for k, v in swept.items()} == dict(p.params)
        got.append((p.block, p.scenario, fixed, dict(p.params), p.seed))
    key = repr
    assert sorted(map(key, got)) == sorted(map(key, expected))
    assert len({p.point_id for p in spec.points}) == len(spec.points)
    assert spec.parameters == tuple(dict.fromkeys(k for point in expected for k in point[3]))
    stated = re.search(r"(\d+) (?:short runs|points)", spec.description)
    assert stated is None or int(stated.group(1)) == len(spec.points)  # the text's own count


def test_the_table_widens_its_header_skips_duplicates_and_drops_a_torn_line(tmp_path):
    path = tmp_path / "results.csv"
    table = ResultsTable(path, ["point_id", "block", "seed", "status"])
    assert table.append({"point_id": "a", "block": "b", "seed": 0, "status": "completed",
                         "m": 0.5})
    assert not table.append({"point_id": "a", "block": "b", "seed": 0, "status": "completed"})
    table.append({"point_id": "b", "block": "b", "seed": 1, "status": "error", "n": None})
    with open(path, "a") as fh:
        fh.write("c,b,2,compl")  # a write cut short by a crash
    again = ResultsTable(path, ["point_id"])
    assert again.done == {"a", "b"}
    assert _rows(tmp_path) == [
        {"point_id": "a", "block": "b", "seed": "0", "status": "completed", "m": "0.5", "n": ""},
        {"point_id": "b", "block": "b", "seed": "1", "status": "error", "m": "", "n": ""},
    ]


def test_a_small_sweep_on_two_local_workers_records_every_point_and_the_failures(tmp_path,
                                                                                 capsys):
    spec_path = _spec(tmp_path)
    # nine robots (four trackers) 2 m apart need 6 m of boundary with their straddlers: the
    # sine's is shorter, which only the world can tell, so those points fail when they run
    text = spec_path.read_text().replace('scenario = "star"', 'scenario = "sine"')
    text = text.replace('set = ["duration=2"]', 'set = ["duration=2", "start.spacing=2.0"]')
    spec_path.write_text(text + '"strategy.robots" = [3, 9]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(spec_path), "--workers", "2", "--out", str(out), "--quiet"]) == 1
    assert "8 of 16 points errored" in capsys.readouterr().err
    _assert_each_point_once(spec_path, out)
    rows = _rows(out)
    bad = [r for r in rows if r["strategy.robots"] == "9"]
    good = [r for r in rows if r["strategy.robots"] == "3"]
    assert len(bad) == len(good) == 8
    assert all(r["status"] == "error" and "does not fit" in r["error"] for r in bad)
    assert all(r["status"] == "completed" and float(r["straddle_fraction"]) == 1.0
               for r in good)
    assert (out / "sweep-radio_latency.png").stat().st_size > 0
    assert (out / "sweep-strategy_d_min.png").exists()
    assert main(["sweep", str(spec_path), "--out", str(out)]) == 2  # no silent overwrite


def test_a_bad_swept_value_stops_the_sweep_at_load_before_any_run(tmp_path, capsys):
    spec_path = _spec(tmp_path, d_min="[0.3, -1.0]")
    out = tmp_path / "out"
    assert main(["sweep", str(spec_path), "--workers", "2", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{spec_path} the spec: strategy.d_min=-1.0: key 'strategy.d_min' must be greater " \
           "than 0" in err and err.count("\n") == 1
    assert not out.exists(), "nothing is written"


class Interrupted(Exception):
    """Stands for a crash or a Ctrl-C in the middle of a sweep."""


def test_resume_after_an_interrupted_sweep_runs_only_the_missing_points(tmp_path):
    spec_path = _spec(tmp_path, seeds=3)
    spec, out = load_spec(str(spec_path)), tmp_path / "out"
    seen = []

    def interrupt(row):
        seen.append(row["point_id"])
        if len(seen) == 3:
            raise Interrupted

    with pytest.raises(Interrupted):
        run_sweep(spec, out, workers=2, progress=False, figures=False, on_row=interrupt)
    assert [r["point_id"] for r in _rows(out)] == seen
    result = run_sweep(spec, out, workers=2, resume=True, progress=False, figures=False)
    assert (result.skipped, result.ran) == (3, len(spec.points) - 3)
    assert result.statuses == {"completed": len(spec.points) - 3}
    _assert_each_point_once(spec_path, out)


def test_a_worker_killed_mid_sweep_loses_and_duplicates_no_point(tmp_path):
    spec_path = _spec(tmp_path, seeds=3, duration=3)
    spec, out = load_spec(str(spec_path)), tmp_path / "out"
    killed = []
    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
        def kill_a_busy_worker(row):
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:
                pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                killed.append((busy[0], len(client.processing()[busy[0]])))

        result = run_sweep(spec, out, scheduler=cluster.scheduler_address, progress=False,
                           figures=False, on_row=kill_a_busy_worker)
    assert killed and killed[0][1] >= 1  # the worker died holding work
    assert result.ran == len(spec.points) and result.statuses == {"completed": result.ran}
    _assert_each_point_once(spec_path, out)


def _start(args, log):
    return subprocess.Popen([sys.executable, "-m", *args], stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def test_a_sweep_through_a_scheduler_and_worker_started_on_loopback(tmp_path):
    scheduler_file = tmp_path / "scheduler.json"
    log = open(tmp_path / "dask.log", "w")
    procs = [_start(["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                     "--no-dashboard", "--scheduler-file", str(scheduler_file)], log)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(_start(["distributed.cli.dask_worker", address, "--nworkers", "1",
                             "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"], log))
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        spec_path, out = _spec(tmp_path, seeds=1), tmp_path / "out"
        assert main(["sweep", str(spec_path), "--scheduler", address, "--out", str(out),
                     "--quiet"]) == 0
        _assert_each_point_once(spec_path, out)
        assert {r["status"] for r in _rows(out)} == {"completed"}
    finally:
        for proc in reversed(procs):
            os.killpg(proc.pid, signal.SIGTERM)
        for proc in procs:
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        log.close()


def test_the_sweep_schema_accepts_every_shipped_spec_and_refuses_a_typo():
    import tomllib

    import jsonschema

    from testbed.studies.sweep_spec import sweep_schema

    validator = jsonschema.Draft202012Validator(sweep_schema())
    for name, path in shipped_sweeps().items():
        data = tomllib.loads(path.read_text())
        assert not list(validator.iter_errors(data)), name
        (data["block"][0] if "block" in data else data)["scenaro"] = "star"
        assert list(validator.iter_errors(data)), name


THREE_ENDS = """
name = "ends"
seeds = 1
[[block]]
scenario = "star"
set = ["duration=2"]
[[block]]
scenario = "star-strong"
set = ["duration=40"]
[[block]]
scenario = "saddle"
set = ["duration=20", 'start.kind="explicit"',
       "start.positions=[[4.2, 2.0], [4.5, 2.0], [4.7, 2.0]]"]
"""
"""A run that holds, one that completes but loses the straddle at t = 38.30, and one whose
robots start right of the saddle's manifold and diverge."""


def test_a_sweeps_line_and_rows_lead_with_the_verdict_before_the_status(tmp_path, capsys):
    spec_path, out = tmp_path / "ends.toml", tmp_path / "out"
    spec_path.write_text(THREE_ENDS)
    assert main(["sweep", str(spec_path), "--workers", "1", "--out", str(out), "--quiet"]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert "3 run in " in line
    assert line.endswith("runs/s): 1 held, 1 lost, 1 diverged; statuses: 2 completed, 1 diverged")
    with open(out / "results.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert header[header.index("status") - 2:header.index("status")] == ["verdict", "held"]
    assert {"straddle_fraction [fraction]", "c_error_mean [m]", "wall_seconds [s]"} <= \
        set(header), "headings with their units"
    rows = {r["block"]: r for r in _rows(out)}
    assert (rows["star"]["verdict"], rows["star"]["held"]) == ("holds", "True")
    assert (rows["star-strong"]["verdict"], rows["star-strong"]["held"]) == \
        ("lost at t = 38.30", "False")
    assert rows["saddle"]["status"] == "diverged" and rows["saddle"]["held"] == "False"
    assert rows["saddle"]["verdict"].startswith("diverged at t = ")


def test_a_table_written_before_the_verdict_columns_resumes_with_them_in_place(tmp_path):
    spec = load_spec(str(_spec(tmp_path, seeds=1, d_min="[0.3]")))
    out = tmp_path / "out"
    run_sweep(spec, out, workers=1, progress=False, figures=False)
    with open(out / "results.csv", newline="") as fh:
        table = list(csv.reader(fh))
    new = [k for k, c in enumerate(table[0]) if c in ("verdict", "held")]
    old = [[c for k, c in enumerate(r) if k not in new] for r in table]
    assert old[0][4:6] == ["seed", "status"], "the table as an older version wrote it"
    with open(out / "results.csv", "w", newline="") as fh:
        csv.writer(fh).writerows(old[:2])  # and interrupted after its first row
    result = run_sweep(spec, out, workers=1, resume=True, progress=False)
    assert (result.skipped, result.ran, result.verdicts) == (1, 1, {"held": 1})
    with open(out / "results.csv", newline="") as fh:
        header, *rows = list(csv.reader(fh))
    assert header[4:8] == ["seed", "verdict", "held", "status"]
    kept = dict(zip(header, rows[0], strict=True))
    assert kept == {**dict(zip(old[0], old[1], strict=True)), "verdict": "", "held": ""}
    assert dict(zip(header, rows[1], strict=True))["verdict"] == "holds"
    assert (out / "sweep-radio_latency.png").stat().st_size > 0, "the figures read the table"
