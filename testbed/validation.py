"""One validation mechanism for every settings type of the project (docs/design.md "Settings").

Settings are plain frozen dataclasses, in ``robots/`` as in ``testbed/``, that declare what they
accept instead of checking it by hand:

- the annotation of each field: ``float``, ``int``, ``bool``, ``str``, ``typing.Literal[...]``
  for a choice, ``tuple[...]`` of those, another settings dataclass, or ``X | None``;
- bounds in the field's metadata: ``gt``, ``ge``, ``lt``, ``le``; floats are finite unless the
  metadata says ``"inf": True`` (never NaN); a string that becomes part of a path (a scenario's
  or sweep's ``name``) says ``"file_name": True``: no separator, not empty, not ``.`` or ``..``;
- relations between fields in an optional method ``violations() -> list[(field, message)]``.

This module turns such a dataclass into a pydantic model (strict: no "1" for 1, no 1.0 for an
integer, no true for a number; an integer is accepted for a float), validates a table with it and
reports the first error on one line that names where the value came from (the file, or the
``--set`` argument), the user-facing dotted key, what is allowed and, for an unknown key, the
allowed keys and the closest one. The same models give the JSON Schema of scenario files.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import types
import typing
from collections.abc import Iterable, Mapping
from typing import Annotated, Any, Literal

import pydantic
from pydantic import AfterValidator, ConfigDict, Field, Strict

from testbed.errors import UsageError

__all__ = ["Origins", "settings_model", "fields_of", "build", "check_relations",
           "unknown_key_error", "did_you_mean", "describe_error"]

_CONFIG = ConfigDict(extra="forbid", arbitrary_types_allowed=False)
_BOUNDS = ("gt", "ge", "lt", "le")


class Origins:
    """Where each value of a scenario came from: its file, or the ``--set`` argument that set it.

    ``source`` names the file; ``set_by`` maps a dotted key to the override that wrote it. A key
    under an overridden table (``--set cameras.units=[...]``) is that override's.
    """

    def __init__(self, source: str, set_by: Mapping[str, str] | None = None) -> None:
        self.source = source
        self.set_by = dict(set_by or {})

    def of(self, key: str) -> str:
        """The origin of ``key``, a dotted key that may index into a list
        (``start.points[0][1]`` is ``start.points``'s)."""
        parts = [part.partition("[")[0] for part in key.split(".")]
        for n in range(len(parts), 0, -1):
            found = self.set_by.get(".".join(parts[:n]))
            if found is not None:
                return found
        return self.source

    def overridden(self, key: str) -> bool:
        return self.of(key) != self.source


def _not_nan(value: float) -> float:
    if math.isnan(value):
        raise ValueError("must be a number, not NaN")
    return value


def _file_name(value: str) -> str:
    if not value.strip() or value in (".", "..") or any(c in value for c in "/\\\0"):
        raise ValueError("a plain name: not empty, no '/', '\\' or NUL, not '.' or '..'")
    return value


def _annotation(tp: Any, meta: Mapping[str, Any]) -> Any:
    """The pydantic annotation of a settings field of type ``tp`` with metadata ``meta``."""
    origin = typing.get_origin(tp)
    bounds = {k: meta[k] for k in _BOUNDS if k in meta}
    if tp is float:
        if meta.get("inf"):
            return Annotated[float, Strict(), Field(**bounds), AfterValidator(_not_nan)]
        return Annotated[float, Strict(), Field(allow_inf_nan=False, **bounds)]
    if tp is int:
        return Annotated[int, Strict(), Field(**bounds)]
    if tp is bool:
        return Annotated[bool, Strict()]
    if tp is str:
        if meta.get("file_name"):
            return Annotated[str, Strict(), AfterValidator(_file_name)]
        return Annotated[str, Strict()]
    if origin is Literal or tp is Any:
        return tp
    if origin is dict:
        key, value = typing.get_args(tp)
        return dict[_annotation(key, {}), _annotation(value, meta)]
    if origin is tuple:
        args = typing.get_args(tp)
        inner = {k: v for k, v in meta.items() if k in _BOUNDS or k == "inf"}
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple[_annotation(args[0], inner), ...]
        return tuple[tuple(_annotation(a, inner) for a in args)]
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return _annotation(args[0], meta) | None
    if dataclasses.is_dataclass(tp):
        return settings_model(tp)
    raise TypeError(f"settings field type {tp!r} is not supported")


@functools.cache
def settings_model(cls: type, overrides: tuple[tuple[str, Any], ...] = ()) -> type:
    """The pydantic model of settings dataclass ``cls`` (cached); ``overrides`` replace defaults."""
    hints = typing.get_type_hints(cls)
    defaults = dict(overrides)
    fields = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        annotation = _annotation(hints[f.name], f.metadata)
        if f.name in defaults:
            default = defaults[f.name]
        elif f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = ...
        description = f.metadata.get("doc")
        fields[f.name] = (annotation, Field(default, description=description))
    return pydantic.create_model(cls.__name__, __config__=_CONFIG, __doc__=cls.__doc__,
                                 **fields)


def fields_of(cls: type) -> list[str]:
    """The names of the settings fields of ``cls``, in declaration order."""
    return [f.name for f in dataclasses.fields(cls) if f.init]


def _instance(cls: type, values: Mapping[str, Any]) -> Any:
    """``cls`` built from validated ``values``, nested settings built as their dataclasses."""
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in values.items():
        kwargs[name] = _convert(hints[name], value)
    return cls(**kwargs)


def _convert(tp: Any, value: Any) -> Any:
    if isinstance(value, pydantic.BaseModel):
        nested = next(a for a in _flatten_unions(tp) if dataclasses.is_dataclass(a))
        return _instance(nested, dict(value))
    if isinstance(value, dict) and typing.get_origin(tp) is dict:
        inner = typing.get_args(tp)[1]
        return {k: _convert(inner, v) for k, v in value.items()}
    if isinstance(value, tuple) and typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v) for v in value)
        return tuple(_convert(a, v) for a, v in zip(args, value, strict=True))
    if tp is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def did_you_mean(key: str, allowed: Iterable[str]) -> str:
    """``; did you mean 'x'?`` for the allowed name closest to ``key``, else ``""``."""
    close = difflib.get_close_matches(key, list(allowed), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def unknown_key_error(where: str, key: str, allowed: Iterable[str], origins: Origins,
                      context: str = "") -> UsageError:
    """The one-line error of a key that nothing in table ``where`` reads."""
    allowed = list(allowed)
    full = f"{where}.{key}" if where else key
    table = f" of [{where}]" if where else ""
    known = ", ".join(allowed) if allowed else "none"
    hint = did_you_mean(key, allowed)
    hint = hint.replace("'", f"'{where}.", 1) if hint and where else hint
    return UsageError(f"{origins.of(full)}: key '{full}' is not a setting{context}; allowed keys"
                      f"{table}: {known}{hint}")


def describe_error(error: Mapping[str, Any]) -> str:
    """One pydantic error as plain words, with the offending value."""
    kind, message = error["type"], error["msg"]
    if kind == "missing":
        return "is required"
    if kind == "literal_error":
        expected = message.removeprefix("Input should be ")
        return f"must be one of {expected} (got {error['input']!r})"
    message = message.removeprefix("Input should be ").removeprefix("Value error, ")
    if kind == "finite_number":
        message = "a finite number"
    message = message.replace("a valid tuple", "a list")
    return f"must be {message} (got {error['input']!r})"


def build(cls: type, table: Any, where: str, origins: Origins, *, context: str = "",
          defaults: Mapping[str, Any] | None = None) -> Any:
    """Validate ``table`` (the scenario table at dotted ``where``) into an instance of ``cls``.

    Raises UsageError on the first problem, on one line (module docstring). ``defaults``
    replace some of ``cls``'s defaults; ``context`` (" of tracker 'paper'") explains whose
    settings the table holds.
    """
    if not isinstance(table, Mapping):
        raise UsageError(f"{origins.of(where)}: key '{where}' must be a table (got {table!r})")
    model = settings_model(cls, tuple(sorted((defaults or {}).items())))
    try:
        validated = model(**table)
    except pydantic.ValidationError as err:
        errors = err.errors()
        # an unknown key first: a typo ("positon") also makes its key look missing
        first = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
        loc = first["loc"]
        if first["type"] == "extra_forbidden":
            inner = _model_at(model, loc[:-1])
            raise unknown_key_error(_dotted(where, loc[:-1]), str(loc[-1]), inner.model_fields,
                                    origins, context) from None
        short = first["type"] == "missing" and loc and isinstance(loc[-1], int)
        if short or first["type"] == "too_long":
            loc = loc[:-1] if short else loc
            key = _dotted(where, loc)
            raise UsageError(f"{origins.of(key)}: key '{key}' must be a list of "
                             f"{_length(model, loc)} values (got "
                             f"{_value_at(table, loc)!r})") from None
        key = _dotted(where, loc)
        raise UsageError(f"{origins.of(key)}: key '{key}' {describe_error(first)}") from None
    instance = _instance(cls, dict(validated))
    check_relations(instance, where, origins)
    return instance


def _dotted(where: str, loc: tuple) -> str:
    """``where`` and a pydantic location as the user writes it: ``cameras.units[0].fov``."""
    text = where
    for part in loc:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def _value_at(table: Any, loc: tuple) -> Any:
    for part in loc:
        table = table[part]
    return table


def _length(model: type, loc: tuple) -> int:
    """The fixed length of the tuple that a pydantic error location points at."""
    annotation: Any = model
    for part in loc:
        annotation = _tuple_or_model(annotation)
        if isinstance(part, str):
            annotation = annotation.model_fields[part].annotation
        else:
            args = typing.get_args(annotation)
            annotation = args[0] if args[-1] is Ellipsis else args[part]
    return len(typing.get_args(_tuple_or_model(annotation)))


def _tuple_or_model(tp: Any) -> Any:
    """The tuple or model type inside an optional or annotated type."""
    for candidate in _flatten_unions(tp):
        if typing.get_origin(candidate) is Annotated:
            candidate = typing.get_args(candidate)[0]
        if typing.get_origin(candidate) is tuple or (
                isinstance(candidate, type) and issubclass(candidate, pydantic.BaseModel)):
            return candidate
    return tp


def _flatten_unions(tp: Any) -> list[Any]:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return list(typing.get_args(tp))
    return [tp]


def _model_at(model: type, loc: tuple) -> type:
    """The (nested) model that a pydantic error location points into."""
    for part in loc:
        if isinstance(part, int):
            continue
        annotation = model.model_fields[part].annotation
        model = next(a for a in _flatten(annotation) if isinstance(a, type)
                     and issubclass(a, pydantic.BaseModel))
    return model


def _flatten(tp: Any) -> list[Any]:
    args = typing.get_args(tp)
    return [tp] if not args else [x for a in args for x in _flatten(a)]


def check_relations(instance: Any, where: str, origins: Origins) -> None:
    """Raise the first of ``violations()`` (relations between fields) of ``instance`` or of any
    settings nested in it as a UsageError naming the key."""
    violations = getattr(instance, "violations", None)
    for name, message in (violations() if violations else []):
        key = f"{where}.{name}" if where else name
        raise UsageError(f"{origins.of(key)}: key '{key}' {message} "
                         f"(got {getattr(instance, name)!r})")
    for f in dataclasses.fields(instance):
        for inner, value in _nested(f"{where}.{f.name}" if where else f.name,
                                    getattr(instance, f.name)):
            check_relations(value, inner, origins)


def _nested(where: str, value: Any) -> Iterable[tuple[str, Any]]:
    """The settings dataclasses inside a field's value, with their dotted keys."""
    if dataclasses.is_dataclass(value):
        yield where, value
    elif isinstance(value, tuple):
        for k, item in enumerate(value):
            yield from _nested(f"{where}[{k}]", item)
    elif isinstance(value, dict):
        for k, item in value.items():
            yield from _nested(f"{where}.{k}", item)
