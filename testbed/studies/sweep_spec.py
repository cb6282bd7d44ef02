"""Sweep specs: TOML files naming base scenarios, what varies on them, and the seeds.

See ``testbed.studies.sweep`` for the format. A spec becomes a tuple of ``SweepPoint``:
one per block, swept values and seed, each with a stable id (a hash of its
base scenario, fixed overrides, swept values and seed) that the results table
and ``--resume`` key on.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from testbed.errors import UsageError
from testbed.settings.scenario import shipped_scenarios

__all__ = ["SweepPoint", "SweepSpec", "shipped_sweeps", "load_spec", "toml_literal"]

DEFAULT_METRICS = ("straddle_fraction", "c_error_mean_dmin")
SPEC_KEYS = {"name", "description", "seeds", "metrics", "save_runs", "block",
             "scenario", "label", "set", "grid", "random"}
BLOCK_KEYS = {"scenario", "label", "set", "grid", "random"}


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep: ``overrides`` are the block's fixed ones then the swept values."""

    point_id: str
    block: str
    scenario: str
    overrides: tuple[str, ...]
    params: tuple[tuple[str, Any], ...]
    seed: int


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: its points in order, the names of the swept fields (the table's
    parameter columns), the metrics its figures plot, and whether runs keep their directory."""

    name: str
    description: str
    source: str
    parameters: tuple[str, ...]
    metrics: tuple[str, ...]
    points: tuple[SweepPoint, ...]
    save_runs: bool = False


def shipped_sweeps() -> dict[str, Path]:
    """Shipped sweep names -> their spec files."""
    folder = resources.files("testbed") / "sweeps"
    return {Path(p.name).stem: Path(str(p)) for p in folder.iterdir() if p.name.endswith(".toml")}


def toml_literal(value: Any) -> str:
    """``value`` as the TOML text of a ``--set`` override."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, list):
        return "[" + ", ".join(toml_literal(v) for v in value) + "]"
    return repr(value)


def _fail(source: str, key: str, message: str) -> UsageError:
    return UsageError(f"{source}: key '{key}': {message}")


def _random_values(block: dict, where: str, source: str) -> list[dict[str, Any]]:
    spec = block["random"]
    if not isinstance(spec, dict) or set(spec) - {"samples", "seed", "params"}:
        raise _fail(source, f"{where}random", "expected a table of samples, seed and params")
    samples, seed, params = spec.get("samples"), spec.get("seed", 0), spec.get("params", {})
    if not isinstance(samples, int) or samples < 1 or not isinstance(seed, int):
        raise _fail(source, f"{where}random.samples", "expected an integer >= 1 (seed an integer)")
    rng = np.random.default_rng(seed)
    draws: list[dict[str, Any]] = [{} for _ in range(samples)]
    for key, law in params.items():
        name = f"{where}random.params.{key}"
        if not isinstance(law, dict):
            raise _fail(source, name, "expected { low, high [, log, integer] } or { choices }")
        if "choices" in law:
            choices = law["choices"]
            values = [choices[i] for i in rng.integers(len(choices), size=samples)]
        else:
            low, high = law.get("low"), law.get("high")
            if not all(isinstance(v, int | float) for v in (low, high)) or not low < high:
                raise _fail(source, name, f"needs numbers low < high (got {law!r})")
            if law.get("log", False):
                if low <= 0:
                    raise _fail(source, name, "log needs low > 0")
                values = np.exp(rng.uniform(math.log(low), math.log(high), samples))
            else:
                values = rng.uniform(low, high, samples)
            values = ([int(round(v)) for v in values] if law.get("integer", False)
                      else [float(v) for v in values])
        for draw, value in zip(draws, values, strict=True):
            draw[key] = value
    return draws


