"""Team strategies by name, so scenarios pick one and set its parameters by field name."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

from robots.affine_tracker import build_affine
from robots.chain_strategy import ChainParams, StraddleChainStrategy
from robots.drifter import DrifterParams, build_drifter
from robots.hybrid import HybridParams, build_hybrid
from robots.normal_tracker import build_normal
from robots.paper_params import SaddleStraddleParams, StrategyParameterError
from robots.paper_strategy import SaddleStraddleStrategy
from robots.pim_tracker import LocalPimParams, build_local_pim
from robots.restoring import RestoringParams
from robots.team import TeamStrategy

__all__ = ["StrategySpec", "STRATEGIES", "make_strategy"]


@dataclass(frozen=True)
class StrategySpec:
    """A registered strategy: its parameter dataclass (frozen, validating) and its builder."""

    params: type
    build: Callable[[Any], TeamStrategy]
    summary: str


STRATEGIES: dict[str, StrategySpec] = {
    "paper": StrategySpec(
        params=SaddleStraddleParams,
        build=SaddleStraddleStrategy,
        summary="the paper's literal saddle straddle (Sec. III-B, PAPER-NOTES P1-P7)",
    ),
    "chain": StrategySpec(
        params=ChainParams,
        build=StraddleChainStrategy,
        summary="N = 2k + 1 robots: k paper triples sharing straddlers along the boundary",
    ),
    "drifter": StrategySpec(
        params=DrifterParams,
        build=build_drifter,
        summary="C drifts with the current and steers its measured kicks back (robots/drifter.py)",
    ),
    "normal": StrategySpec(
        params=RestoringParams,
        build=build_normal,
        summary="C drifts, pulled to the gradient-normal zero (robots/normal_tracker.py)",
    ),
    "affine": StrategySpec(
        params=RestoringParams,
        build=build_affine,
        summary="C drifts, pulled to a local affine fit's invariant line "
                "(robots/affine_tracker.py)",
    ),
    "local-pim": StrategySpec(
        params=LocalPimParams,
        build=build_local_pim,
        summary="C drifts, pulled to a local PIM split in an affine fit (robots/pim_tracker.py)",
    ),
    "hybrid": StrategySpec(
        params=HybridParams,
        build=build_hybrid,
        summary="drifter where the repulsion is weak, gradient-normal pull where it is strong "
                "(robots/hybrid.py)",
    ),
}
"""Strategies by the name a scenario's strategy field uses."""


def make_strategy(name: str, params: dict[str, Any] | None = None) -> TeamStrategy:
    """A fresh strategy ``name`` with ``params`` overriding its defaults field by field.

    Raises StrategyParameterError (a ValueError) for an unknown name or key,
    listing the allowed ones, and for a value out of range.
    """
    spec = STRATEGIES.get(name)
    if spec is None:
        allowed = ", ".join(repr(k) for k in STRATEGIES)
        raise StrategyParameterError(f"unknown strategy {name!r}; allowed: {allowed}")
    params = dict(params or {})
    known = [f.name for f in fields(spec.params)]
    unknown = sorted(set(params) - set(known))
    if unknown:
        raise StrategyParameterError(
            f"unknown parameter(s) {', '.join(unknown)} for strategy {name!r}; "
            f"allowed: {', '.join(known)}"
        )
    return spec.build(spec.params(**params))
