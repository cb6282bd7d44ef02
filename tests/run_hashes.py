"""The sha256 of every ``run.npz`` array of each shipped scenario at seed 0.

A run is repeatable bit for bit on one machine, but not across machines: numpy evaluates
float64 transcendental functions (sin, cos, arctan2, exp, ...) with different SIMD routines on
CPUs with AVX-512 (its SVML path) and without, a few ulps apart, and those ulps grow along a run.
The reference (``tests/run_hashes.json``) therefore holds one record per numeric platform
(``numeric_platform()``); a platform's record may be partial (only the arrays known there), and
``docs/changes.md`` says how each record was made.

``python -m tests.run_hashes [NAME ...]`` runs the scenarios and prints their hashes as JSON;
``python -m tests.run_hashes --update [NAME ...]`` writes them into this platform's record (a
change that moves a hash says so, with its reason, in ``docs/changes.md``).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

REFERENCE = Path(__file__).with_name("run_hashes.json")


def numeric_platform() -> str:
    """The name of this machine's float64 evaluation path: "avx512" where numpy dispatches its
    AVX-512 (SKX) routines, "no-avx512" where it does not."""
    from numpy._core._multiarray_umath import __cpu_features__

    return "avx512" if __cpu_features__.get("AVX512_SKX") else "no-avx512"


def array_hashes(npz: Path) -> dict[str, str]:
    """Array name -> sha256 of its bytes (C order)."""
    with np.load(npz) as data:
        return {key: hashlib.sha256(np.ascontiguousarray(data[key]).tobytes()).hexdigest()
                for key in sorted(data.files)}


def scenario_hashes(name: str) -> dict[str, str]:
    """Run shipped scenario ``name`` at seed 0 into a temporary directory; hash its arrays."""
    from testbed.run.rundir import execute
    from testbed.settings.scenario import load_scenario

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        execute(load_scenario(name, seed=0), out, figures=False)
        return array_hashes(out / "run.npz")


def recorded(platform: str | None = None) -> dict:
    """This platform's record: {"complete": bool, "scenarios": {name: {array: sha256}}}."""
    platforms = json.loads(REFERENCE.read_text())["platforms"]
    return platforms.get(platform or numeric_platform(), {"complete": False, "scenarios": {}})


def main(args: list[str]) -> None:
    from testbed.settings.scenario import shipped_scenarios

    update = "--update" in args
    names = [a for a in args if a != "--update"] or sorted(shipped_scenarios())
    hashes = {name: scenario_hashes(name) for name in names}
    if not update:
        print(json.dumps(hashes, indent=1, sort_keys=True))
        return
    reference = json.loads(REFERENCE.read_text())
    record = reference["platforms"].setdefault(numeric_platform(),
                                               {"complete": False, "scenarios": {}})
    record["scenarios"].update(hashes)
    record["complete"] = set(record["scenarios"]) >= set(shipped_scenarios())
    tmp = REFERENCE.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(reference, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, REFERENCE)


if __name__ == "__main__":
    main(sys.argv[1:])
