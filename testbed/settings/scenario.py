"""Scenarios: TOML files parsed whole, at load, into the typed settings of each component.

A scenario names the flow, the truth it is scored against, the team (its tracker and size), the
start formation, the noise, the localizer and cameras, the radio and the backend with its
simulator's settings. Shipped scenarios live in ``testbed/scenarios/*.toml``; ``--set key=value``
overrides any field by its dotted path. Every table is validated by the settings type of the
component that reads it (``testbed.validation``); a key that nothing reads is an error naming
where it came from, the key, the allowed keys and the closest one (docs/design.md "Settings").

Some keys choose a component: ``backend``, ``flow.slug``, ``strategy.name``, ``truth.kind``,
``start.kind`` and ``localizer.mode``. A key that the chosen component does not read is an error
where the user wrote it; where an override (``--set``, a sweep, a comparison) switched the
component, the file's keys that the new one does not read are dropped and listed under
``[dropped]`` in the resolved scenario, which holds only what the components read.

A settings field whose metadata says ``"data_file"`` names a file (the gridded flow's ``path``): a
relative path written in a scenario file is relative to that file's folder, one given by an
override to the current directory. The resolved scenario holds the absolute path, and
``[provenance.data]`` its sha256, which a replay of the resolved scenario checks
(docs/design.md "The run directory").
"""

from __future__ import annotations

import copy
import dataclasses
import errno
import glob
import hashlib
import json
import math
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from robots.team.settings import TeamSettings
from robots.trackers import ALIASES, TRACKERS, TrackerSpec, resolve, tracker_names
from robots.trackers import tracker as tracker_spec
from testbed.cameras.localizer_modes import LOCALIZERS
from testbed.cameras.settings import CameraSettings
from testbed.errors import UsageError
from testbed.flows import FLOWS, ArenaTransform, Flow, ScaledFlow, TimeReversed
from testbed.groundtruth.truth import AnalyticTruth
from testbed.groundtruth.truths import TRUTHS
from testbed.registry import Registry
from testbed.sensors.localizer import CameraLocalizerSettings
from testbed.sensors.radio import RadioSpec
from testbed.settings.starts import STARTS, ExplicitStart
from testbed.sim.backends import BACKENDS
from testbed.validation import (
    Origins,
    build,
    did_you_mean,
    fields_of,
    unknown_key_error,
)

__all__ = [
    "Scenario", "FlowSettings", "StrategySettings", "NoiseSettings", "load_scenario",
    "parse_scenario", "shipped_scenarios", "build_flow", "apply_overrides", "parse_value",
    "override_list", "resolved_table", "toml_literal", "DataFile", "DATA_FILE", "sha256_of",
    "MAX_CONTROL_PERIODS", "MAX_ROBOTS", "MAX_ROBOT_PERIODS",
]

RECORDS = ("provenance", "dropped")
"""Tables a run directory's resolved scenario carries for the record; no component reads them."""
PACKAGES = ("lcs-testbed", "numpy", "scipy", "numba", "pybullet", "opencv-python-headless")
"""The packages whose versions ``[provenance]`` records (``testbed.run.rundir.provenance``)."""
PROVENANCE_TYPES = {**dict.fromkeys(PACKAGES, str), "git_commit": str, "git_dirty": bool}
DATA_FILE = "data_file"
"""The metadata key of a settings field that names a data file."""
MAX_CONTROL_PERIODS = 10**7
"""The most control periods a run may last (``duration / control_period``), checked on the top
level keys alone; with its robots a run is bounded tighter by ``MAX_ROBOT_PERIODS``."""
MAX_ROBOTS = 201
"""The most robots a world may hold, all its teams together (``strategy.robots`` x teams): a
chain of 100 trackers. The shipped scenarios, sweeps and suites use at most 15."""
MAX_ROBOT_PERIODS = 500_000
"""The most robot-periods (control periods x robots) a run may record. Measured on the star, a
run takes about 4 kB of memory and 1 ms of one core per robot and period (24 000 periods of 3
robots: 0.3 GB more than a 1 200-period run, 70 s), so a run stays within about 2 GB and 10
minutes; the shipped runs record at most 18 000."""


