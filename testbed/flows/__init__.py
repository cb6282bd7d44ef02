"""The flow library: the virtual currents of the testbed and their exact boundaries.

``make_flow(slug, **params)`` builds a registered flow from its parameters;
``FLOWS`` maps slugs to classes; ``flow_parameters(slug)`` lists a flow's
parameters and defaults (None marks a required one). Wrappers
(``ScaledFlow``, ``TimeReversed``) and ``BoundaryFlow`` take flows and curves,
not CLI parameters, so they are not in the registry.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from testbed.flows._kernels import KernelFlow
from testbed.flows.base import AnalyticCurve, Box, CompiledFlow, Flow, FlowError
from testbed.flows.boundary import (
    BoundaryFlow,
    BoundaryParams,
    SineFlow,
    SineParams,
    StarFlow,
    StarParams,
)
from testbed.flows.curves import LineCurve, SineCurve, StarCurve
from testbed.flows.gridded import EXTRAPOLATE, GriddedFlow, GriddedParams, sample_grid
from testbed.flows.gyres import (
    DoubleGyreFlow,
    DoubleGyreParams,
    WindDoubleGyreFlow,
    WindDoubleGyreParams,
)
from testbed.flows.saddle import ARENA, SaddleFlow, SaddleParams
from testbed.flows.transforms import ArenaTransform, MappedCurve, ScaledFlow, TimeReversed
from testbed.validation import Origins, build

__all__ = [
    "ARENA",
    "EXTRAPOLATE",
    "FLOWS",
    "AnalyticCurve",
    "ArenaTransform",
    "BoundaryFlow",
    "BoundaryParams",
    "Box",
    "CompiledFlow",
    "DoubleGyreFlow",
    "DoubleGyreParams",
    "Flow",
    "FlowError",
    "GriddedFlow",
    "GriddedParams",
    "KernelFlow",
    "LineCurve",
    "MappedCurve",
    "SaddleFlow",
    "SaddleParams",
    "ScaledFlow",
    "SineCurve",
    "SineFlow",
    "SineParams",
    "StarCurve",
    "StarFlow",
    "StarParams",
    "TimeReversed",
    "WindDoubleGyreFlow",
    "WindDoubleGyreParams",
    "flow_parameters",
    "make_flow",
    "sample_grid",
]

FLOWS: dict[str, type[Flow]] = {
    cls.slug: cls
    for cls in (SaddleFlow, SineFlow, StarFlow, WindDoubleGyreFlow, DoubleGyreFlow, GriddedFlow)
}


def _flow_class(slug: str) -> type[Flow]:
    try:
        return FLOWS[slug]
    except (KeyError, TypeError):
        raise FlowError(f"unknown flow {slug!r}; allowed: {', '.join(FLOWS)}") from None


def flow_parameters(slug: str) -> dict[str, Any]:
    """Parameter name -> default of a registered flow (None for a required parameter)."""
    return {
        f.name: None if f.default is dataclasses.MISSING else f.default
        for f in dataclasses.fields(_flow_class(slug).Params)
    }


def make_flow(slug: str, **params: Any) -> Flow:
    """The registered flow ``slug`` with ``params`` overriding its defaults.

    Parameters are validated by their declared constraints (``testbed.validation``); an unknown
    slug or parameter, a missing required one or a bad value raises UsageError naming it and
    what is allowed.
    """
    cls = _flow_class(slug)
    return cls(build(cls.Params, params, "", Origins(f"flow {slug!r}")))
