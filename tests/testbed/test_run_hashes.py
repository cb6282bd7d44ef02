"""Every shipped scenario at seed 0 reproduces the recorded run, array by array.

The reference (``tests/run_hashes.json``) holds one record per numeric platform
(``tests.run_hashes.numeric_platform``); ``docs/changes.md`` lists each array whose hash a
change moved and why. A platform with no record of a scenario cannot check it and says so; the
repeatability of a run within one process is checked on every platform.
"""

import pytest

from testbed.settings.scenario import shipped_scenarios
from tests.run_hashes import numeric_platform, recorded, scenario_hashes

RECORD = recorded()


@pytest.mark.parametrize("name", sorted(shipped_scenarios()))
def test_shipped_scenario_reproduces_recorded_arrays(name):
    expected = RECORD["scenarios"].get(name)
    if expected is None:
        pytest.skip(f"no hashes of {name!r} are recorded for the {numeric_platform()!r} "
                    "platform (python -m tests.run_hashes --update records them)")
    hashes = scenario_hashes(name)
    if RECORD["complete"]:
        assert sorted(hashes) == sorted(expected)
    assert {key: hashes.get(key) for key in expected} == expected


def test_a_run_repeats_bit_for_bit_in_one_process():
    assert scenario_hashes("star") == scenario_hashes("star")
