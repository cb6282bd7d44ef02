"""The batch engine (testbed.run.batch): every run of a batch is the run done alone, bit for
bit, array by array of run.npz; runs that end leave the batch, and runs it cannot take run
alone."""

import csv
import json

import numpy as np
import pytest

from testbed.cli import main
from testbed.figures.quantities import read_rows
from testbed.run.batch import batched_runs, execute_batch, run_batch
from testbed.run.rundir import execute
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.scoring.verdict import verdict
from testbed.settings.scenario import load_scenario
from testbed.sim.kinematic import advance_together, batch_key

NOISY = ["duration=6", "noise.environmental=0.004", "noise.measurement=0.003",
         "localizer.position_sigma=0.002", "localizer.dropout=0.2"]
"""Every random stream of a kinematic run in use, so that a batch that shared or reordered one
would show."""


def _alone(name, sets, seed):
    with build_world(load_scenario(name, sets, seed)) as world:
        return run_world(world)


def _same(a, b):
    assert a.status == b.status
    assert [f.as_dict() for f in a.faults] == [f.as_dict() for f in b.faults]
    assert a.series.keys() == b.series.keys()
    for key in a.series:
        assert np.array_equal(a.series[key], b.series[key]), key


def test_a_batch_of_seeds_writes_each_seed_run_alone_bit_for_bit(tmp_path):
    scns = [load_scenario("star", NOISY, seed) for seed in (0, 1, 2)]
    summaries = execute_batch(scns, tmp_path / "batch", figures=False)
    for scn, summary in zip(scns, summaries, strict=True):
        alone = execute(scn, tmp_path / f"alone{scn.seed}", figures=False)
        with np.load(tmp_path / "batch" / f"seed{scn.seed}" / "run.npz") as a, \
                np.load(tmp_path / f"alone{scn.seed}" / "run.npz") as b:
            assert sorted(a.files) == sorted(b.files)
            for key in a.files:
                assert np.array_equal(a[key], b[key]), key
        assert summary["metrics"] == alone["metrics"] and summary["status"] == alone["status"]
    # the noise is on: the seeds differ, so equality above is not the same run three times
    with np.load(tmp_path / "batch" / "seed0" / "run.npz") as a, \
            np.load(tmp_path / "batch" / "seed1" / "run.npz") as b:
        assert not np.array_equal(a["true_xy"], b["true_xy"])


def test_a_batchs_seeds_of_one_scenario_share_its_seed_free_world_and_no_other():
    scns = [load_scenario("star", ["duration=1"], seed) for seed in (0, 1, 2)]
    scns += [load_scenario("star", ["duration=2"], 0), load_scenario("saddle", ["duration=1"])]
    (chunk, worlds, records), = batched_runs(scns)
    truths = [world.truth for world in worlds]
    assert truths[0] is truths[1] is truths[2]
    assert len({id(truth) for truth in truths[2:]}) == 3  # another duration, another flow
    assert worlds[0].simulator is not worlds[1].simulator
    assert all(r.status == "completed" for r in records)


def test_runs_of_other_lengths_and_flows_leave_or_join_their_own_batch():
    radio_teams = [*NOISY, "radio.latency=0.3", "radio.drop=0.3",
                   "start.points=[[4.05, 2.7], [0.75, 2.7]]"]  # two teams behind a lossy radio
    cases = [("star", ["duration=2"], 0), ("star", NOISY, 4), ("saddle", NOISY, 1),
             ("sine", ["duration=3", "noise.environmental=0.01"], 2), ("star", NOISY, 5),
             ("star", radio_teams, 6)]
    worlds = [build_world(load_scenario(name, sets, seed)) for name, sets, seed in cases]
    try:
        keys = {batch_key(world.simulator) for world in worlds}
        assert None not in keys and len(keys) < len(cases)  # some runs do share a batch
        records = run_batch(worlds)
    finally:
        for world in worlds:
            world.close()
    assert [len(r.series["t"]) for r in records] == [20, 60, 60, 30, 60, 60]
    assert records[-1].series["estimate_xy"].shape[1] == 2
    for record, (name, sets, seed) in zip(records, cases, strict=True):
        _same(record, _alone(name, sets, seed))


def test_an_arena_run_in_a_batch_runs_alone_with_its_own_result():
    cases = [("arena-star", ["duration=1"], 0), ("star", NOISY, 3)]
    worlds = [build_world(load_scenario(name, sets, seed)) for name, sets, seed in cases]
    try:
        assert batch_key(worlds[0].simulator) is None
        records = run_batch(worlds)
    finally:
        for world in worlds:
            world.close()
    for record, (name, sets, seed) in zip(records, cases, strict=True):
        _same(record, _alone(name, sets, seed))