# --- settings of the tables that belong to no single component ---------------------------------

@dataclass(frozen=True)
class Top:
    """The scenario's top-level keys: its ``name``, ``description``, ``backend``, ``duration``
    and ``control_period`` (in the flow's time unit) and ``seed`` (docs/design.md "Seeds")."""

    name: str = field(metadata={"file_name": True})  # it names the run directory
    duration: float = field(metadata={"gt": 0})
    description: str = ""
    backend: str = "kinematic"
    control_period: float = field(default=0.1, metadata={"gt": 0})
    seed: int = field(default=0, metadata={"ge": 0})

    def violations(self) -> list[tuple[str, str]]:
        """A run lasts at least one and at most ``MAX_CONTROL_PERIODS`` control periods."""
        periods = self.duration / self.control_period
        if periods < 1:
            return [("duration", f"must be at least one control period "
                     f"(control_period = {self.control_period:g})")]
        if periods > MAX_CONTROL_PERIODS:
            return [("duration", f"must be at most {MAX_CONTROL_PERIODS:.0e} control periods: "
                     f"<= {MAX_CONTROL_PERIODS * self.control_period:g} at control_period = "
                     f"{self.control_period:g}")]
        return []


@dataclass(frozen=True)
class NoiseSettings:
    """White-noise intensities sigma = sqrt(2 I), in units / sqrt(time) (docs/paper-readings.md
    P9): ``environmental`` moves the robots (kinematic backend), ``measurement`` corrupts each
    flow sample."""

    environmental: float = field(default=0.0, metadata={"ge": 0})
    measurement: float = field(default=0.0, metadata={"ge": 0})


@dataclass(frozen=True)
class FlowSettings:
    """``[flow]``: the registered flow ``slug``, its parameters and an optional
    ``[flow.transform]`` into the arena."""

    slug: str
    params: Any
    transform: ArenaTransform | None = None


@dataclass(frozen=True)
class StrategySettings:
    """``[strategy]``: the tracker ``name``, the team's settings (its size ``robots``, the
    straddlers, the buffer) and the tracker's own settings, all in one flat table."""

    name: str
    team: TeamSettings
    tracker: Any


@dataclass(frozen=True)
class DataFile:
    """A data file a scenario names: its absolute ``path`` and the ``sha256`` of its bytes."""

    path: str
    sha256: str


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    backend: str
    duration: float
    control_period: float
    seed: int
    flow: FlowSettings
    truth: AnalyticTruth
    strategy: StrategySettings
    start: Any
    noise: NoiseSettings
    localizer: CameraLocalizerSettings
    radio: RadioSpec
    cameras: CameraSettings | None = None
    backend_settings: Any = None
    """The settings of the chosen backend, read from the table its spec names
    (``BackendSpec.table``, docs/design.md "Registries")."""
    source: str = ""
    dropped: dict[str, Any] = field(default_factory=dict)
    data_files: dict[str, DataFile] = field(default_factory=dict)
    """The data files by the dotted key that names them (``flow.path``)."""
    origins: Origins | None = field(default=None, compare=False, repr=False)
    """Where each value came from (the file or the ``--set`` argument), for the checks made
    when the world is built (``origin``)."""

    def origin(self, key: str) -> str:
        """Where the value of the dotted ``key`` came from: its file or the override that set
        it (docs/design.md "Settings")."""
        return self.origins.of(key) if self.origins is not None else self.source


TABLES = ("flow", "truth", "strategy", "start", "noise", "localizer", "cameras", "radio")
"""The tables of the components every backend has; each backend adds its own (``tables``)."""


def tables(names: Iterable[str] = ()) -> tuple[str, ...]:
    """``TABLES``, then every backend's table (``BackendSpec.table``) in name order: those of
    the backends registered so far, and of the plug-ins too, imported, only where ``names``
    holds a table that none of these is (docs/design.md "Registries")."""
    known = (*TABLES, *sorted(spec.table for spec in BACKENDS.loaded()))
    if all(name in known for name in names):
        return known
    return (*TABLES, *sorted(spec.table for spec in BACKENDS.specs()))


