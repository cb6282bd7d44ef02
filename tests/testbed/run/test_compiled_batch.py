"""The compiled batch period (testbed.run.compiled_batch): a batch in its case runs on the
compiled kernels and every run is the run done alone, bit for bit, array by array of run.npz and
summary by summary; a run outside the case, or one that leaves it, runs on the stepper and says
why."""

import csv

import numpy as np
import pytest

from testbed.run.batch import execute_batch, run_batch
from testbed.run.compiled_batch import COMPILED, not_compiled_because
from testbed.run.rundir import execute, summarize
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario

NOISY = ["noise.environmental=0.004", "noise.measurement=0.003",
         "localizer.position_sigma=0.002", "localizer.heading_sigma=0.01"]
"""Every random stream of a kinematic run the compiled case draws from."""

VARIANTS = [
    ("star", ["duration=30"]),
    ("star", ["duration=10", *NOISY]),
    ("star", ["duration=20", "strategy.robots=7", "strategy.history=3"]),
    ("sine", ["duration=20", "strategy.qb_rule=dot", "strategy.segment_path=straddlers",
              "strategy.switching=memoryless", "strategy.return_margin=0.5",
              "strategy.filter_tau=0"]),
    ("saddle", ["duration=20", "strategy.robots=5", "start.spacing=0.5", "strategy.history=4",
                "strategy.segment_points=81", "strategy.history_period=0.25"]),
]
"""The case's choices: its noises, chains of 3, 5 and 7, sample histories that shift (h > 1,
Delta T above the period), both segment paths and q_B rules, both switchings, the return guard,
no filter."""


OWN = [[], ["strategy.gain=0.8", "strategy.lookahead=0.15"],
       ["strategy.d_min=0.25", "strategy.top_speed=0.25", "strategy.arrive_tol=0.1"]]
"""Each run's own settings in a batch (with the seeds 0, 1, 2): without noise a run's seed
changes nothing, and the kernels read these per run."""


def _alone(scn):
    with build_world(scn) as world:
        record = run_world(world)
        return record, summarize(world, record)


def _batch(scns):
    worlds = [build_world(scn) for scn in scns]
    try:
        records = run_batch(worlds)
        return records, [summarize(w, r) for w, r in zip(worlds, records, strict=True)]
    finally:
        for world in worlds:
            world.close()


def _same(a, b):
    assert a.status == b.status
    assert [f.as_dict() for f in a.faults] == [f.as_dict() for f in b.faults]
    assert list(a.series) == list(b.series)
    for key in a.series:
        assert a.series[key].dtype == b.series[key].dtype, key
        assert np.array_equal(a.series[key], b.series[key]), key


@pytest.mark.parametrize(("name", "sets"), VARIANTS)
def test_a_batch_in_the_compiled_case_gives_every_run_its_run_alone_bit_for_bit(name, sets):
    scns = [load_scenario(name, [*sets, *own], seed) for seed, own in enumerate(OWN)]
    records, summaries = _batch(scns)
    assert [r.engine for r in records] == [COMPILED] * 3
    for scn, record, summary in zip(scns, records, summaries, strict=True):
        alone, alone_summary = _alone(scn)
        assert alone.engine == "stepper"
        _same(record, alone)
        assert summary["metrics"] == alone_summary["metrics"]
        assert summary["status"] == alone_summary["status"] == "completed"
    # each run's own settings move it, so the equality above is not one run three times
    ends = [r.series["true_xy"][-1].tolist() for r in records]
    assert ends[0] != ends[1] != ends[2] != ends[0]


def test_a_run_that_leaves_the_domain_is_given_back_and_run_again_on_the_stepper():
    scns = [load_scenario("sine-strong", ["duration=25"], seed) for seed in (0, 1)]
    records, summaries = _batch(scns)
    for scn, record in zip(scns, records, strict=True):
        alone, _ = _alone(scn)
        assert alone.status == "diverged" and alone.faults, "the case this test is about"
        _same(record, alone)
        assert record.engine.startswith("stepper: left the compiled case at t = 20.3")
        assert "outside the domain" in record.engine


def test_runs_outside_the_case_run_on_the_stepper_with_the_reason_in_results_csv(tmp_path):
    scns = [load_scenario("star", ["duration=3"], 0),
            load_scenario("star", ["duration=3", "noise.measurement=0.003"], 1),
            load_scenario("star", ["duration=3", "strategy.name=hybrid"], 2),
            load_scenario("star", ["duration=3", "strategy.robots=5",
                                   "start.disable=[[0, 1.0]]"], 3),
            load_scenario("star", ["duration=3", "localizer.dropout=0.2"], 4),
            load_scenario("star", ["duration=3", "radio.latency=0.3"], 5),
            load_scenario("star", ["duration=3"], 6)]
    summaries = execute_batch(scns, tmp_path / "batch", figures=False)
    with (tmp_path / "batch" / "results.csv").open() as f:
        engine = {row["run"]: row["engine"] for row in csv.DictReader(f)}
    assert engine["seed0"] == engine["seed1"] == engine["seed6"] == COMPILED
    assert engine["seed2"].startswith("stepper: trackers other than the paper tracker")
    assert engine["seed3"].startswith("stepper: the team is a Disabled")
    assert engine["seed4"] == "stepper: a localizer other than the truth without latency or dropout"
    assert engine["seed5"] == "stepper: a radio between the robots"
    for scn, summary in zip(scns, summaries, strict=True):
        alone = execute(scn, tmp_path / f"alone{scn.seed}", figures=False)
        with np.load(tmp_path / "batch" / f"seed{scn.seed}" / "run.npz") as a, \
                np.load(tmp_path / f"alone{scn.seed}" / "run.npz") as b:
            assert sorted(a.files) == sorted(b.files)
            for key in a.files:  # a lost tracker's error is NaN
                assert np.array_equal(a[key], b[key], equal_nan=a[key].dtype.kind == "f"), key
        assert summary["metrics"] == alone["metrics"]


def test_the_case_is_told_apart_by_what_it_cannot_compile():
    with build_world(load_scenario("star")) as world:
        assert not_compiled_because(world) is None
    with build_world(load_scenario("double-gyre", ["localizer.latency=0.2"])) as world:
        assert not_compiled_because(world).startswith("a localizer other than the truth")
    with build_world(load_scenario("arena-star", ["duration=1"])) as world:
        assert not_compiled_because(world).startswith("not a kinematic run")
