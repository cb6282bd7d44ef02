"""The benchmark scripts keep up with the code they measure (their figures are theirs to print,
never a test's): every script imports, and the functions that drive the testbed's own API run
on a short case and give sane results, so that ``make bench`` does not stop half-way on a
renamed or changed interface."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import numpy as np
import pytest

SCRIPTS = sorted(p.stem for p in (Path(__file__).parents[1] / "benchmarks").glob("*.py")
                 if p.stem != "__init__")


@pytest.mark.parametrize("name", SCRIPTS)
def test_every_benchmark_imports_and_has_a_main(name):
    module = importlib.import_module(f"benchmarks.{name}")
    assert callable(module.main)


def test_the_localizer_benchmark_scores_a_short_arena_run():
    from benchmarks.localizer import realtime_factor

    rtf, straddle, error = realtime_factor("truth", 0.5, 1)
    assert rtf > 0 and 0.0 <= straddle <= 1.0 and error == 0.0  # the truth localizer is exact


def test_the_arena_profile_replays_a_runs_own_motion_bit_for_bit():
    from benchmarks.arena_profile import replayed_physics, split

    spent, commands = split("arena-star", 1.0)
    assert len(commands) == 1 + 10 * 6  # the build's standstill, then 6 drive updates a period
    assert 0 < spent["physics"] < spent["step"] < spent["run"]
    seconds, end = replayed_physics("arena-star", commands, 1.0)
    assert seconds > 0
    np.testing.assert_array_equal(end, spent["end"])


def test_the_batch_benchmark_measures_a_compiled_batch():
    from benchmarks.batch_engine import measure

    m = measure(2)
    assert m["steps"] == 2 * 3 * 1200 and m["decide"] > 0 and m["advance"] > 0
    assert m["engines"] == ["compiled"] and m["lockstep"] > 0


def test_the_page_writer_rewrites_its_own_section_and_nothing_else(tmp_path, monkeypatch):
    import benchmarks.write_page as page_writer

    page = tmp_path / "performance.md"
    page.write_text("# Performance\n\nintro\n\n## History\n\nold figures\n")
    monkeypatch.setattr(page_writer, "PAGE", page)
    page_writer.write(f"{page_writer.BEGIN}\nfirst run\n{page_writer.END}")
    first = page.read_text()
    assert first.index("first run") < first.index("## History") and "old figures" in first
    page_writer.write(f"{page_writer.BEGIN}\nsecond run\n{page_writer.END}")
    second = page.read_text()
    assert "second run" in second and "first run" not in second
    assert second.count(page_writer.BEGIN) == 1 and second.endswith("old figures\n")


def test_the_page_section_gives_each_benchmark_its_command_and_output():
    from benchmarks.write_page import BEGIN, END, ROOT, section

    text = section([(ROOT / "benchmarks" / "startup.py", "42 ms", 1.5, (0.5, 0.4, 0.3))])
    assert text.startswith(BEGIN) and text.endswith(END)
    assert "`.venv/bin/python benchmarks/startup.py`: 2 s, load average 0.5" in text
    assert "```\n42 ms\n```" in text


def test_the_envs_benchmark_profiles_a_vector_step():
    from benchmarks.envs_step import profile
    from testbed.envs.vector import TeamVectorEnv

    shares = profile(TeamVectorEnv(2, "star", ["duration=1"], end_on=()), 3)
    assert 0 < shares["the compiled advance"] < 1 and 0 < shares["scores (rows.score)"] < 1
    assert shares["  of which the truth's distances"] <= shares["scores (rows.score)"]


def test_the_envs_benchmark_times_the_resets_of_both_envs_and_of_worlds():
    from benchmarks.envs_step import resets
    from testbed.envs.vector import TeamVectorEnv

    env = TeamVectorEnv(2, "star", ["duration=1"], end_on=())
    seconds = resets(env, 2)
    env.close()
    assert list(seconds) == ["team env", "world built whole", "world on the seed-free one",
                             "vector env"]
    assert all(s > 0 for s in seconds.values())


def test_the_footage_benchmark_times_every_stage_and_puts_the_code_back(tmp_path):
    from benchmarks.localize_footage import STAGES, stages
    from testbed.cameras.calibrate import calibrate_setup
    from testbed.cameras.layout import camera_setup
    from testbed.run.rundir import execute
    from testbed.settings.scenario import load_scenario

    scn = load_scenario("arena-star-planar", ["duration=1.0"])
    calibration, _ = calibrate_setup(camera_setup(scn.cameras), 10, seed=0)
    (tmp_path / "calibration.json").write_text(json.dumps(calibration))
    execute(scn, tmp_path / "run", figures=False, footage=True)
    before = {name: getattr(owner, attr) for name, (owner, attr) in STAGES.items()}
    spent = stages(tmp_path / "run" / "footage.mkv", tmp_path / "calibration.json")
    assert set(before) <= set(spent) and spent["all"] > 0
    assert all(ms >= 0 for name, ms in spent.items() if name in before)
    assert {name: getattr(owner, attr) for name, (owner, attr) in STAGES.items()} == before
