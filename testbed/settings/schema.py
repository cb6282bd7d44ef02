"""The JSON Schema of scenario files (``testbed check --schema``), made from the same settings
models that validate them (``testbed.settings.scenario``, ``testbed.validation``): one variant
per flow, tracker, truth kind, start kind and localizer mode, and one table per backend
(docs/design.md "Registries")."""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import pydantic

from robots.team.settings import TeamSettings
from robots.trackers import available_trackers
from testbed.cameras.localizer_modes import LOCALIZERS
from testbed.cameras.settings import CameraSettings
from testbed.flows import FLOWS, ArenaTransform
from testbed.groundtruth.truths import TRUTHS
from testbed.registry import Registry
from testbed.sensors.radio import RadioSpec
from testbed.settings.scenario import NoiseSettings, Top
from testbed.settings.starts import STARTS
from testbed.sim.backends import BACKENDS
from testbed.validation import settings_model

__all__ = ["scenario_schema"]


def _variant(base: type, key: str, value: str, required: bool) -> type:
    """The schema model of one variant: ``base`` with ``key`` fixed to ``value``."""
    literal = (Literal[value], ...) if required else (Literal[value], value)
    return pydantic.create_model(f"{base.__name__}_{value}".replace("-", "_"), __base__=base,
                                 **{key: literal})


def _any_of(models: list[type]) -> Any:
    union = models[0]
    for model in models[1:]:
        union = union | model
    return Annotated[union, pydantic.Field(union_mode="left_to_right")]


def _variants(kinds: Registry, key: str, default: str) -> Any:
    return _any_of([_variant(settings_model(spec.settings), key, spec.name, spec.name != default)
                    for spec in kinds.specs()])


def scenario_schema() -> dict:
    """A JSON Schema of scenario files, made from the same settings models that validate them."""
    transform = (settings_model(ArenaTransform) | None, None)
    flows = [pydantic.create_model(f"Flow_{spec.name}".replace("-", "_"),
                                   __base__=_variant(settings_model(spec.settings), "slug",
                                                     spec.name, True),
                                   transform=transform) for spec in FLOWS.specs()]
    strategies = []
    for name, spec in available_trackers().items():
        team = settings_model(TeamSettings, tuple(sorted(spec.team_defaults.items())))
        merged = pydantic.create_model(
            f"Strategy_{name}".replace("-", "_"), __base__=team,
            **{f: (info.annotation, info)
               for f, info in settings_model(spec.settings).model_fields.items()})
        strategies.append(_variant(merged, "name", name, name != "paper"))
    fields = {name: (info.annotation, info)
              for name, info in settings_model(Top).model_fields.items()}
    fields.update(
        backend=(Literal[BACKENDS.names()], "kinematic"),
        flow=(_any_of(flows), ...),
        truth=(_variants(TRUTHS, "kind", "analytic"), None),
        strategy=(_any_of(strategies), None),
        start=(_variants(STARTS, "kind", "assumption1"), None),
        noise=(settings_model(NoiseSettings), None),
        localizer=(_variants(LOCALIZERS, "mode", "truth"), None),
        cameras=(settings_model(CameraSettings), None),
        radio=(settings_model(RadioSpec), None),
        **{spec.table: (settings_model(spec.settings), None)
           for spec in sorted(BACKENDS.specs(), key=lambda spec: spec.table)},
        provenance=(dict[str, Any], None),
        dropped=(dict[str, Any], None),
    )
    model = pydantic.create_model("Scenario", __config__=pydantic.ConfigDict(extra="forbid"),
                                  **fields)
    schema = model.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "lcs-testbed scenario"
    return _finite_defaults(schema)


def _finite_defaults(node: Any) -> Any:
    """The schema without non-finite defaults, which JSON cannot write (inf: unlimited)."""
    if isinstance(node, dict):
        return {k: _finite_defaults(v) for k, v in node.items()
                if not (k == "default" and isinstance(v, float) and not math.isfinite(v))}
    if isinstance(node, list):
        return [_finite_defaults(v) for v in node]
    return node