# --- reading, overriding ---------------------------------------------------------------------

def parse_value(text: str) -> Any:
    """A ``--set`` value as TOML (numbers, booleans, strings, lists), else a plain string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def toml_literal(value: Any) -> str:
    """``value`` as the TOML text of a ``--set`` override."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_literal(v) for v in value) + "]"
    return repr(value)


def override_list(overrides: str | list[str] | tuple[str, ...]) -> list[str]:
    """The ``key=value`` overrides of the Python API as a list: one string is one override, a
    list or tuple of strings is several; anything else is a TypeError (docs/envs.md)."""
    if isinstance(overrides, str):
        return [overrides]
    if not isinstance(overrides, list | tuple) or not all(isinstance(o, str) for o in overrides):
        raise TypeError("overrides must be a key=value string or a list or tuple of them "
                        f"(as --set takes them), got {overrides!r}")
    return list(overrides)


def apply_overrides(data: dict, overrides: str | list[str] | tuple[str, ...], origins: Origins,
                    label: str = "--set") -> dict:
    """``key.sub=value`` overrides (``override_list``) applied to a copy of the raw scenario
    table; each key is recorded in ``origins`` as set by ``f"{label} {item}"``."""
    overrides = override_list(overrides)
    data = copy.deepcopy(data)
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsageError(f"{label} {item!r}: expected key=value, e.g. strategy.d_min=0.4")
        *parents, leaf = key.split(".")
        node = data
        for depth, part in enumerate(parents):
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                where = ".".join(parents[:depth + 1])
                raise UsageError(f"{label} {item}: key '{where}' is not a table")
        node[leaf] = parse_value(text.strip())
        origins.set_by[key] = f"{label} {item}"
    return data


def shipped_scenarios() -> dict[str, Path]:
    """Shipped scenario names -> their files."""
    folder = resources.files("testbed") / "scenarios"
    return {Path(p.name).stem: Path(str(p)) for p in folder.iterdir() if p.name.endswith(".toml")}


def _read(name_or_path: str) -> tuple[dict, str]:
    shipped = shipped_scenarios()
    path = Path(name_or_path)
    if name_or_path in shipped:
        path = shipped[name_or_path]
    elif not path.suffix == ".toml" or not path.is_file():
        names = ", ".join(sorted(shipped))
        raise UsageError(f"unknown scenario {name_or_path!r}: give a TOML file or one of {names}")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8")), str(path)
    except UnicodeDecodeError as err:
        raise UsageError(f"{path}: not UTF-8 text (byte {err.start}), as TOML must be") from None
    except tomllib.TOMLDecodeError as err:
        raise UsageError(f"{path}: not valid TOML: {err}") from None


def load_scenario(name_or_path: str, overrides: str | list[str] | tuple[str, ...] = (),
                  seed: int | None = None, label: str = "--set") -> Scenario:
    """Read, override and validate a scenario; ``seed`` replaces the file's seed. ``label``
    names the overrides in errors (``--set``, or the sweep or suite that set them)."""
    data, source = _read(name_or_path)
    origins = Origins(source)
    data = apply_overrides(data, overrides, origins, label)
    if seed is not None:
        data["seed"] = seed
        origins.set_by["seed"] = f"--seed {seed}"
    return parse_scenario(data, source, origins)


# --- validation --------------------------------------------------------------------------------

def _owners(kind: str, readers: dict[str, list[str]], allowed: list[str]) -> dict[str, str]:
    """Key -> who reads it (``tracker 'drifter', 'hybrid'``), for the keys outside ``allowed``
    that some of the ``readers`` (a ``kind`` of component, by name) read."""
    found: dict[str, list[str]] = {}
    for reader, keys in readers.items():
        for key in keys:
            if key not in allowed:
                found.setdefault(key, []).append(repr(reader))
    return {key: f"{kind} {', '.join(names)}" for key, names in found.items()}


