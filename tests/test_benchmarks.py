"""The benchmark scripts keep up with the code they measure (their figures are theirs to print,
never a test's): every script imports, and the functions that drive the testbed's own API run
on a short case and give sane results, so that ``make bench`` does not stop half-way on a
renamed or changed interface."""

from __future__ import annotations

import importlib
from pathlib import Path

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


def test_the_batch_benchmark_measures_a_lockstep_batch():
    from benchmarks.batch_engine import measure

    m = measure(2)
    assert m["steps"] == 2 * 3 * 1200 and m["decide"] > 0 and m["advance"] > 0
