"""Sweep specs: TOML files naming base scenarios, what varies on them, and the seeds.

See ``testbed.studies.sweep`` for the format. A spec is validated by the settings types below
(``testbed.validation``; ``testbed check --schema sweep`` prints its JSON Schema), then becomes a
tuple of ``SweepPoint``: one per block, swept values and seed, each with a stable id (a hash of
its base scenario, fixed overrides, swept values and seed) that the results table and
``--resume`` key on. Every point's scenario is validated when the spec is loaded, so a typo in a
swept key fails before any worker starts; a spec of more than ``MAX_SWEEP_RUNS`` runs is refused
before its points are made.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from testbed.errors import InputError
from testbed.groundtruth.truth import TracedTruth
from testbed.settings.scenario import (
    load_scenario,
    shipped_scenarios,
    toml_literal,
)
from testbed.settings.seeds import parse_seeds
from testbed.validation import Origins, build, settings_model

__all__ = ["SweepPoint", "SweepSpec", "SweepFile", "shipped_sweeps", "load_spec", "sweep_schema",
           "point_id", "spec_hash", "validate_point", "checked", "MAX_SWEEP_RUNS"]

DEFAULT_METRICS = ("straddle_fraction", "c_error_mean_dmin")
MAX_SWEEP_RUNS = 10_000
"""The most runs (points x seeds) one sweep may hold; the shipped sweeps hold at most 48, and
every run is validated when the spec is loaded (a few ms each)."""


@dataclass(frozen=True)
class Law:
    """How one swept field is drawn: uniform in [``low``, ``high``) (of its logarithm with
    ``log``, rounded with ``integer``), or one of ``choices``."""

    low: float | None = None
    high: float | None = None
    log: bool = False
    integer: bool = False
    choices: tuple[Any, ...] | None = None

    def violations(self) -> list[tuple[str, str]]:
        if self.choices is not None:
            return [] if self.choices else [("choices", "needs at least one value")]
        if self.low is None or self.high is None or not self.low < self.high:
            return [("low", "needs numbers low < high (or choices)")]
        if self.log and self.low <= 0:
            return [("low", "must be > 0 with log")]
        return []


@dataclass(frozen=True)
class RandomSample:
    """``samples`` draws, seeded by ``seed``, of every field in ``params``."""

    samples: int = field(metadata={"ge": 1})
    seed: int = field(default=0, metadata={"ge": 0})
    params: dict[str, Law] = field(default_factory=dict)


@dataclass(frozen=True)
class Block:
    """One base ``scenario`` (a shipped name, or a file relative to the spec), its ``label``
    in the table (default: the scenario), fixed ``set`` overrides and what varies: every
    combination of ``grid``, or a ``random`` sample."""

    scenario: str | None = None
    label: str | None = None
    set: tuple[str, ...] = ()
    grid: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    random: RandomSample | None = None

    def violations(self) -> list[tuple[str, str]]:
        if self.scenario is None:
            return [("scenario", "is required: a shipped name or a TOML file")]
        if self.grid and self.random is not None:
            return [("grid", "a block has a grid or a random sample, not both")]
        bad = [s for s in self.set if "=" not in s]
        if bad:
            return [("set", f"expected 'key=value' strings, got {bad[0]!r}")]
        empty = [k for k, v in self.grid.items() if not v]
        if empty:
            return [("grid", f"'{empty[0]}' needs at least one value")]
        swept = list(self.grid) + list(self.random.params if self.random else {})
        if "seed" in swept:
            return [("grid", "sweep seeds with the top-level 'seeds'")]
        return []


@dataclass(frozen=True)
class SweepFile(Block):
    """A sweep spec file: ``name``, ``description``, ``seeds`` (N, "A:B" or a list), the
    ``metrics`` its figures plot, ``save_runs`` (keep each run's directory), and either
    ``[[block]]`` tables or one block's keys (``Block``) at the top level."""

    name: str | None = field(default=None, metadata={"file_name": True})  # runs/sweep-NAME
    description: str = ""
    seeds: Any = (0,)
    metrics: tuple[str, ...] = DEFAULT_METRICS
    save_runs: bool = False
    block: tuple[Block, ...] = ()

    def violations(self) -> list[tuple[str, str]]:
        if not self.block:
            return super().violations()
        if self.scenario is not None or self.set or self.grid or self.random is not None:
            return [("block", "give blocks, or scenario/set/grid/random at the top level, "
                     "not both")]
        return []

    def blocks(self) -> tuple[Block, ...]:
        top = Block(**{f.name: getattr(self, f.name) for f in dataclasses.fields(Block)})
        return self.block or (top,)


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep: ``overrides`` are the block's fixed ones then the swept values;
    ``run_name`` is the run's directory under the sweep's ``runs/`` (default: its id)."""

    point_id: str
    block: str
    scenario: str
    overrides: tuple[str, ...]
    params: tuple[tuple[str, Any], ...]
    seed: int
    run_name: str = ""
    label: str = "--set"
    steps: int = 0
    """Control periods of the run (its scenario's duration / control period), known once the
    point is validated."""
    cost: float = 0.0
    """A rough estimate of the run's seconds, known once the point is validated (``checked``):
    the batch engine starts the costliest first."""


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
    text: str = ""


def spec_hash(spec: SweepSpec) -> str:
    """The sha256 of what ``spec`` runs: every point's id, block, scenario, overrides, seed and
    run name, in order; ``--resume`` refuses a table written for another hash."""
    points = [[p.point_id, p.block, p.scenario, list(p.overrides), p.seed, p.run_name]
              for p in spec.points]
    return hashlib.sha256(json.dumps(points).encode()).hexdigest()


def shipped_sweeps() -> dict[str, Path]:
    """Shipped sweep names -> their spec files."""
    folder = resources.files("testbed") / "sweeps"
    return {Path(p.name).stem: Path(str(p)) for p in folder.iterdir() if p.name.endswith(".toml")}


def _random_values(sample: RandomSample) -> list[dict[str, Any]]:
    rng = np.random.default_rng(sample.seed)
    draws: list[dict[str, Any]] = [{} for _ in range(sample.samples)]
    for key, law in sample.params.items():
        if law.choices is not None:
            values = [law.choices[i] for i in rng.integers(len(law.choices), size=sample.samples)]
        else:
            if law.log:
                values = np.exp(rng.uniform(math.log(law.low), math.log(law.high),
                                            sample.samples))
            else:
                values = rng.uniform(law.low, law.high, sample.samples)
            values = ([int(round(v)) for v in values] if law.integer
                      else [float(v) for v in values])
        for draw, value in zip(draws, values, strict=True):
            draw[key] = value
    return draws


def _block_size(block: Block) -> int:
    """How many points ``block`` makes (``_block_values``), without making them."""
    if block.random is not None:
        return block.random.samples
    return math.prod(len(values) for values in block.grid.values())


def _block_values(block: Block) -> list[dict[str, Any]]:
    if block.random is not None:
        return _random_values(block.random)
    keys = list(block.grid)
    combos = itertools.product(*block.grid.values())
    return [dict(zip(keys, combo, strict=True)) for combo in combos]


def point_id(scenario: str, fixed: list[str], params: dict, seed: int) -> str:
    """A stable id of one point: a hash of its scenario, overrides, swept values and seed."""
    text = json.dumps([scenario, fixed, sorted(params.items()), seed], default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _scenario_ref(name: str, spec_dir: Path) -> str:
    """A shipped scenario name as is; a file relative to the spec made absolute."""
    if name in shipped_scenarios() or Path(name).is_absolute():
        return name
    return str((spec_dir / name).resolve())


def load_spec(name_or_path: str) -> SweepSpec:
    """Read and validate a sweep spec (a shipped sweep name or a TOML file) into its points,
    validating every point's scenario."""
    shipped = shipped_sweeps()
    path = shipped[name_or_path] if name_or_path in shipped else Path(name_or_path)
    if not path.is_file():
        raise InputError(f"unknown sweep {name_or_path!r}: give a TOML file or one of "
                         f"{', '.join(sorted(shipped))}")
    source = str(path)
    text = path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"not valid TOML: {err}", where=source) from None
    spec = build(SweepFile, data, "", Origins(source))
    seeds = parse_seeds(spec.seeds, f"{source}: key 'seeds'")
    runs = sum(_block_size(block) for block in spec.blocks()) * len(seeds)
    if runs > MAX_SWEEP_RUNS:
        raise InputError(f"keys 'grid', 'random.samples' and 'seeds': {runs} runs (points x "
                         f"{len(seeds)} seeds), more than the {MAX_SWEEP_RUNS} a sweep may hold",
                         where=source)
    points, parameters = [], []
    for b, block in enumerate(spec.blocks()):
        where = f"block[{b}]" if spec.block else "the spec"
        label = block.label or Path(block.scenario).stem
        ref = _scenario_ref(block.scenario, path.parent)
        for values in _block_values(block):
            parameters += [k for k in values if k not in parameters]
            swept = [f"{k}={toml_literal(v)}" for k, v in values.items()]
            for seed in seeds:
                points.append(SweepPoint(point_id(block.scenario, list(block.set), values, seed),
                                         label, ref, (*block.set, *swept),
                                         tuple(values.items()), seed,
                                         label=f"{source} {where}:"))
    ids = [p.point_id for p in points]
    if len(set(ids)) != len(ids):
        raise InputError("the sweep lists the same point twice", where=source)
    points = [checked(p) for p in points]
    return SweepSpec(spec.name or path.stem, spec.description, source, tuple(parameters),
                     tuple(spec.metrics), tuple(points), spec.save_runs, text)


def validate_point(point: SweepPoint):
    """The scenario of ``point``, validated (UsageError naming the spec and key if not)."""
    return load_scenario(point.scenario, list(point.overrides), point.seed, point.label)


ROBOT_STEP_SECONDS = {"kinematic": 6e-5, "pybullet": 1.2e-3}
"""About what one robot's control period costs on each backend (docs/performance.md
"The benchmarks' history": a 120 s `star` run of 3 robots in 0.22 s, `arena-star` at 28x real
time)."""
TRACED_TRUTH_SECONDS = 5.0
"""About what a traced truth (``pim``, ``ftle-ridge``) costs to build: 3-12 s for the gyre."""


def checked(point: SweepPoint) -> SweepPoint:
    """``point`` validated, with its number of control periods and its estimated cost: periods
    x the team's robots x ``ROBOT_STEP_SECONDS``, and ``TRACED_TRUTH_SECONDS`` for a traced
    truth."""
    scn = validate_point(point)
    steps = int(round(scn.duration / scn.control_period))
    cost = steps * scn.strategy.team.robots * ROBOT_STEP_SECONDS[scn.backend]
    if isinstance(scn.truth, TracedTruth):
        cost += TRACED_TRUTH_SECONDS
    return dataclasses.replace(point, steps=steps, cost=cost)


def sweep_schema() -> dict:
    """A JSON Schema of sweep spec files, from the settings types that validate them."""
    schema = settings_model(SweepFile).model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "lcs-testbed sweep spec"
    return schema
