"""``testbed compare``: suites, a comparison as a sweep, the scores and tables, the CLI."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from testbed.cli import main
from testbed.errors import UsageError
from testbed.figures.quantities import read_rows
from testbed.scoring.verdict import exit_status
from testbed.settings.scenario import load_scenario
from testbed.studies.compare import (
    GOAL_ERROR,
    SUITES,
    Case,
    Row,
    Suite,
    aggregate,
    compare,
    compare_spec,
    write_tables,
)
from testbed.studies.sweep_points import run_point

TINY = Suite("tiny", "two short cases", (
    Case("saddle-5s", "saddle", ("duration=5.0",)),
    Case("star-strong-5s", "star-strong", ("duration=5.0",)),
))


def _row(tracker, case, seed, straddle=None, error_dmin=None, loss=None, simulated=30.0,
         error="", d_min=0.3, status="completed"):
    """A results-table row as ``results.csv`` holds it (every cell a string)."""
    row = {"point_id": f"{tracker}-{case}-{seed}", "block": case, "strategy.name": tracker,
           "seed": str(seed), "status": "error" if error else status, "error": error,
           "simulated_seconds": "" if error else str(simulated), "scheduled_seconds": "30.0"}
    if straddle is not None:
        row.update(straddle_fraction=str(straddle), first_straddle_loss_t="" if loss is None
                   else str(loss), c_error_mean=str(error_dmin * d_min),
                   c_error_p95=str(2 * error_dmin * d_min), c_error_mean_dmin=str(error_dmin),
                   c_error_p95_dmin=str(2 * error_dmin), arc_speed="0.1")
    return row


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
    assert load_scenario("sine-strong").flow.params.a == 0.1
    assert load_scenario("star-sharp").flow.params.amplitude == 0.2
    for suite in SUITES.values():
        for case in suite.cases:
            load_scenario(case.scenario, list(case.overrides))


def test_aggregate_takes_means_minima_and_the_earliest_loss_over_seeds():
    rows = [
        _row("a", "x", 0, 1.0, 0.05),
        _row("a", "x", 1, 0.8, 0.15, loss=12.0),
        _row("a", "x", 2, 0.9, 0.10, loss=7.5, simulated=20.0),
        _row("b", "x", 0, 1.0, 0.02),
        _row("b", "x", 1, error="ValueError: boom"),
    ]
    a, b = aggregate(rows)
    assert (a.strategy, a.case, a.runs, a.failed) == ("a", "x", 3, 0)
    # seed 2 ran 20 of its 30 s: its 90% of the time it ran is 60% of its duration
    assert math.isclose(a.straddle_mean, (1.0 + 0.8 + 0.6) / 3) and a.straddle_min == 0.6
    assert math.isclose(a.error_mean_dmin, 0.1) and math.isclose(a.error_mean, 0.03)
    assert math.isclose(a.error_p95_dmin, 0.2)
    assert a.first_loss == 7.5 and a.lost_runs == 2
    assert a.ended_early == 1 and a.earliest_end == 20.0
    assert not a.holds and not a.accurate
    assert (b.runs, b.failed, b.errors) == (2, 1, ["ValueError: boom"])
    assert b.straddle_min == 1.0 and not b.holds, "a failed run never holds"


def test_a_run_that_ends_early_counts_the_time_it_did_not_run_as_not_held(tmp_path):
    rows = [_row("a", "x", 0, 1.0, 0.05), _row("a", "x", 1, 1.0, 0.05, simulated=24.0),
            _row("b", "x", 0, 1.0, 0.05), _row("b", "x", 1, 1.0, 0.05, simulated=29.8)]
    a, b = aggregate(rows)
    assert a.straddle_min == 0.8 and a.ended_early == 1 and not a.holds and not a.accurate
    assert b.straddle_min == 1.0 and b.ended_early == 0 and b.accurate, "99% or more is a full run"
    text = write_tables([a, b], tmp_path, "T", seeds=2)
    assert "| x | 80.0% / 0.05 ! | **100.0% / 0.05** |" in text
    assert "the time it did not run counts as not held" in text


def test_a_run_that_followed_its_structure_out_is_scored_over_the_time_it_was_in_the_domain(
        tmp_path):
    """reached_edge (straddling where the truth meets the wall) holds over the time it ran; a run
    that left the domain off its structure (diverged) never holds, even at 99.5% of its time."""
    rows = [_row("a", "x", 0, 1.0, 0.05), _row("a", "x", 1, 1.0, 0.05, simulated=21.0,
                                               status="reached_edge"),
            _row("b", "x", 0, 1.0, 0.05), _row("b", "x", 1, 1.0, 0.05, simulated=21.0,
                                               status="diverged"),
            _row("c", "x", 0, 1.0, 0.05, simulated=29.85, status="diverged")]
    a, b, c = aggregate(rows)
    assert a.holds and a.accurate and a.straddle_min == 1.0
    assert (a.followed_out, a.earliest_out, a.ended_early) == (1, 21.0, 0)
    assert not b.holds and b.straddle_min == 0.7 and (b.followed_out, b.ended_early) == (0, 1)
    assert not c.holds and c.straddle_min == 0.995
    text = write_tables([a, b, c], tmp_path, "T", seeds=2)
    assert "| x | **100.0% / 0.05** ^ | 70.0% / 0.05 ! | 99.5% / 0.05 ! |" in text
    assert "1 followed the structure out (t = 21)" in text


def test_the_gyre_team_that_follows_its_separatrix_into_the_wall_holds(tmp_path):
    """A real run of the steady gyre (its own tracker, "paper"): the team descends the
    separatrix, straddling, and leaves the domain where it meets the bottom wall at t = 4.0-4.1
    of 4.5 (status reached_edge): held."""
    suite = Suite("gyre", "the static gyre run into its wall",
                  (Case("gyre-out", "double-gyre-static", ("duration=4.5",)),))
    (row,), text = compare(["paper"], suite, [0], tmp_path / "cmp", workers=1,
                           figures=False)
    assert row.followed_out == 1 and 4.0 < row.earliest_out < 4.1
    assert row.holds and row.straddle_min == 1.0 and row.ended_early == 0
    assert "followed the structure out" in text


def test_a_team_at_the_wall_off_the_separatrix_did_not_follow_it_out(make_world):
    """exit_status against the gyre's real truth at t = 4: a straddle across the separatrix whose
    left robot crosses the bottom wall where the separatrix meets it reached its structure's
    end; the same team 30 units along the wall, both straddlers on one side, diverged."""
    world = make_world("double-gyre-static", "duration=4.5")
    truth, box = world.truth, world.flow.domain
    (end,) = [p for line in truth.polylines(4.0) for p in (line[0], line[-1]) if p[1] < 2.0]
    at_end = np.array([[end[0] - 1.0, 1.0], [end[0], 1.0], [end[0] + 1.0, 1.0]])
    left_out = at_end + np.array([[0.0, -1.1], [0.0, 0.0], [0.0, 0.0]])
    assert exit_status(truth, box, world.triples, 2.0, 4.0, at_end, left_out) == "reached_edge"
    away = np.array([[30.0, 0.0]])
    assert exit_status(truth, box, world.triples, 2.0, 4.0, at_end - away,
                       left_out - away) == "diverged"


def test_tables_mark_the_goal_and_list_the_failures(tmp_path):
    rows = [_row("good", "x", 0, 1.0, GOAL_ERROR), _row("close", "x", 0, 1.0, 1.01 * GOAL_ERROR),
            _row("broken", "x", 0, error="RuntimeError: no")]
    text = write_tables(aggregate(rows), tmp_path, "T", seeds=1)
    assert "| x | **100.0% / 0.1** | 100.0% / 0.1 | failed ! |" in text
    assert "| broken | x | n/a | n/a | 0 | never | n/a |" in text
    assert "- broken / x: RuntimeError: no" in text
    assert "| **cases** | 1 hold, 1 accurate of 1 | 1 hold, 0 accurate of 1 | " \
           "0 hold, 0 accurate of 1 |" in text
    assert (tmp_path / "table.md").read_text() == text
    assert (tmp_path / "table.csv").read_text().startswith(
        "strategy,case,runs,failed,ended_early,earliest_end [s],followed_out,earliest_out [s],"
        "straddle_mean [fraction],")
    table = read_rows(tmp_path / "table.csv")
    assert [r["strategy"] for r in table] == ["good", "close", "broken"]
    assert [r["accurate"] for r in table] == ["True", "False", "False"]
    assert table[2]["errors"] == "RuntimeError: no"


def test_a_comparison_is_a_sweep_whose_points_are_validated_before_any_run():
    spec = compare_spec(["paper", "hybrid"], TINY, (0, 3))
    assert len(spec.points) == 2 * 2 * 2 and spec.save_runs
    first = spec.points[0]
    assert (first.block, first.seed, first.run_name) == ("saddle-5s", 0, "paper/saddle-5s-seed0")
    assert first.overrides == ("duration=5.0", 'strategy.name="paper"')
    assert first.steps == 50, "5 s at the saddle's 0.1 s control period"
    bad = Suite("bad", "a typo", (Case("typo", "saddle", ("flow.rat=1.0",)),))
    with pytest.raises(UsageError, match="compare suite 'bad' case 'typo': flow.rat=1.0: "
                                         "key 'flow.rat' is not a setting"):
        compare_spec(["paper"], bad, (0,))


def test_a_failing_run_is_recorded_and_the_comparison_goes_on(tmp_path, monkeypatch):
    spec = compare_spec(["hybrid"], TINY, (0,))
    row = run_point(spec.points[0], str(tmp_path))
    assert row["status"] == "completed" and row["straddle_fraction"] == 1.0
    broken = dataclasses.replace(spec.points[0], scenario=str(tmp_path / "gone.toml"))
    row = run_point(broken, str(tmp_path))
    assert row["status"] == "error" and "gone.toml" in row["error"]


def test_compare_writes_tables_runs_and_figures_the_same_in_parallel(tmp_path):
    serial, _ = compare(["paper", "hybrid"], TINY, (0, 1), tmp_path / "serial", workers=1)
    pooled, text = compare(["paper", "hybrid"], TINY, (0, 1), tmp_path / "pooled", workers=2)
    def scores(rows):  # the cost per step is a timing: measured, not repeatable
        return [{k: v for k, v in vars(r).items() if k != "step_us"} for r in rows]

    assert scores(serial) == scores(pooled)
    assert all(0 < r.step_us < 1e5 for r in serial + pooled)
    assert "± " in text and "us per step" in text
    out = tmp_path / "pooled"
    assert (out / "trajectories.png").stat().st_size > 0
    assert (out / "runs" / "hybrid" / "star-strong-5s-seed1" / "run.npz").is_file()
    assert (out / "results.csv").is_file() and (out / "spec.toml").is_file()
    assert not list((out / "runs").rglob("*.png")), "runs are written without figures"
    assert "| saddle-5s | **100.0% / 0** | **100.0% / 0** |" in text
    resumed, again = compare(["paper", "hybrid"], TINY, (0, 1), out, workers=1, resume=True)
    assert again == text, "a finished comparison resumes to the same table without running"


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
    assert main(["compare", "--seeds", "3:1", "--out", str(out)]) == 2
    assert "--seeds '3:1'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["compare", "--backend", "nope"])


def test_the_cli_closes_with_the_runs_verdicts_then_statuses_as_its_table_gives_them(
        tmp_path, capsys):
    out = tmp_path / "quick"
    assert main(["compare", "--suite", "quick", "--strategies", "paper", "--seeds", "1",
                 "--workers", "1", "--out", str(out), "--no-figures", "--quiet"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = read_rows(out / "results.csv")
    for row in rows:
        summary = json.loads((out / "runs" / "paper" / f"{row['block']}-seed0" /
                              "summary.json").read_text())
        assert (row["verdict"], row["held"]) == (summary["verdict"]["label"],
                                                 str(summary["verdict"]["held"]))
    held = sum(r["held"] == "True" for r in rows)
    assert 0 < held < len(rows) == 3, "the suite has runs that hold and runs that do not"
    assert f"compare quick: 3 run: {held} held, {3 - held} lost; statuses: 3 completed" in lines


def test_the_means_grid_gives_each_cell_with_its_interval_where_it_shows(tmp_path):
    rows = [Row("paper", "star", 3, 0, straddle_mean=0.5, straddle_min=0.2, straddle_ci=0.1,
                error_mean_dmin=0.81, error_dmin_ci=0.001),
            Row("paper", "sine", 3, 3, errors=["boom"] * 3)]
    text = write_tables(rows, tmp_path, "t", 3)
    means = text[text.index("Means over the seeds, straddle"):]
    assert "| star | 50.0% ± 10% / 0.81 |" in means  # 0.001 does not show at 0.81's digits
    assert "| sine | failed |" in means
