"""Scenario files: every shipped one loads; every bad one names file, key and what is allowed."""

import pytest

from testbed.errors import UsageError
from testbed.settings.scenario import load_scenario, parse_value, shipped_scenarios

REQUIRED = {"saddle", "sine", "star", "star-strong", "double-gyre-static", "double-gyre",
            "saddle-unstable"}


def test_the_required_scenarios_are_shipped_and_valid():
    names = set(shipped_scenarios())
    assert REQUIRED <= names
    for name in names:
        scn = load_scenario(name)
        assert scn.name == name
        assert scn.duration > 0


def test_overrides_and_seed_replace_fields():
    scn = load_scenario("star", ["flow.a=0.1", "strategy.d_min=0.25", "duration=5"], seed=7)
    assert scn.flow.params["a"] == 0.1
    assert scn.strategy_params["d_min"] == 0.25
    assert scn.duration == 5.0 and scn.seed == 7


def _write(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return str(path)


BASE = """
name = "x"
duration = 1.0
[flow]
slug = "saddle"
[start]
points = [[2.4, 4.0]]
"""


@pytest.mark.parametrize("extra, message", [
    ("backend = \"gazebo\"\n", "key 'backend': 'gazebo' is not one of 'kinematic', 'pybullet'"),
    ("colour = 3\n", "key 'colour': unknown key"),
    ("control_period = -1.0\n", "key 'control_period': must be > 0"),
    ("seed = \"one\"\n", "key 'seed': expected int"),
])
def test_bad_top_level_keys_name_the_file_and_key(tmp_path, extra, message):
    path = _write(tmp_path, extra + BASE)
    with pytest.raises(UsageError) as err:
        load_scenario(path)
    assert path in str(err.value) and message in str(err.value)


def test_bad_table_keys_name_the_table(tmp_path):
    path = _write(tmp_path, BASE + "[noise]\nenvironmental = -1.0\n")
    with pytest.raises(UsageError, match=r"key 'noise.environmental': must be >= 0"):
        load_scenario(path)
    path = _write(tmp_path, BASE + "[truth]\nmanifold = \"sideways\"\n")
    with pytest.raises(UsageError, match=r"'sideways' is not one of 'stable', 'unstable'"):
        load_scenario(path)


def test_unknown_scenario_lists_the_shipped_ones():
    with pytest.raises(UsageError, match="unknown scenario 'nope'.*star"):
        load_scenario("nope")


def test_invalid_toml_is_reported(tmp_path):
    with pytest.raises(UsageError, match="not valid TOML"):
        load_scenario(_write(tmp_path, "name = \n"))


def test_set_values_parse_as_toml():
    assert parse_value("0.5") == 0.5
    assert parse_value("[1, 2]") == [1, 2]
    assert parse_value("true") is True
    assert parse_value("cosine") == "cosine"