def sha256_of(path: str | Path) -> str:
    """The sha256 of a file's bytes, read in chunks (a data file may be large). A glob pattern
    (PIV frames) hashes the lines ``<sha256>  <name>`` of the files it matches, sorted."""
    if glob.has_magic(str(path)):
        files = sorted(glob.glob(str(path)))
        if not files:
            raise FileNotFoundError(errno.ENOENT, "no file matches the pattern", str(path))
        lines = "".join(f"{sha256_of(f)}  {Path(f).name}\n" for f in files)
        return hashlib.sha256(lines.encode()).hexdigest()
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


class _Reader:
    """Validates one scenario's tables in turn, collecting the keys an override made moot and
    the data files the tables name."""

    def __init__(self, data: dict, origins: Origins) -> None:
        self.data, self.origins = data, origins
        self.dropped: dict[str, Any] = dict(data.get("dropped", {}))
        self.data_files: dict[str, DataFile] = {}
        record = data.get("provenance", {})
        recorded = record.get("data", {}) if isinstance(record, dict) else {}
        self.recorded: dict = recorded if isinstance(recorded, dict) else {}

    def table(self, name: str) -> dict:
        value = self.data.get(name, {})
        if not isinstance(value, dict):
            raise UsageError(f"{self.origins.of(name)}: key '{name}' must be a table "
                             f"(got {value!r})")
        return dict(value)

    def prune(self, where: str, table: dict, allowed: list[str], switch: str, context: str,
              owners: dict[str, str]) -> dict:
        """``table`` without the file's keys that ``switch`` (set by an override) made moot;
        any other key outside ``allowed`` is an error naming who reads it, if anyone does."""
        switched = self.origins.overridden(switch)
        kept = {}
        for key, value in table.items():
            full = f"{where}.{key}"
            if key in allowed:
                kept[key] = value
            elif switched and not self.origins.overridden(full):
                self.dropped[full] = value
            else:
                owner = f" (it is read by {owners[key]})" if key in owners else ""
                raise unknown_key_error(where, key, allowed, self.origins, context + owner)
        return kept

    def choice(self, where: str, key: str, choices, default: str) -> str:
        full = f"{where}.{key}" if where else key
        value = (self.data if not where else self.table(where)).get(key, default)
        if value not in choices:
            allowed = ", ".join(repr(c) for c in choices)
            raise UsageError(f"{self.origins.of(full)}: key '{full}' must be one of {allowed} "
                             f"(got {value!r}){did_you_mean(str(value), choices)}")
        return value

    def variant(self, where: str, key: str, kinds: Registry, default: str):
        """The settings of a table whose ``key`` chooses among the registered ``kinds``."""
        value = self.choice(where, key, kinds.names(), default)
        cls = kinds.get(value).settings  # of the plug-ins, only the one named is imported
        owners = _owners(key, {s.name: fields_of(s.settings) for s in kinds.loaded()},
                         fields_of(cls))
        table = self.prune(where, self.table(where), fields_of(cls), f"{where}.{key}",
                           f" of {where}.{key} {value!r}", owners)
        return build(cls, self.data_files_of(where, cls, table), where, self.origins,
                     defaults={key: value})

    def data_files_of(self, where: str, cls: type, table: dict) -> dict:
        """``table`` with the data-file fields of ``cls`` resolved (``data_file``)."""
        for f in dataclasses.fields(cls):
            if f.metadata.get(DATA_FILE) and isinstance(table.get(f.name), str):
                table[f.name] = self.data_file(f"{where}.{f.name}", table[f.name])
        return table

    def optional(self, name: str, cls: type, wanted: bool, switch: str, reason: str):
        """A table read only when ``wanted`` (the backend or localizer mode reads it)."""
        table = self.table(name)
        if wanted:
            return build(cls, self.data_files_of(name, cls, table), name, self.origins)
        if table:
            if self.origins.overridden(switch):
                self.dropped.update({f"{name}.{k}": v for k, v in table.items()
                                     if not self.origins.overridden(f"{name}.{k}")})
                table = {k: v for k, v in table.items()
                         if self.origins.overridden(f"{name}.{k}")}
            if table:
                key = f"{name}.{next(iter(table))}"
                raise UsageError(f"{self.origins.of(key)}: key '{key}': [{name}] is read only "
                                 f"{reason}")
        return None

    def data_file(self, key: str, value: str) -> str:
        """The absolute path of the data file that ``key`` names, its sha256 recorded. A path
        from the scenario file is relative to that file's folder, one from an override to the
        current directory. A replayed resolved scenario that recorded another sha256 for the
        same file is refused."""
        base = Path.cwd() if self.origins.overridden(key) else Path(self.origins.source).parent
        path = str((base / Path(value).expanduser()).resolve())
        where = f"{self.origins.of(key)}: key '{key}'"
        try:
            digest = sha256_of(path)
        except OSError as err:
            raise UsageError(f"{where}: cannot read data file {path} ({err.strerror})") from None
        entry = self.recorded.get(key)
        if (isinstance(entry, dict) and entry.get("path") == path
                and not self.origins.overridden(key) and entry.get("sha256") != digest):
            raise UsageError(f"{where}: data file {path} changed since it was recorded: sha256 "
                             f"{entry.get('sha256')} recorded, {digest} now")
        self.data_files[key] = DataFile(path, digest)
        return path

    def flow(self) -> FlowSettings:
        slug = self.choice("flow", "slug", FLOWS.names(), "")
        table = self.table("flow")
        transform = table.pop("transform", None)
        params_cls = FLOWS.get(slug).settings
        owners = _owners("flow", {s.name: fields_of(s.settings) for s in FLOWS.loaded()},
                         fields_of(params_cls))
        table = self.prune("flow", table, ["slug", "transform", *fields_of(params_cls)],
                           "flow.slug", f" of flow {slug!r}", owners)
        table.pop("slug")
        table = self.data_files_of("flow", params_cls, table)
        params = build(params_cls, table, "flow", self.origins, context=f" of flow {slug!r}")
        if transform is not None:
            transform = build(ArenaTransform, transform, "flow.transform", self.origins)
        return FlowSettings(slug, params, transform)

    def strategy(self) -> StrategySettings:
        # an alias ("recommended") is resolved here, so a run records the tracker it ran
        name = resolve(self.choice("strategy", "name", [*tracker_names(), *ALIASES], "paper"))
        spec: TrackerSpec = tracker_spec(name)  # of the plug-ins, only the one named is imported
        team_keys, tracker_keys = fields_of(TeamSettings), fields_of(spec.settings)
        readers = {**TRACKERS, name: spec}
        owners = _owners("tracker", {n: fields_of(s.settings) for n, s in readers.items()},
                         [*tracker_keys, *team_keys])
        table = self.prune("strategy", self.table("strategy"), ["name", *team_keys,
                                                                *tracker_keys],
                           "strategy.name", f" of tracker {name!r}", owners)
        context = f" of tracker {name!r}"
        team = build(TeamSettings, {k: v for k, v in table.items() if k in team_keys},
                     "strategy", self.origins, context=context, defaults=spec.team_defaults)
        tracker = build(spec.settings, {k: v for k, v in table.items() if k in tracker_keys},
                        "strategy", self.origins, context=context)
        return StrategySettings(name, team, tracker)