def test_run_seeds_writes_a_directory_per_seed_and_results_csv(tmp_path, capsys):
    out = tmp_path / "seeds"
    assert main(["run", "star", "--seeds", "3:5", "--set", "duration=2", "--out", str(out),
                 "--quiet", "--no-report"]) == 0
    assert "results.csv" in capsys.readouterr().out
    with (out / "results.csv").open() as f:
        header = next(csv.reader(f))
    # every heading with its unit, in the scenario's (the star's are metres and seconds)
    for heading in ("straddle_fraction [fraction]", "c_error_mean [m]", "c_error_mean_dmin [d_min]",
                    "arc_speed [m/s]", "first_straddle_loss_t [s]", "simulated_seconds [s]",
                    "wall_seconds [s]", "seed", "verdict", "status"):
        assert heading in header, heading
    assert (out / "seed3" / "run.csv").read_text().splitlines()[0] == (
        "t [s],robot,team,role,true_x [m],true_y [m],measured_x [m],measured_y [m],"
        "measured_u [m/s],measured_v [m/s],V [m/s],theta [rad],mode,saturated,estimate_x [m],"
        "estimate_y [m]")
    rows = read_rows(out / "results.csv")
    assert [(r["run"], r["seed"], r["status"]) for r in rows] == [
        ("seed3", "3", "completed"), ("seed4", "4", "completed")]
    for row in rows:
        summary = json.loads((out / row["run"] / "summary.json").read_text())
        assert summary["seed"] == int(row["seed"])
        assert float(row["straddle_fraction"]) == summary["metrics"]["straddle_fraction"]


def test_run_seeds_results_csv_gives_each_runs_verdict_before_its_status(tmp_path):
    out = tmp_path / "seeds"
    assert main(["run", "star-strong", "--seeds", "2", "--set", "duration=40", "--out",
                 str(out), "--quiet", "--no-report"]) == 0
    with (out / "results.csv").open() as f:
        header, *rows = list(csv.reader(f))
    assert header[header.index("status") - 2:header.index("status")] == ["verdict", "held"]
    for row in (dict(zip(header, r, strict=True)) for r in rows):
        found = verdict(json.loads((out / row["run"] / "summary.json").read_text()))
        assert (row["verdict"], row["held"]) == (found["label"], str(found["held"]))
        assert row["verdict"] == "lost at t = 38.30"


