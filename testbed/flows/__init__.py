"""The flow library: the virtual currents of the testbed and their exact boundaries.

``make_flow(slug, **params)`` builds a registered flow from its parameters;
``FLOWS`` is the registry of flows by slug (docs/design.md "Registries": a flow class is
registered as a ``Spec`` of its slug, its ``Params`` and itself; a flow from another package
under the entry point group ``lcs_testbed.flows``); ``flow_parameters(slug)`` lists a flow's
parameters and defaults (None marks a required one). Wrappers
(``ScaledFlow``, ``TimeReversed``) and ``BoundaryFlow`` take flows and curves,
not CLI parameters, so they are not in the registry.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from testbed.errors import UsageError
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
from testbed.registry import Registry, Spec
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
    "flow_spec",
    "make_flow",
    "sample_grid",
]

FLOWS: Registry[Spec] = Registry("flow", "lcs_testbed.flows")
"""The flows, by the slug a scenario's ``flow.slug`` uses: each ``Spec(slug, Params, class)``."""


def flow_spec(cls: type[Flow]) -> Spec:
    """The spec of flow class ``cls``: its slug, its ``Params`` and the class that builds it."""
    return Spec(cls.slug, cls.Params, cls)


FLOWS.register(flow_spec(SaddleFlow))
FLOWS.register(flow_spec(SineFlow))
FLOWS.register(flow_spec(StarFlow))
FLOWS.register(flow_spec(WindDoubleGyreFlow))
FLOWS.register(flow_spec(DoubleGyreFlow))
FLOWS.register(flow_spec(GriddedFlow))


def _flow_class(slug: str) -> type[Flow]:
    try:
        return FLOWS.get(slug).build
    except UsageError as err:
        raise FlowError(str(err)) from None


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
