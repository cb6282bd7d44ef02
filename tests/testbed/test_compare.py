"""``testbed compare``: suites, the parallel runner, the scores and tables, the CLI."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from testbed.cli import main
from testbed.settings.scenario import load_scenario
from testbed.studies.compare import (
    GOAL_ERROR,
    SUITES,
    Case,
    RunResult,
    RunSpec,
    Suite,
    aggregate,
    compare,
    run_suite,
    write_tables,
)

TINY = Suite("tiny", "two short cases", (
    Case("saddle-5s", "saddle", ("duration=5.0",)),
    Case("star-strong-5s", "star-strong", ("duration=5.0",)),
))


def _metrics(straddle, error_dmin, loss=None, d_min=0.3):
    return {"straddle_fraction": straddle, "first_straddle_loss_t": loss,
            "c_error_mean": error_dmin * d_min, "c_error_p95": 2 * error_dmin * d_min,
            "c_error_mean_dmin": error_dmin, "c_error_p95_dmin": 2 * error_dmin,
            "arc_speed": 0.1}


def _result(strategy, case, seed, metrics=None, simulated=30.0, error=None):
    spec = RunSpec(strategy, Case(case, "saddle"), seed, Path("/nonexistent"))
    summary = None if metrics is None else {"metrics": metrics, "simulated_seconds": simulated}
    return RunResult(spec, summary, error, scheduled=30.0)


def test_the_default_suite_holds_the_protocols_cases_and_their_noisy_twins():
    labels = [c.label for c in SUITES["default"].cases]
    base = ["saddle", "sine", "sine-strong", "star", "star-strong", "star-sharp",
            "double-gyre-static", "double-gyre"]
    assert labels[:8] == base
    noisy = [c for c in SUITES["default"].cases if c.label.endswith("+noise")]
    assert [c.label[:-len("+noise")] for c in noisy] == [b for b in base if "gyre" not in b]
    for case in noisy:
        scn = load_scenario(case.scenario, list(case.overrides))
        assert scn.noise.environmental == scn.noise.measurement == 0.005
    assert load_scenario("sine-strong").flow.params["a"] == 0.1
    assert load_scenario("star-sharp").flow.params["amplitude"] == 0.2
    for suite in SUITES.values():
        for case in suite.cases:
            load_scenario(case.scenario, list(case.overrides))


def test_aggregate_takes_means_minima_and_the_earliest_loss_over_seeds():
    results = [
        _result("a", "x", 0, _metrics(1.0, 0.05)),
        _result("a", "x", 1, _metrics(0.8, 0.15, loss=12.0)),
        _result("a", "x", 2, _metrics(0.9, 0.10, loss=7.5), simulated=20.0),
        _result("b", "x", 0, _metrics(1.0, 0.02)),
        _result("b", "x", 1, error="ValueError: boom (x.py:1)"),
    ]
    a, b = aggregate(results)
    assert (a.strategy, a.case, a.runs, a.failed) == ("a", "x", 3, 0)
    assert math.isclose(a.straddle_mean, 0.9) and a.straddle_min == 0.8
    assert math.isclose(a.error_mean_dmin, 0.1) and math.isclose(a.error_mean, 0.03)
    assert math.isclose(a.error_p95_dmin, 0.2)
    assert a.first_loss == 7.5 and a.lost_runs == 2
    assert a.ended_early == 1 and a.earliest_end == 20.0
    assert not a.holds and not a.accurate
    assert (b.runs, b.failed, b.errors) == (2, 1, ["ValueError: boom (x.py:1)"])
    assert b.straddle_min == 1.0 and not b.holds, "a failed run never holds"


def test_tables_mark_the_goal_and_list_the_failures(tmp_path):
    results = [_result("good", "x", 0, _metrics(1.0, GOAL_ERROR)),
               _result("close", "x", 0, _metrics(1.0, 1.01 * GOAL_ERROR)),
               _result("broken", "x", 0, error="RuntimeError: no")]
    text = write_tables(aggregate(results), tmp_path, "T", seeds=1)
    assert "| x | **100.0% / 0.1** | 100.0% / 0.1 | failed ! |" in text
    assert "| broken | x | n/a | n/a | 0 | never | n/a |" in text
    assert "- broken / x: RuntimeError: no" in text
    assert "| **cases** | 1 hold, 1 accurate of 1 | 1 hold, 0 accurate of 1 | " \
           "0 hold, 0 accurate of 1 |" in text
    assert (tmp_path / "table.md").read_text() == text
    with open(tmp_path / "table.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["strategy"] for r in rows] == ["good", "close", "broken"]
    assert [r["accurate"] for r in rows] == ["True", "False", "False"]
    assert rows[2]["errors"] == "RuntimeError: no"


def test_a_failing_run_is_recorded_and_the_comparison_goes_on(tmp_path):
    specs = [RunSpec("hybrid", Case("bad", "saddle", ("flow.rate=-1.0",)), 0, tmp_path / "a"),
             RunSpec("hybrid", TINY.cases[0], 0, tmp_path / "b")]
    bad, good = run_suite(specs, workers=1)
    assert bad.summary is None and "rate" in bad.error
    assert good.error is None and good.summary["metrics"]["straddle_fraction"] == 1.0


def test_compare_writes_tables_runs_and_figures_the_same_in_parallel(tmp_path):
    serial, _ = compare(["paper", "hybrid"], TINY, 2, tmp_path / "serial", workers=1)
    pooled, text = compare(["paper", "hybrid"], TINY, 2, tmp_path / "pooled", workers=2)
    assert [vars(r) for r in serial] == [vars(r) for r in pooled]
    out = tmp_path / "pooled"
    assert (out / "trajectories.png").stat().st_size > 0
    assert (out / "runs" / "hybrid" / "star-strong-5s-seed1" / "run.npz").is_file()
    assert not list((out / "runs").rglob("*.png")), "runs are written without figures"
    assert "| saddle-5s | **100.0% / 0** | **100.0% / 0** |" in text


def test_the_cli_runs_a_suite_and_rejects_unknown_names(tmp_path, capsys):
    out = tmp_path / "quick"
    code = main(["compare", "--suite", "quick", "--strategies", "hybrid", "--seeds", "1",
                 "--workers", "1", "--out", str(out), "--no-figures", "--quiet"])
    assert code == 0
    assert "| star-strong-40s |" in capsys.readouterr().out
    assert (out / "table.md").is_file() and not (out / "trajectories.png").exists()
    assert main(["compare", "--strategies", "paper,nope", "--out", str(out)]) == 2
    assert "'nope'" in capsys.readouterr().err
    assert main(["compare", "--suite", "nope", "--out", str(out)]) == 2
    with pytest.raises(SystemExit):
        main(["compare", "--backend", "nope"])