@pytest.mark.parametrize("args", [["--seeds", "2:1"], ["--seeds", "0:2", "--seed", "1"]])
def test_run_seeds_refuses_bad_input_in_one_line_and_writes_nothing(tmp_path, capsys, args):
    out = tmp_path / "bad"
    assert main(["run", "star", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--seed" in err
    assert not out.exists()


def test_a_simulator_advanced_together_refuses_other_commands_than_it_was_advanced_with():
    worlds = [build_world(load_scenario("star", ["duration=1"], seed)) for seed in (0, 1)]
    try:
        sims = [world.simulator for world in worlds]
        for world in worlds:
            world.simulator.reset(world.initial_poses, 0.0)
        speed, heading = np.full(3, 0.1), np.zeros(3)
        advance_together(sims, [(speed, heading), (speed, heading)])
        with pytest.raises(ValueError, match="differ from those advanced together"):
            sims[0].step(speed.copy(), heading, np.zeros((3, 3)))
        sims[1].step(speed, heading, np.zeros((3, 3)))  # the same arrays complete the period
        assert sims[1].t == pytest.approx(0.1)
    finally:
        for world in worlds:
            world.close()


def test_a_batch_of_named_scenarios_writes_name_seed_directories_arena_runs_alone(tmp_path):
    scns = [load_scenario("arena-star", ["duration=1"], 0), load_scenario("star", NOISY, 2)]
    summaries = execute_batch(scns, tmp_path / "mixed", figures=False)
    assert [s["backend"] for s in summaries] == ["pybullet", "kinematic"]
    for scn in scns:
        alone = tmp_path / f"alone-{scn.name}"
        execute(scn, alone, figures=False)
        with np.load(tmp_path / "mixed" / f"{scn.name}-seed{scn.seed}" / "run.npz") as a, \
                np.load(alone / "run.npz") as b:
            assert sorted(a.files) == sorted(b.files)
            assert all(np.array_equal(a[key], b[key]) for key in a.files)
    with (tmp_path / "mixed" / "results.csv").open() as f:
        assert [r["run"] for r in csv.DictReader(f)] == ["arena-star-seed0", "star-seed2"]


PIM_SADDLE = ['truth.kind="pim"', "truth.region=[0.5, 4.3, 0.5, 5.0]", "truth.half_width=0.8",
              "truth.every=30.0", "truth.horizon=40.0", *NOISY]
"""The saddle scored by a traced (PIM) truth, which runs of the same case share."""


def test_runs_of_one_case_share_its_traced_truth_and_score_as_with_their_own(monkeypatch):
    from testbed.groundtruth import truths

    monkeypatch.setattr(truths, "_shared", truths.OrderedDict())
    with build_world(load_scenario("saddle", PIM_SADDLE, 0)) as first, \
            build_world(load_scenario("saddle", PIM_SADDLE, 1)) as second, \
            build_world(load_scenario("saddle", [*PIM_SADDLE, "strategy.d_min=0.25"], 0)) as other:
        assert second.truth is first.truth, "another seed of the same case"
        assert other.truth is not first.truth, "d_min sets the truth's accuracy: not shared"
        with pytest.raises(ValueError, match="read-only"):
            first.truth.points[0, 0] = 0.0
        shared = run_world(second)
        shared_c = first.truth.distance(shared.series["t"], shared.series["true_xy"])
    truths._shared.clear()
    with build_world(load_scenario("saddle", PIM_SADDLE, 1)) as fresh:
        assert fresh.truth is not first.truth
        _same(shared, run_world(fresh))
        assert np.array_equal(shared_c, fresh.truth.distance(shared.series["t"],
                                                             shared.series["true_xy"]))


def test_a_sweeps_batch_gives_each_point_the_row_it_gets_alone_and_isolates_a_bad_one(tmp_path):
    from testbed.studies.sweep_points import batches, run_point, run_points
    from testbed.studies.sweep_spec import SweepPoint

    def point(seed, sets=NOISY, block="star"):
        return SweepPoint(f"p{seed}-{len(sets)}", block, "star", tuple(sets), (), seed, steps=60)

    good = [point(seed) for seed in (0, 1, 2)]
    bad = point(3, [*NOISY, "strategy.d_min=-1"])
    rows = run_points([good[0], bad, good[1], good[2]], str(tmp_path / "batch"))
    assert [r["status"] for r in rows] == ["completed", "error", "completed", "completed"]
    assert "strategy.d_min" in rows[1]["error"]
    for p, row in zip(good, [rows[0], *rows[2:]], strict=True):
        alone = run_point(p, str(tmp_path / "alone"))
        assert {k: v for k, v in row.items() if k != "wall_seconds"} == \
            {k: v for k, v in alone.items() if k != "wall_seconds"}
        with np.load(tmp_path / "batch" / p.point_id / "run.npz") as a, \
                np.load(tmp_path / "alone" / p.point_id / "run.npz") as b:
            assert all(np.array_equal(a[key], b[key]) for key in a.files)

    no_manifold = SweepPoint("p4", "saddle", "saddle", (  # valid, but fails when built
        *PIM_SADDLE, "truth.region=[3.0, 4.3, 0.5, 5.0]", "truth.half_width=0.4",
        "start.points=[[3.6, 3.0]]"), (), 4)
    rows = run_points([good[0], no_manifold], None)
    assert [r["status"] for r in rows] == ["completed", "error"]
    assert "found no manifold" in rows[1]["error"]
    assert rows[0] == {**run_point(good[0]), "wall_seconds": rows[0]["wall_seconds"]}

    few = batches([*good, point(5, block="other"), *[point(s) for s in range(6, 40)]], 2)
    assert sorted(len(t) for t in few) == [1, 4, 4, 4, 5, 5, 5, 5, 5], "4 tasks: 4 a worker"
    assert all(len({(p.block, p.scenario) for p in t}) == 1 for t in few)
    assert [len(t) for t in batches(good, 8)] == [1, 1, 1]
    cases = [point(s, block=f"case{s % 9}") for s in range(9 * 6)]
    assert sorted(len(t) for t in batches(cases, 2)) == [6] * 9, "enough tasks: a case each"


def test_a_sweep_starts_its_costliest_batches_first():
    from testbed.studies.sweep_points import batches
    from testbed.studies.sweep_spec import SweepPoint, checked

    def point(block, scenario, sets=()):
        return checked(SweepPoint(block, block, scenario, ("duration=2", *sets), (), 0))

    star, arena = point("star", "star"), point("arena", "arena-star")
    traced = point("traced", "saddle", PIM_SADDLE)
    assert star.cost < traced.cost and star.cost < arena.cost
    tasks = batches([star, arena, traced] * 4, 1)  # few: a task a point
    assert [t[0].block for t in tasks] == sorted(
        ["star", "arena", "traced"] * 4, key=lambda b: -{"star": star, "arena": arena,
                                                        "traced": traced}[b].cost)
