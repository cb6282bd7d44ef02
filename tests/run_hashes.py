"""The sha256 of every ``run.npz`` array of each shipped scenario at seed 0.

``python -m tests.run_hashes [NAME ...]`` runs the scenarios and prints the
JSON that ``tests/run_hashes.json`` holds; ``tests/test_run_hashes.py`` checks
that the code still produces it. A change that moves a hash says so, with its
reason, in ``docs/changes.md``.
"""

from __future__ import annotations

import hashlib
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

REFERENCE = Path(__file__).with_name("run_hashes.json")


def array_hashes(npz: Path) -> dict[str, str]:
    """Array name -> sha256 of its bytes (C order) and dtype/shape-free content."""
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


def main(names: list[str]) -> None:
    from testbed.settings.scenario import shipped_scenarios

    names = names or sorted(shipped_scenarios())
    print(json.dumps({name: scenario_hashes(name) for name in names}, indent=1, sort_keys=True))


if __name__ == "__main__":
    main(sys.argv[1:])
