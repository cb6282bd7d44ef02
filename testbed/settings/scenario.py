"""Scenarios: TOML files validated into typed, frozen objects.

A scenario names the flow, the ground truth it is scored against, the team's
strategy and its parameters, the start formation, the noise, the localizer
and the backend. Shipped scenarios live in ``testbed/scenarios/*.toml``;
``--set key=value`` overrides any field by its dotted path. Every error names
the file, the key and what is allowed.
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

from testbed.errors import UsageError
from testbed.flows import ArenaTransform
from testbed.flows.base import FlowError
from testbed.sensors.radio import RadioSpec

__all__ = [
    "Scenario", "FlowSpec", "TruthSpec", "StartSpec", "NoiseSpec",
    "LocalizerSpec", "load_scenario", "shipped_scenarios", "apply_overrides", "parse_value",
]

BACKENDS = ("kinematic", "pybullet")
TRUTH_KINDS = ("analytic", "pim")
MANIFOLDS = ("stable", "unstable")
START_KINDS = ("assumption1", "explicit")
LOCALIZER_MODES = ("truth", "analytic", "planar", "pybullet")


@dataclass(frozen=True)
class FlowSpec:
    slug: str
    params: dict[str, Any]
    transform: ArenaTransform | None = None


@dataclass(frozen=True)
class TruthSpec:
    """What a run is scored against.

    ``analytic``: the flow's own curve (gamma = 0, or the saddle's line).
    ``pim``: the manifold of the PIM-triple procedure at the current time,
    found on horizontal segments of half-width ``half_width`` at ``levels``
    heights inside ``region`` (D), recomputed every ``every`` time units with
    escape times capped at ``horizon`` (see ``testbed.scoring.truth.ManifoldTruth``).
    ``manifold = "unstable"`` runs the team on the time-reversed flow, whose
    stable manifold is B_U (paper Sec. II).
    """

    kind: str = "analytic"
    manifold: str = "stable"
    region: tuple[float, float, float, float] | None = None
    half_width: float = 0.0
    every: float = 0.0
    horizon: float = 0.0
    levels: int = 15


@dataclass(frozen=True)
class StartSpec:
    """Assumption 1 (C on the truth nearest ``point``, L and R at d_min along
    its normal) or explicit (x, y) ``positions`` ordered L, C, R per team."""

    kind: str = "assumption1"
    points: tuple[tuple[float, float], ...] = ()
    positions: tuple[tuple[float, float], ...] = ()
    spacing: float = 1.0


@dataclass(frozen=True)
class NoiseSpec:
    """White-noise intensities sigma = sqrt(2 I) in units / sqrt(time) (P9)."""

    environmental: float = 0.0
    measurement: float = 0.0


@dataclass(frozen=True)
class LocalizerSpec:
    mode: str = "truth"
    position_sigma: float = 0.0
    heading_sigma: float = 0.0
    latency: float = 0.0
    dropout: float = 0.0
    lost_after: float = 1.0


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    backend: str
    duration: float
    control_period: float
    seed: int
    flow: FlowSpec
    truth: TruthSpec
    strategy: str
    strategy_params: dict[str, Any]
    start: StartSpec
    noise: NoiseSpec
    localizer: LocalizerSpec
    rk4_step: float
    arena: dict[str, Any] = field(default_factory=dict)
    cameras: dict[str, Any] = field(default_factory=dict)
    radio: RadioSpec = field(default_factory=RadioSpec)
    source: str = ""


class _Table:
    """Reads one TOML table, remembers which keys were used, names its place in errors."""

    def __init__(self, data: Any, where: str, source: str):
        if not isinstance(data, dict):
            raise UsageError(f"{source}: [{where}] must be a table")
        self.data, self.where, self.source, self.used = data, where, source, set()

    def _fail(self, key: str, message: str) -> UsageError:
        prefix = f"{self.where}." if self.where else ""
        return UsageError(f"{self.source}: key '{prefix}{key}': {message}")

    def get(self, key, kind, default=None, *, allowed=None, positive=False, nonneg=False):
        self.used.add(key)
        if key not in self.data:
            if default is None:
                raise self._fail(key, "is required")
            return default
        value = self.data[key]
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kind) or (kind in (int, float) and isinstance(value, bool)):
            raise self._fail(key, f"expected {kind.__name__}, got {value!r}")
        if allowed is not None and value not in allowed:
            raise self._fail(key, f"{value!r} is not one of {', '.join(map(repr, allowed))}")
        if positive and not value > 0:
            raise self._fail(key, f"must be > 0, got {value!r}")
        if nonneg and not value >= 0:
            raise self._fail(key, f"must be >= 0, got {value!r}")
        return value

    def floats(self, key, length, default=None):
        value = self.get(key, list, default)
        try:
            numbers = tuple(float(v) for v in value)
        except (TypeError, ValueError):
            raise self._fail(key, f"expected a list of numbers, got {value!r}") from None
        if length is not None and len(numbers) != length:
            raise self._fail(key, f"expected {length} numbers, got {len(numbers)}")
        return numbers

    def points(self, key):
        value = self.get(key, list, [])
        if not all(isinstance(p, list) and len(p) == 2 for p in value):
            raise self._fail(key, f"expected a list of [x, y] pairs, got {value!r}")
        return tuple((float(x), float(y)) for x, y in value)

    def table(self, key) -> _Table:
        self.used.add(key)
        return _Table(self.data.get(key, {}), f"{self.where}.{key}" if self.where else key,
                      self.source)

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            allowed = ", ".join(sorted(self.used))
            raise self._fail(unknown[0], f"unknown key; allowed keys here: {allowed}")


def parse_value(text: str) -> Any:
    """A ``--set`` value as TOML (numbers, booleans, strings, lists), else a plain string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict, overrides: list[str], source: str) -> dict:
    """``key.sub=value`` overrides applied to a copy of the raw scenario table."""
    data = copy.deepcopy(data)
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise UsageError(f"--set {item!r}: expected key=value, e.g. strategy.d_min=0.4")
        *parents, leaf = key.strip().split(".")
        node = data
        for part in parents:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise UsageError(f"{source}: --set {key}: '{part}' is not a table")
        node[leaf] = parse_value(text.strip())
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
        return tomllib.loads(path.read_text()), str(path)
    except tomllib.TOMLDecodeError as err:
        raise UsageError(f"{path}: not valid TOML: {err}") from None


