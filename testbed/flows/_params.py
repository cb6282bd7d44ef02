"""Validation of the frozen parameter dataclasses of the flows."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import fields
from typing import Any

from testbed.flows.base import FlowError

Rule = tuple[Callable[[Any], bool], str]
"""A check on one parameter's value and the constraint it stands for, e.g. ``"> 0"``."""


def _coerce(owner: str, name: str, value: Any, kind: str) -> Any:
    """Turn ``value`` into the field's type; strings are accepted (CLI, TOML overrides)."""
    if kind == "str":
        if not isinstance(value, str | os.PathLike):
            raise FlowError(f"{owner}: parameter '{name}' must be a string, got {value!r}")
        return os.fspath(value)
    if isinstance(value, bool):
        raise FlowError(f"{owner}: parameter '{name}' must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise FlowError(f"{owner}: parameter '{name}' must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise FlowError(f"{owner}: parameter '{name}' must be finite, got {value!r}")
    if kind == "int":
        if number != int(number):
            raise FlowError(f"{owner}: parameter '{name}' must be an integer, got {value!r}")
        return int(number)
    return number


def validate(params: Any, owner: str, rules: Mapping[str, Rule] | None = None) -> None:
    """Coerce every field of a frozen dataclass to its annotated type, then apply ``rules``.

    Raises FlowError naming the owner (the flow's slug), the parameter and the
    constraint it breaks.
    """
    for f in fields(params):
        value = _coerce(owner, f.name, getattr(params, f.name), str(f.type))
        object.__setattr__(params, f.name, value)
    for name, (ok, constraint) in (rules or {}).items():
        value = getattr(params, name)
        if not ok(value):
            raise FlowError(f"{owner}: parameter '{name}' must be {constraint}, got {value!r}")


POSITIVE: Rule = (lambda v: v > 0, "> 0")
NONNEGATIVE: Rule = (lambda v: v >= 0, ">= 0")
