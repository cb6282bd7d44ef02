"""Scenario files are validated whole, at load: every table by its component's settings type, every
error one line naming where the value came from, the key, what is allowed and the closest key."""

import json
import tomllib

import jsonschema
import pytest

from testbed.cli import main
from testbed.errors import UsageError
from testbed.settings.scenario import (
    load_scenario,
    parse_scenario,
    parse_value,
    resolved_table,
    shipped_scenarios,
)
from testbed.settings.schema import scenario_schema
from testbed.sim.settings import KinematicSettings

REQUIRED = {"saddle", "sine", "star", "star-strong", "double-gyre-static", "double-gyre",
            "saddle-unstable"}


def _write(tmp_path, text, name="bad.toml"):
    path = tmp_path / name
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


def test_overrides_and_seed_replace_fields():
    scn = load_scenario("star", ["flow.a=0.1", "strategy.d_min=0.25", "duration=5"], seed=7)
    assert scn.flow.params.a == 0.1
    assert scn.strategy.team.d_min == 0.25
    assert scn.duration == 5.0 and scn.seed == 7
    assert isinstance(scn.duration, float) and isinstance(scn.flow.params.lobes, int)


@pytest.mark.parametrize(("setting", "message"), [
    ("strategy.dmin=0.3", "--set strategy.dmin=0.3: key 'strategy.dmin' is not a setting of "
                          "tracker 'paper'; allowed keys of [strategy]: name, robots, d_min, "),
    ("flow.lobez=3", "--set flow.lobez=3: key 'flow.lobez' is not a setting of flow 'star'; "
                     "allowed keys of [flow]: slug, transform, a, b, radius, amplitude, lobes, "
                     "cx, cy; did you mean 'flow.lobes'?"),
    ("arena.bogus=1", "--set arena.bogus=1: key 'arena.bogus': [arena] is read only by backend "
                      "'pybullet'; backend is 'kinematic'"),
    ("cameras.bogus=1", "--set cameras.bogus=1: key 'cameras.bogus': [cameras] is read only by "
                        "the camera localizer modes"),
    ("bogus=1", "--set bogus=1: key 'bogus' is not a setting; allowed keys at the top level: "),
    ("strategy.d_min=-1", "--set strategy.d_min=-1: key 'strategy.d_min' must be greater than 0"),
    ("strategy.d_max=0.2", "--set strategy.d_max=0.2: key 'strategy.d_max' must be greater than "
                           "d_min"),
    ('strategy.switching="sometimes"', "key 'strategy.switching' must be one of 'hysteresis' "
                                       "or 'memoryless' (got 'sometimes')"),
    ('strategy.name="nope"', "key 'strategy.name' must be one of 'paper', "),
    ("strategy.robots=4", "key 'strategy.robots' must be odd"),
    ("strategy.noise_memory=3", "key 'strategy.noise_memory' is not a setting of tracker "
                                "'paper' (it is read by tracker 'drifter', 'hybrid', "
                                "'psi-kalman', 'combined'); "),
    ('localizer.mode="truth"', None),
])
def test_a_bad_set_is_refused_at_load_naming_the_argument(setting, message):
    if message is None:
        load_scenario("star", [setting])
        return
    with pytest.raises(UsageError) as err:
        load_scenario("star", [setting])
    text = str(err.value)
    assert "\n" not in text
    assert text.startswith(f"--set {setting}: ") and message in text, text


def test_a_typo_in_the_file_names_the_file(tmp_path):
    path = _write(tmp_path, BASE + "[noise]\nenviromental = 0.1\n")
    with pytest.raises(UsageError, match=f"^{path}: key 'noise.enviromental' is not a setting;"
                                         ".*did you mean 'noise.environmental'"):
        load_scenario(path)


def test_kinematic_settings_under_pybullet_are_an_error_where_written(tmp_path):
    path = _write(tmp_path, BASE.replace('duration', 'backend = "pybullet"\nduration')
                  + "[kinematic]\nrk4_step = 0.01\n")
    with pytest.raises(UsageError, match=f"^{path}: key 'kinematic.rk4_step': \\[kinematic\\] "
                                         "is read only by backend 'kinematic'"):
        load_scenario(path)