def load_scenario(name_or_path: str, overrides: list[str] = (), seed: int | None = None
                  ) -> Scenario:
    """Read, override and validate a scenario; ``seed`` replaces the file's seed."""
    data, source = _read(name_or_path)
    data = apply_overrides(data, list(overrides), source)
    if seed is not None:
        data["seed"] = seed
    return parse_scenario(data, source)


def parse_scenario(data: dict, source: str) -> Scenario:
    top = _Table(data, "", source)
    flow_t = top.table("flow")
    slug = flow_t.get("slug", str)
    transform = None
    if "transform" in flow_t.data:
        tr = flow_t.table("transform")
        try:
            transform = ArenaTransform(
                tr.get("length_scale", float, 1.0, positive=True),
                tr.get("time_scale", float, 1.0, positive=True),
                tr.floats("offset", 2, [0.0, 0.0]),
                tr.get("angle", float, 0.0),
            )
        except FlowError as err:
            raise UsageError(f"{source}: key 'flow.transform': {err}") from None
        tr.done()
    flow_params = {k: v for k, v in flow_t.data.items() if k not in ("slug", "transform")}
    flow_t.used |= set(flow_params)

    truth_t = top.table("truth")
    kind = truth_t.get("kind", str, "analytic", allowed=TRUTH_KINDS)
    truth = TruthSpec(
        kind,
        truth_t.get("manifold", str, "stable", allowed=MANIFOLDS),
        truth_t.floats("region", 4) if "region" in truth_t.data else None,
        truth_t.get("half_width", float, 0.0, nonneg=True),
        truth_t.get("every", float, 0.0, nonneg=True),
        truth_t.get("horizon", float, 0.0, nonneg=True),
        truth_t.get("levels", int, 15, positive=True),
    )
    if kind == "pim" and (truth.region is None or truth.half_width <= 0 or truth.every <= 0
                          or truth.horizon <= 0 or truth.levels < 2):
        raise UsageError(f"{source}: key 'truth': kind 'pim' needs region, half_width > 0, "
                         "every > 0, horizon > 0 and levels >= 2")
    truth_t.done()

    strat_t = top.table("strategy")
    strategy = strat_t.get("name", str, "paper")
    strategy_params = {k: v for k, v in strat_t.data.items() if k != "name"}
    strat_t.used |= set(strategy_params)

    start_t = top.table("start")
    start_kind = start_t.get("kind", str, "assumption1", allowed=START_KINDS)
    start = StartSpec(start_kind, start_t.points("points"), start_t.points("positions"),
                      start_t.get("spacing", float, 1.0, positive=True))
    if start_kind == "assumption1" and not start.points:
        raise UsageError(f"{source}: key 'start.points': assumption1 needs at least one [x, y]")
    if start_kind == "explicit" and (not start.positions or len(start.positions) % 3):
        raise UsageError(f"{source}: key 'start.positions': explicit starts need 3 [x, y] "
                         "per team (L, C, R)")
    start_t.done()

    noise_t = top.table("noise")
    noise = NoiseSpec(noise_t.get("environmental", float, 0.0, nonneg=True),
                      noise_t.get("measurement", float, 0.0, nonneg=True))
    noise_t.done()

    loc_t = top.table("localizer")
    localizer = LocalizerSpec(
        loc_t.get("mode", str, "truth", allowed=LOCALIZER_MODES),
        loc_t.get("position_sigma", float, 0.0, nonneg=True),
        loc_t.get("heading_sigma", float, 0.0, nonneg=True),
        loc_t.get("latency", float, 0.0, nonneg=True),
        loc_t.get("dropout", float, 0.0, nonneg=True),
        loc_t.get("lost_after", float, 1.0, positive=True),
    )
    if localizer.dropout >= 1:
        raise UsageError(f"{source}: key 'localizer.dropout': must be in [0, 1)")
    loc_t.done()

    kin_t = top.table("kinematic")
    rk4_step = kin_t.get("rk4_step", float, 0.02, positive=True)
    kin_t.done()

    arena_t = top.table("arena")
    arena = dict(arena_t.data)
    arena_t.used |= set(arena)
    cameras_t = top.table("cameras")
    cameras = dict(cameras_t.data)
    cameras_t.used |= set(cameras)
    radio_t = top.table("radio")
    try:
        radio = RadioSpec(**{f.name: radio_t.get(f.name, type(f.default), f.default)
                             for f in fields(RadioSpec)})
    except ValueError as err:
        raise UsageError(f"{source}: [radio] {err}") from None
    radio_t.done()

    scenario = Scenario(
        name=top.get("name", str),
        description=top.get("description", str, ""),
        backend=top.get("backend", str, "kinematic", allowed=BACKENDS),
        duration=top.get("duration", float, positive=True),
        control_period=top.get("control_period", float, 0.1, positive=True),
        seed=top.get("seed", int, 0),
        flow=FlowSpec(slug, flow_params, transform),
        truth=truth,
        strategy=strategy,
        strategy_params=strategy_params,
        start=start,
        noise=noise,
        localizer=localizer,
        rk4_step=rk4_step,
        arena=arena,
        cameras=cameras,
        radio=radio,
        source=source,
    )
    top.used.add("provenance")
    top.done()
    return scenario


