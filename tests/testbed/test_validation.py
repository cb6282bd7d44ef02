"""The one validation mechanism (testbed.validation) on settings types of robots/ and testbed/."""

import math
from dataclasses import dataclass, field

import pytest

from robots.drive.diff_drive import DriveGains
from robots.drive.msrv1 import MSRV1
from testbed.arena.world import ArenaSpec
from testbed.errors import UsageError
from testbed.validation import Origins, build


@dataclass(frozen=True)
class Unit:
    position: tuple[float, float, float]
    name: str = "cam"


@dataclass(frozen=True)
class Example:
    d_min: float = field(default=0.3, metadata={"gt": 0})
    reach: float = field(default=math.inf, metadata={"gt": 0, "inf": True})
    count: int = field(default=3, metadata={"ge": 1})
    on: bool = False
    mode: str = "a"
    units: tuple[Unit, ...] = ()
    focal: tuple[float, float] | None = None


ORIGINS = Origins("file.toml", {"x.count": "--set x.count=2.0"})


def test_a_valid_table_becomes_the_dataclass_with_nested_settings_and_tuples():
    got = build(Example, {"d_min": 1, "units": [{"position": [1, 2, 3]}], "focal": [5, 6]}, "x",
                ORIGINS)
    assert got == Example(d_min=1.0, units=(Unit((1.0, 2.0, 3.0)),), focal=(5.0, 6.0))
    assert isinstance(got.d_min, float) and isinstance(got.units[0].position[0], float)
    assert build(Example, {}, "x", ORIGINS) == Example()


@pytest.mark.parametrize(("table", "message"), [
    ({"d_min": "0.3"}, "file.toml: key 'x.d_min' must be a valid number (got '0.3')"),
    ({"d_min": True}, "key 'x.d_min' must be a valid number (got True)"),
    ({"d_min": 0}, "key 'x.d_min' must be greater than 0 (got 0)"),
    ({"d_min": math.inf}, "key 'x.d_min' must be a finite number (got inf)"),
    ({"reach": math.nan}, "key 'x.reach' must be greater than 0 (got nan)"),
    ({"count": 2.0}, "--set x.count=2.0: key 'x.count' must be a valid integer (got 2.0)"),
    ({"on": 1}, "key 'x.on' must be a valid boolean (got 1)"),
    ({"d_mn": 1}, "key 'x.d_mn' is not a setting; allowed keys of [x]: d_min, reach, count, "
                  "on, mode, units, focal; did you mean 'x.d_min'?"),
    ({"units": [{"position": [1, 2]}]}, "key 'x.units[0].position' must be a list of 3 values"),
    ({"units": [{"positon": [1, 2, 3]}]}, "key 'x.units[0].positon' is not a setting"),
    ({"units": [{}]}, "key 'x.units[0].position' is required"),
    ({"focal": [1, 2, 3]}, "key 'x.focal' must be a list of 2 values (got [1, 2, 3])"),
])
def test_every_bad_value_is_one_line_naming_origin_key_and_what_is_allowed(table, message):
    with pytest.raises(UsageError) as err:
        build(Example, table, "x", ORIGINS)
    assert message in str(err.value) and "\n" not in str(err.value), str(err.value)


def test_infinity_is_allowed_only_where_a_field_says_so():
    assert build(Example, {"reach": math.inf}, "x", ORIGINS).reach == math.inf


def test_the_robot_and_arena_settings_declare_their_constraints():
    origins = Origins("robot.toml")
    with pytest.raises(UsageError, match="key 'robot.track' must be greater than 0"):
        build(MSRV1, {"track": -0.1}, "robot", origins)
    with pytest.raises(UsageError, match="key 'robot.skid_offset' must keep the skids under"):
        build(MSRV1, {"skid_offset": 0.06}, "robot", origins)
    with pytest.raises(UsageError, match="key 'robot.skid_friction' must be greater than or"):
        build(MSRV1, {"skid_friction": -1.0}, "robot", origins)
    with pytest.raises(UsageError, match="key 'drive.projection_distance' must be greater"):
        build(DriveGains, {"projection_distance": 0.0}, "drive", origins)
    with pytest.raises(UsageError, match="key 'drive.turn_feedforward' must be a valid boolean"):
        build(DriveGains, {"turn_feedforward": "yes"}, "drive", origins)
    with pytest.raises(UsageError, match="key 'arena.width' must be greater than 0"):
        build(ArenaSpec, {"width": 0.0}, "arena", origins)
    assert build(MSRV1, {}, "robot", origins) == MSRV1()
