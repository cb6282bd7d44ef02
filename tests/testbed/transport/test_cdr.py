"""The bus's compiled CDR writes and reads the very bytes cyclonedds's own machinery does, for
every message type on the wire, whatever the lengths of its strings and sequences
(testbed/transport/cdr.py)."""

import random
import struct
from dataclasses import dataclass

import pytest
from cyclonedds.idl import Endianness, IdlStruct
from cyclonedds.idl.types import array, float64

from testbed.transport.cdr import fast_cdr
from testbed.transport.messages import (
    Clock,
    Header,
    Point,
    PoseStamped,
    RobotCommand,
    TeamInput,
    Vector3,
    Vector3Stamped,
    pose_of,
    ros_time,
)


def _samples(seed: int = 7, trials: int = 120):
    """Every wire type with random contents: sequences of 0 to 9 items, frames of 0 to 9
    characters (each length lands on a different alignment)."""
    rng = random.Random(seed)

    def floats(n):
        return [rng.uniform(-1e3, 1e3) for _ in range(n)]

    for _ in range(trials):
        k, m = rng.randrange(10), rng.randrange(3)
        header = Header(ros_time(rng.uniform(0, 1e5)), "arena"[:rng.randrange(6)] + "x" *
                        rng.randrange(4))
        yield TeamInput(header, rng.randrange(2**32), rng.random(),
                        [rng.randrange(2**16) for _ in range(k)], *(floats(k) for _ in range(5)),
                        [rng.randrange(9) for _ in range(m)], rng.random() < 0.5)
        yield RobotCommand(header, rng.randrange(2**32), rng.randrange(2**16), rng.random(),
                           rng.random(), rng.randrange(-128, 128), rng.random() < 0.5, floats(k),
                           floats(k), [rng.randrange(-128, 128) for _ in range(k)],
                           [rng.random() < 0.5 for _ in range(k)], Point(*floats(3)))
        yield PoseStamped(header, pose_of(floats(3)))
        yield Vector3Stamped(header, Vector3(*floats(3)))
        yield Clock(ros_time(rng.uniform(0, 1e5)))


def test_the_bytes_are_cyclonedds_own_both_ways():
    for sample in _samples():
        kind = type(sample)
        generic = IdlStruct.serialize(sample)  # cyclonedds's machinery
        assert sample.serialize() == generic
        assert kind.deserialize(generic) == sample
        assert kind.__idl__.deserialize(sample.serialize()) == sample


def test_another_encoding_goes_through_cyclonedds():
    sample = next(s for s in _samples() if isinstance(s, TeamInput) and s.x)
    big = sample.serialize(endianness=Endianness.Big)
    assert big[:2] == b"\x00\x00" and big != sample.serialize()  # CDR_BE, cyclonedds wrote it
    assert TeamInput.deserialize(big) == sample


def test_a_short_sample_fails_as_in_cyclonedds():
    sample = next(s for s in _samples() if isinstance(s, TeamInput) and s.x)
    short = sample.serialize()[:-9]
    with pytest.raises(struct.error) as ours:
        TeamInput.deserialize(short)
    with pytest.raises(struct.error) as theirs:
        TeamInput.__idl__.deserialize(short)
    assert str(ours.value) == str(theirs.value)


def test_a_type_it_cannot_encode_is_refused_when_compiled():
    @dataclass
    class Fixed(IdlStruct, typename="lcs_testbed_msgs::msg::dds_::Fixed_"):
        values: array[float64, 3]

    with pytest.raises(TypeError, match="Fixed.values"):
        fast_cdr(Fixed)
