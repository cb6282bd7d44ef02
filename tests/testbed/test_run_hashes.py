"""Every shipped scenario at seed 0 reproduces the recorded run, array by array.

The reference (``tests/run_hashes.json``) was recorded before the redesign of
this round; ``docs/changes.md`` lists each array whose hash a change moved and
why, and the reference is regenerated with ``python -m tests.run_hashes``.
"""

import json

import pytest

from tests.run_hashes import REFERENCE, scenario_hashes

RECORDED = json.loads(REFERENCE.read_text())


@pytest.mark.parametrize("name", sorted(RECORDED))
def test_shipped_scenario_reproduces_recorded_arrays(name):
    assert scenario_hashes(name) == RECORDED[name]