def resolved_table(scn: Scenario, flow_defaults: dict, strategy_params: dict,
                   provenance: dict) -> dict:
    """The scenario with every default filled in, loadable again by ``parse_scenario``."""
    defaults = {k: v for k, v in flow_defaults.items() if v is not None}
    flow = {"slug": scn.flow.slug, **defaults, **scn.flow.params}
    if scn.flow.transform is not None:
        flow["transform"] = {k: list(v) if isinstance(v, tuple) else v
                             for k, v in vars(scn.flow.transform).items()}
    truth = {k: v for k, v in vars(scn.truth).items() if v is not None}
    if "region" in truth:
        truth["region"] = list(truth["region"])
    return {
        "name": scn.name,
        "description": scn.description,
        "backend": scn.backend,
        "duration": scn.duration,
        "control_period": scn.control_period,
        "seed": scn.seed,
        "flow": flow,
        "truth": truth,
        "strategy": {"name": scn.strategy, **strategy_params},
        "start": {"kind": scn.start.kind, "points": [list(p) for p in scn.start.points],
                  "positions": [list(p) for p in scn.start.positions],
                  "spacing": scn.start.spacing},
        "noise": dict(vars(scn.noise)),
        "localizer": dict(vars(scn.localizer)),
        "kinematic": {"rk4_step": scn.rk4_step},
        "arena": dict(scn.arena),
        "cameras": dict(scn.cameras),
        "radio": dict(vars(scn.radio)),
        "provenance": provenance,
    }