def _check_records(data: dict, origins: Origins) -> None:
    """``[dropped]`` and ``[provenance]`` hold only what ``resolved_table`` writes there: dropped
    ``TABLE.KEY`` values, and package versions, ``git_commit``, ``git_dirty`` and ``data``
    entries of ``path`` and ``sha256`` (docs/design.md "The run directory")."""
    def refuse(key: str, allowed: str) -> UsageError:
        return UsageError(f"{origins.of(key)}: key '{key}' is not what the testbed records: "
                          f"{allowed}")

    for name in RECORDS:
        if not isinstance(data.get(name, {}), dict):
            raise refuse(name, "it must be a table")
    for key in data.get("dropped", {}):
        table, _, leaf = key.partition(".")
        if table not in tables([table]) or not leaf or "." in leaf:
            raise refuse(f"dropped.{key}", "[dropped] holds \"TABLE.KEY\" keys, TABLE one of "
                         f"{', '.join(tables())}")
    for key, value in data.get("provenance", {}).items():
        full = f"provenance.{key}"
        if key == "data":
            if not isinstance(value, dict):
                raise refuse(full, "it must be a table of data files")
            for entry, file in value.items():
                if not (isinstance(file, dict) and sorted(file) == ["path", "sha256"]
                        and all(isinstance(v, str) for v in file.values())):
                    raise refuse(f"{full}.{entry}", "a data file is a table of a 'path' and "
                                 "a 'sha256' string")
        elif key not in PROVENANCE_TYPES:
            raise refuse(full, f"allowed keys: {', '.join([*PROVENANCE_TYPES, 'data'])}"
                         f"{did_you_mean(key, PROVENANCE_TYPES)}")
        elif not isinstance(value, PROVENANCE_TYPES[key]):
            kind = "true or false" if PROVENANCE_TYPES[key] is bool else "a string"
            raise refuse(full, f"it must be {kind} (got {value!r})")