def test_switching_a_component_by_override_drops_the_files_keys_and_records_them():
    scn = load_scenario("arena-star-planar", ['localizer.mode="truth"', 'backend="kinematic"',
                                              'strategy.name="drifter"'])
    assert scn.cameras is None and isinstance(scn.backend_settings, KinematicSettings)
    assert "strategy.lookahead" in scn.dropped and "cameras.rate" in scn.dropped or \
        any(k.startswith("cameras.") for k in scn.dropped)
    table = resolved_table(scn, {})
    assert "cameras" not in table and "arena" not in table
    assert "lookahead" not in table["strategy"] and table["dropped"] == scn.dropped
    again = parse_scenario(tomllib.loads(_toml(table)), "replay")
    assert again == scn.__class__(**{**vars(scn), "source": "replay"})
    with pytest.raises(UsageError, match="--set strategy.lookahead=0.2: key 'strategy.lookahead'"
                                         " is not a setting of tracker 'drifter'"):
        load_scenario("star", ['strategy.name="drifter"', "strategy.lookahead=0.2"])


def _toml(table):
    import tomli_w

    return tomli_w.dumps(table)


@pytest.mark.parametrize("name", sorted(shipped_scenarios()))
def test_every_shipped_scenario_loads_and_replays_through_its_resolved_table(name):
    scn = load_scenario(name)
    assert scn.name == name and scn.duration > 0
    table = resolved_table(scn, {"lcs-testbed": "x"})
    again = parse_scenario(tomllib.loads(_toml(table)), "replay")
    assert again == scn.__class__(**{**vars(scn), "source": "replay"})


def test_the_schema_validates_every_shipped_scenario_and_refuses_a_typo():
    schema = scenario_schema()
    json.dumps(schema)  # valid JSON: no inf or nan
    validator = jsonschema.Draft202012Validator(schema)
    for name, path in shipped_scenarios().items():
        data = tomllib.loads(path.read_text())
        errors = list(validator.iter_errors(data))
        assert not errors, (name, errors[0].message if errors else "")
        resolved = json.loads(json.dumps(resolved_table(load_scenario(name), {}),
                                         default=str).replace("Infinity", "1e308"))
        assert not list(validator.iter_errors(resolved)), name
    data = tomllib.loads(shipped_scenarios()["star"].read_text())
    data["strategy"]["dmin"] = 0.3
    assert list(validator.iter_errors(data))
    data = tomllib.loads(shipped_scenarios()["star"].read_text())
    data["flow"]["lobes"] = 2.5
    assert list(validator.iter_errors(data))


def test_check_exits_2_at_load_and_0_for_a_good_scenario(capsys):
    for setting in ("strategy.dmin=0.3", "flow.lobez=3", "arena.bogus=1", "cameras.bogus=1"):
        assert main(["check", "star", "--set", setting]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"--set {setting}" in err
    assert main(["check", "star"]) == 0
    printed = tomllib.loads(capsys.readouterr().out)
    assert printed["strategy"]["name"] == "paper" and printed["flow"]["lobes"] == 5
    assert main(["check", "--schema"]) == 0
    assert json.loads(capsys.readouterr().out)["title"] == "lcs-testbed scenario"
    assert main(["check", "--schema", "sweep"]) == 0
    assert json.loads(capsys.readouterr().out)["title"] == "lcs-testbed sweep spec"


def test_bad_values_in_a_file_name_the_file_key_and_allowed_values(tmp_path):
    cases = [
        ('backend = "gazebo"\n', "key 'backend' must be one of 'kinematic', 'pybullet' "
                                 "(got 'gazebo')"),
        ("control_period = -1.0\n", "key 'control_period' must be greater than 0"),
        ('seed = "one"\n', "key 'seed' must be a valid integer (got 'one')"),
    ]
    for extra, message in cases:
        path = _write(tmp_path, extra + BASE)
        with pytest.raises(UsageError) as err:
            load_scenario(path)
        assert str(err.value).startswith(path) and message in str(err.value)
    path = _write(tmp_path, BASE + '[truth]\nmanifold = "sideways"\n')
    with pytest.raises(UsageError, match="must be one of 'stable' or 'unstable' \\(got 'sideways'"):
        load_scenario(path)
    path = _write(tmp_path, BASE + '[truth]\nkind = "pim"\n')
    with pytest.raises(UsageError, match="key 'truth.region' is required"):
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


def test_the_shipped_scenarios_include_the_papers_cases():
    assert REQUIRED <= set(shipped_scenarios())
