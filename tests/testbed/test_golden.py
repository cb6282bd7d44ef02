"""Golden results (``tests/golden.py``, docs/changes.md "Golden results"): every shipped scenario
at seed 0 meets its record within the stated tolerances on this machine's numeric path, and on
the other where this machine has both; a run repeats bit for bit in one process and in another.

``pytest -m golden`` runs these alone; with ``NPY_DISABLE_CPU_FEATURES`` set to
``tests.golden.NO_AVX512`` they run on the path without AVX-512.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from testbed.settings.scenario import shipped_scenarios
from tests.golden import OTHER_PATH, differences, numeric_path, recorded, results

pytestmark = pytest.mark.golden
ROOT = Path(__file__).resolve().parents[2]
CROSS_PATH = ("star", "star-strong", "double-gyre", "arena-star")
"""Scenarios run on the other numeric path in a child process: the smooth star, the sensitive
strong star, the noisy gyre with its PIM truth, and the arena's contact physics."""


def test_every_shipped_scenario_has_a_record():
    assert sorted(recorded()["scenarios"]) == sorted(shipped_scenarios())


@pytest.mark.parametrize("name", sorted(shipped_scenarios()))
def test_shipped_scenario_meets_its_record(name):
    scored, _, xy = results(name)
    assert differences(name, scored, xy) == []


def _child(args: list[str], env: dict) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=ROOT, env={**os.environ, **env},
                          capture_output=True, text=True, timeout=900)


def test_the_other_numeric_path_meets_the_record():
    if numeric_path() == "no-avx512":
        pytest.skip("this machine's numpy dispatches no AVX-512, so it has one numeric path")
    done = _child(["-m", "tests.golden", *CROSS_PATH], OTHER_PATH)
    assert done.returncode == 0, done.stderr
    found = json.loads(done.stdout)
    assert {name: found[name]["numeric_path"] for name in CROSS_PATH} == dict.fromkeys(
        CROSS_PATH, "no-avx512")
    assert {name: found[name]["differences"] for name in CROSS_PATH} == dict.fromkeys(
        CROSS_PATH, [])


def _arrays(npz: Path) -> dict[str, np.ndarray]:
    with np.load(npz) as data:
        return {key: data[key] for key in data.files}


def _run_in_child(out: Path) -> dict[str, np.ndarray]:
    done = _child(["-m", "testbed", "run", "star", "--seed", "0", "--out", str(out),
                   "--quiet", "--no-report"], {})
    assert done.returncode == 0, done.stderr
    return _arrays(out / "run.npz")


def test_a_run_repeats_bit_for_bit_in_one_process_and_in_another(tmp_path):
    from testbed.run.rundir import execute
    from testbed.settings.scenario import load_scenario

    here = []
    for k in range(2):
        execute(load_scenario("star", seed=0), tmp_path / f"here{k}", figures=False)
        here.append(_arrays(tmp_path / f"here{k}" / "run.npz"))
    there = _run_in_child(tmp_path / "there")
    assert sorted(here[0]) == sorted(here[1]) == sorted(there)
    for key, value in here[0].items():
        assert np.array_equal(value, here[1][key], equal_nan=True), key
        assert np.array_equal(value, there[key], equal_nan=True), key