def _size_problem(top: Top, robots: int, start: Any, origins: Origins
                  ) -> tuple[str, str] | None:
    """(key, problem) where a run would hold more robots than ``MAX_ROBOTS`` or record more
    robot-periods than ``MAX_ROBOT_PERIODS``, else None. Too many teams of robots blame the team
    size where an override set it, else the start."""
    spec = STARTS.get(start.kind)
    teams = spec.teams(start, robots)
    total = robots * teams
    if robots > MAX_ROBOTS:
        return "strategy.robots", f"{robots} robots, more than the {MAX_ROBOTS} a world may hold"
    if total > MAX_ROBOTS:
        start_key = f"start.{spec.key}"
        return ("strategy.robots" if origins.overridden("strategy.robots") else start_key,
                f"{teams} teams of {robots} robots = {total}, more than the {MAX_ROBOTS} a world "
                f"may hold")
    periods = round(top.duration / top.control_period)
    if periods * total > MAX_ROBOT_PERIODS:
        longest = MAX_ROBOT_PERIODS // total * top.control_period
        return "duration", (f"{periods} control periods x {total} robots = {periods * total} "
                            f"robot-periods, more than the {MAX_ROBOT_PERIODS} a run may record: "
                            f"at most {longest:g} with {total} robots (control_period = "
                            f"{top.control_period:g})")
    return None