def _block_values(block: dict, where: str, source: str) -> list[dict[str, Any]]:
    if "grid" in block and "random" in block:
        raise _fail(source, f"{where}grid", "a block has a grid or a random sample, not both")
    if "random" in block:
        return _random_values(block, where, source)
    grid = block.get("grid", {})
    if not isinstance(grid, dict) or not all(isinstance(v, list) and v for v in grid.values()):
        raise _fail(source, f"{where}grid", "expected a table of non-empty lists of values")
    keys = list(grid)
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*grid.values())]


def _point_id(scenario: str, fixed: list[str], params: dict, seed: int) -> str:
    text = json.dumps([scenario, fixed, sorted(params.items()), seed], default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _scenario_ref(name: str, spec_dir: Path) -> str:
    """A shipped scenario name as is; a file relative to the spec made absolute."""
    if name in shipped_scenarios() or Path(name).is_absolute():
        return name
    return str((spec_dir / name).resolve())


def load_spec(name_or_path: str) -> SweepSpec:
    """Read and validate a sweep spec (a shipped sweep name or a TOML file) into its points."""
    shipped = shipped_sweeps()
    path = shipped[name_or_path] if name_or_path in shipped else Path(name_or_path)
    if not path.is_file():
        raise UsageError(f"unknown sweep {name_or_path!r}: give a TOML file or one of "
                         f"{', '.join(sorted(shipped))}")
    source = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise UsageError(f"{source}: not valid TOML: {err}") from None
    unknown = sorted(set(data) - SPEC_KEYS)
    if unknown:
        raise _fail(source, unknown[0], f"unknown key; allowed: {', '.join(sorted(SPEC_KEYS))}")
    seeds = data.get("seeds", [0])
    if isinstance(seeds, int) and not isinstance(seeds, bool) and seeds >= 1:
        seeds = list(range(seeds))
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) for s in seeds):
        raise _fail(source, "seeds", "expected a count >= 1 or a list of integer seeds")
    metrics = data.get("metrics", list(DEFAULT_METRICS))
    if not isinstance(metrics, list) or not all(isinstance(m, str) for m in metrics):
        raise _fail(source, "metrics", "expected a list of metric names")
    if "block" in data:
        if set(data) & (BLOCK_KEYS - {"block"}):
            raise _fail(source, "block", "give blocks, or scenario/set/grid/random at the top "
                        "level, not both")
        blocks = data["block"]
    else:
        blocks = [{k: data[k] for k in BLOCK_KEYS & set(data)}]
    points, parameters = [], []
    for b, block in enumerate(blocks):
        where = f"block[{b}]." if "block" in data else ""
        unknown = sorted(set(block) - BLOCK_KEYS)
        if unknown:
            raise _fail(source, where + unknown[0],
                        f"unknown key; allowed: {', '.join(sorted(BLOCK_KEYS))}")
        scenario, fixed = block.get("scenario"), block.get("set", [])
        if not isinstance(scenario, str):
            raise _fail(source, f"{where}scenario", "is required: a shipped name or a TOML file")
        if not isinstance(fixed, list) or not all(isinstance(s, str) and "=" in s for s in fixed):
            raise _fail(source, f"{where}set", "expected a list of 'key=value' strings")
        label = block.get("label", Path(scenario).stem)
        ref = _scenario_ref(scenario, path.parent)
        for values in _block_values(block, where, source):
            if "seed" in values:
                raise _fail(source, f"{where}seed", "sweep seeds with the top-level 'seeds'")
            parameters += [k for k in values if k not in parameters]
            swept = [f"{k}={toml_literal(v)}" for k, v in values.items()]
            for seed in seeds:
                points.append(SweepPoint(_point_id(scenario, fixed, values, seed), label, ref,
                                         (*fixed, *swept), tuple(values.items()), seed))
    ids = [p.point_id for p in points]
    if len(set(ids)) != len(ids):
        raise UsageError(f"{source}: the sweep lists the same point twice")
    return SweepSpec(data.get("name", path.stem), data.get("description", ""), source,
                     tuple(parameters), tuple(metrics), tuple(points),
                     bool(data.get("save_runs", False)))
