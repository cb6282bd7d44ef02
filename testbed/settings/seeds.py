"""The one way every command and spec names a set of seeds (docs/design.md "Seeds").

``N`` is seeds 0 ... N-1, ``A:B`` is seeds A ... B-1 (B excluded), and ``0,3,7`` (or a TOML list
``[0, 3, 7]`` in a spec file) is those seeds, in that order. Seeds are integers >= 0, each at most
once, and at most ``MAX_SEEDS`` of them (each seed is a run).
"""

from __future__ import annotations

import re
from typing import Any

from testbed.errors import UsageError

__all__ = ["parse_seeds", "MAX_SEEDS", "SEEDS_HELP"]

SEEDS_HELP = "N (seeds 0..N-1), A:B (A..B-1) or a list 0,3,7"
MAX_SEEDS = 10_000
"""The most seeds one set may name: a run each (the shipped sweeps and studies take at most 8)."""
_RANGE = re.compile(r"^\s*(\d+)\s*:\s*(\d+)\s*$")
_COUNT = re.compile(r"^\s*(\d+)\s*$")


def parse_seeds(value: Any, where: str = "--seeds") -> tuple[int, ...]:
    """The seeds that ``value`` names (module docstring); UsageError naming ``where`` if none."""
    seeds = _seeds(value)
    if seeds is not None and len(seeds) > MAX_SEEDS:
        raise UsageError(f"{where} {value!r}: {len(seeds)} seeds, more than the {MAX_SEEDS} "
                         "one set may name")
    if seeds is None or not seeds or len(set(seeds)) != len(seeds):
        raise UsageError(f"{where} {value!r}: expected {SEEDS_HELP}, at least one seed, each "
                         "seed once")
    return tuple(seeds)


def _seeds(value: Any) -> range | tuple[int, ...] | None:
    """The seeds ``value`` names (a range for N and A:B, so that a huge count is never built),
    or None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return range(value) if value >= 1 else None
    if isinstance(value, list | tuple):
        ok = all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value)
        return tuple(value) if ok else None
    if not isinstance(value, str):
        return None
    if match := _COUNT.match(value):
        return _seeds(int(match.group(1)))
    if match := _RANGE.match(value):
        start, stop = int(match.group(1)), int(match.group(2))
        return range(start, stop) if stop > start else None
    parts = value.split(",")
    if all(_COUNT.match(p) for p in parts):
        return tuple(int(p) for p in parts)
    return None