def parse_scenario(data: dict, source: str, origins: Origins | None = None) -> Scenario:
    """Validate a raw scenario table, whole; ``origins`` say where each value came from."""
    origins = origins or Origins(source)
    reader = _Reader(data, origins)
    top_keys = fields_of(Top)
    backend = BACKENDS.get(reader.choice("", "backend", BACKENDS.names(), "kinematic"))
    known = [*top_keys, *tables(k for k in data if k not in (*top_keys, *RECORDS)), *RECORDS]
    for key in data:
        if key not in known:
            raise UsageError(f"{origins.of(key)}: key '{key}' is not a setting; allowed keys "
                             f"at the top level: {', '.join(known)}{did_you_mean(key, known)}")
    _check_records(data, origins)
    top = build(Top, {k: data[k] for k in top_keys if k in data}, "", origins)
    localizer = reader.variant("localizer", "mode", LOCALIZERS, "truth")
    camera_modes = [spec.name for spec in LOCALIZERS.loaded() if spec.cameras]
    cameras = reader.optional("cameras", CameraSettings, LOCALIZERS.get(localizer.mode).cameras,
                              "localizer.mode", "by the camera localizer modes "
                              f"({', '.join(camera_modes)}); localizer.mode is "
                              f"{localizer.mode!r}")
    backend_note = f"; backend is {top.backend!r}"
    backend_tables = {spec.table: reader.optional(spec.table, spec.settings, spec is backend,
                                                  "backend", f"by backend {spec.name!r}"
                                                  + backend_note)
                      for spec in BACKENDS.loaded()}
    backend_settings = backend_tables[backend.table]
    problem = backend_settings.period_problem(top.control_period)
    if problem is not None:
        key = f"{backend.table}.{problem[0]}"
        raise UsageError(f"{origins.of(key)}: key '{key}' {problem[1]} (control_period = "
                         f"{top.control_period:g})")
    noise = build(NoiseSettings, reader.table("noise"), "noise", origins)
    if not backend.environmental_noise and noise.environmental > 0:
        raise UsageError(f"{origins.of('noise.environmental')}: key 'noise.environmental': the "
                         f"{backend.name} backend has no environmental noise (the robots "
                         "emulate the current); use 0")
    strategy = reader.strategy()
    start = reader.variant("start", "kind", STARTS, "assumption1")
    robots = strategy.team.robots
    if isinstance(start, ExplicitStart) and (not start.positions or
                                             len(start.positions) % robots):
        # no positions given: blame what asked for an explicit start (a --set start.kind)
        key = "start.positions" if start.positions else "start.kind"
        raise UsageError(f"{origins.of(key)}: key 'start.positions': explicit "
                         f"starts need {robots} [x, y] per team (strategy.robots = {robots}), "
                         f"got {len(start.positions)}")
    size = _size_problem(top, robots, start, origins)
    if size is not None:
        raise UsageError(f"{origins.of(size[0])}: key '{size[0]}': {size[1]}")
    return Scenario(
        name=top.name, description=top.description, backend=top.backend,
        duration=top.duration, control_period=top.control_period, seed=top.seed,
        flow=reader.flow(),
        truth=reader.variant("truth", "kind", TRUTHS, "analytic"),
        strategy=strategy, start=start, noise=noise, localizer=localizer,
        radio=build(RadioSpec, reader.table("radio"), "radio", origins),
        cameras=cameras, backend_settings=backend_settings, source=source,
        dropped=reader.dropped, data_files=reader.data_files, origins=origins,
    )


def build_flow(scn: Scenario) -> Flow:
    """The flow the robots of ``scn`` live in: the named flow, mapped into the arena by the
    scenario's transform, and time-reversed when the unstable manifold is tracked (its stable
    manifold is then the original's unstable one)."""
    flow = FLOWS.get(scn.flow.slug).build(scn.flow.params)
    if scn.flow.transform is not None:
        flow = ScaledFlow(flow, scn.flow.transform)
    return TimeReversed(flow) if scn.truth.manifold == "unstable" else flow


# --- the resolved scenario and the schema ------------------------------------------------------

def _plain(value: Any) -> Any:
    """A settings value as TOML can hold it: tuples as lists, no None."""
    if dataclasses.is_dataclass(value):
        return {k: _plain(v) for k, v in dataclasses.asdict(value).items() if v is not None}
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def resolved_table(scn: Scenario, provenance: dict) -> dict:
    """The scenario with every default filled in, only the tables its components read, the keys
    an override made moot under ``[dropped]``, and ``provenance`` with the data files under
    ``[provenance.data]`` (by key: ``path``, ``sha256``); loadable again by ``parse_scenario``."""
    flow = {"slug": scn.flow.slug, **_plain(scn.flow.params)}
    if scn.flow.transform is not None:
        flow["transform"] = _plain(scn.flow.transform)
    table = {
        "name": scn.name, "description": scn.description, "backend": scn.backend,
        "duration": scn.duration, "control_period": scn.control_period, "seed": scn.seed,
        "flow": flow,
        "truth": _plain(scn.truth),
        "strategy": {"name": scn.strategy.name, **_plain(scn.strategy.team),
                     **_plain(scn.strategy.tracker)},
        "start": _plain(scn.start), "noise": _plain(scn.noise),
        "localizer": _plain(scn.localizer), "radio": _plain(scn.radio),
    }
    if scn.cameras is not None:
        table["cameras"] = _plain(scn.cameras)
    table[BACKENDS.get(scn.backend).table] = _plain(scn.backend_settings)
    if scn.dropped:
        table["dropped"] = dict(scn.dropped)
    table["provenance"] = dict(provenance)
    if scn.data_files:
        table["provenance"]["data"] = {k: _plain(v) for k, v in scn.data_files.items()}
    return table
