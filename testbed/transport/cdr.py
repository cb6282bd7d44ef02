"""Plain CDR (XCDR1, little endian) for the bus's message types, compiled from their fields
(docs/hardware.md "Topics and types").

cyclonedds's Python binding encodes a sample field by field through its generic machinery,
35 to 56 us to write or read a team input or a command, several times a period on each side of
the bus.
``fast_cdr`` gives a type an encoder and a decoder made once from its fields (primitives,
strings, sequences of primitives, nested structs: what ROS 2's flat messages use) that write
the very bytes cyclonedds writes (tested) in 3 to 8 us. A sample in any other encoding (big
endian, XCDR2), or one that does not parse, goes to cyclonedds's own machinery.
"""

from __future__ import annotations

import struct
import typing
from operator import attrgetter

from cyclonedds.idl import Endianness, IdlStruct

__all__ = ["fast_cdr"]

HEADER = b"\x00\x01\x00\x00"
"""The encapsulation header of plain CDR, little endian (CDR_LE)."""

_PRIMITIVES = {"int8": "b", "uint8": "B", "int16": "h", "uint16": "H", "int32": "i",
               "uint32": "I", "int64": "q", "uint64": "Q", "float32": "f", "float64": "d"}
"""cyclonedds's primitive annotations, as ``struct`` codes."""
_PRIM, _STR, _SEQ, _STRUCT = range(4)


def _code(hint) -> str | None:
    """The ``struct`` code of a primitive field's type hint, None for any other."""
    if hint is bool:
        return "?"
    name = typing.get_args(hint)[1] if typing.get_origin(hint) is typing.Annotated else None
    return _PRIMITIVES.get(name) if isinstance(name, str) else None


def _fields(cls: type) -> list[tuple]:
    """``cls``'s fields in order as (kind, name, struct code of a primitive or of a sequence's
    items, or the nested type); TypeError for a field of another kind (an array, a bounded
    sequence, a sequence of strings or structs)."""
    fields = []
    for name, hint in typing.get_type_hints(cls, include_extras=True).items():
        code = _code(hint)
        if code is not None:
            fields.append((_PRIM, name, code))
        elif hint is str:
            fields.append((_STR, name, "s"))
        elif isinstance(hint, type) and issubclass(hint, IdlStruct):
            fields.append((_STRUCT, name, hint))
        else:
            holder = typing.get_args(hint)[1] if typing.get_origin(hint) is typing.Annotated \
                else None
            sub = getattr(holder, "subtype", None)
            if sub is None or _code(sub) is None or getattr(holder, "max_length", 1) is not None:
                raise TypeError(f"{cls.__name__}.{name}: no plain-CDR codec for {hint!r}")
            fields.append((_SEQ, name, _code(sub)))
    return fields


def _flatten(cls: type, prefix: str = "") -> list[tuple]:
    """The leaves of ``cls`` in wire order: (kind, getter, struct code, size of an item)."""
    leaves = []
    for kind, name, arg in _fields(cls):
        if kind == _STRUCT:
            leaves += _flatten(arg, f"{prefix}{name}.")
        else:
            leaves.append((kind, attrgetter(prefix + name), arg, struct.calcsize(arg)))
    return leaves


def _layout(leaves: list[tuple], counts: tuple[int, ...]) -> struct.Struct:
    """The ``struct`` of a sample of ``leaves`` whose strings and sequences have ``counts``
    items (a string's count holds its NUL): XCDR1's alignment, each primitive on a multiple of
    its size (at most 8), counted from the end of the encapsulation header."""
    fmt, at, counted = ["<"], 0, iter(counts)

    def put(code: str, size: int, n: int = 1) -> None:
        nonlocal at
        pad = -at % size
        fmt.append(f"{pad}x{n}{code}" if pad else f"{n}{code}")
        at += pad + n * size

    for kind, _, code, size in leaves:
        if kind == _PRIM:
            put(code, size)
            continue
        count = next(counted)
        put("I", 4)
        if count:
            put(code, size, count)
    return struct.Struct("".join(fmt))


def _encoder(cls: type):
    leaves = _flatten(cls)
    layouts: dict[tuple[int, ...], struct.Struct] = {}

    def encode(sample) -> bytes:
        values, counts = [], []
        for kind, get, _, _ in leaves:
            value = get(sample)
            if kind == _PRIM:
                values.append(value)
            elif kind == _STR:
                value = value.encode() + b"\0"
                counts.append(len(value))
                values += (len(value), value)
            else:
                counts.append(len(value))
                values.append(len(value))
                values += value
        key = tuple(counts)
        layout = layouts.get(key) or layouts.setdefault(key, _layout(leaves, key))
        return HEADER + layout.pack(*values)

    return encode


def _counts(leaves: list[tuple], data) -> tuple[int, ...]:
    """The item counts of the strings and sequences of the sample ``data`` holds (as
    ``_layout`` takes them), read walking its layout."""
    counts, at = [], 0
    for kind, _, _, size in leaves:
        if kind == _PRIM:
            at += -at % size + size
            continue
        at += -at % 4
        count = _COUNT.unpack_from(data, at + 4)[0]
        counts.append(count)
        at += 4 + (-(at + 4) % size if count else 0) + count * size
    return tuple(counts)


_COUNT = struct.Struct("<I")


def _builder(cls: type):
    """A function that makes a ``cls`` from its leaves' values in wire order (the layout's
    unpacked tuple) from index ``i`` on; it gives the sample and the index after it."""
    fields = [(kind, _builder(arg) if kind == _STRUCT else None) for kind, _, arg in _fields(cls)]

    def build(flat: tuple, i: int) -> tuple[object, int]:
        values = []
        for kind, nested in fields:
            if kind == _PRIM:
                values.append(flat[i])
                i += 1
            elif kind == _STRUCT:
                value, i = nested(flat, i)
                values.append(value)
            elif kind == _STR:
                values.append(flat[i + 1][:-1].decode() if flat[i] else "")
                i += 2 if flat[i] else 1
            else:
                values.append(list(flat[i + 1:i + 1 + flat[i]]))
                i += 1 + flat[i]
        return cls(*values), i

    return build


def _decoder(cls: type):
    leaves, build = _flatten(cls), _builder(cls)
    layouts: dict[tuple[int, ...], struct.Struct] = {}

    def decode(data) -> object:
        key = _counts(leaves, data)
        layout = layouts.get(key) or layouts.setdefault(key, _layout(leaves, key))
        return build(layout.unpack_from(data, 4), 0)[0]

    return decode


def fast_cdr(cls: type) -> type:
    """``cls`` (an ``IdlStruct`` of fields ``_fields`` can encode) with ``serialize`` and
    ``deserialize`` of plain little-endian CDR compiled for it (module docstring); any other
    encoding asked for or received goes through cyclonedds's machinery."""
    encode, decode = _encoder(cls), _decoder(cls)
    generic_serialize, generic_deserialize = cls.serialize, cls.deserialize.__func__

    def serialize(self, buffer=None, endianness=None, use_version_2=None) -> bytes:
        if buffer is None and endianness in (None, Endianness.Little) and not use_version_2:
            return encode(self)
        return generic_serialize(self, buffer, endianness, use_version_2)

    def deserialize(klass, data, has_header: bool = True, use_version_2=None):
        if has_header and use_version_2 is None and bytes(data[:4]) == HEADER:
            try:
                return decode(data)
            except struct.error:  # short or malformed: cyclonedds says what is wrong with it
                pass
        return generic_deserialize(klass, data, has_header, use_version_2)

    cls.serialize, cls.deserialize = serialize, classmethod(deserialize)
    return cls
