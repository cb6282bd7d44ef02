"""``kind = "ftle-ridge"``: the flow's own FTLE ridge near the team, for data with no other
truth (docs/design.md "Ground truth and scores")."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from testbed.flows.base import Box, Flow, FlowError
from testbed.groundtruth.crest import crest
from testbed.groundtruth.ftle import Grid, ftle_series
from testbed.groundtruth.truth import TracedTruth, TruthContext, TruthSpec
from testbed.groundtruth.truth_curve import PolylineTruth, _common_vertices, _right_normal

__all__ = ["SPEC", "FtleRidgeTruth", "RidgeTruth"]


@dataclass(frozen=True, kw_only=True)
class FtleRidgeTruth(TracedTruth):
    """``kind = "ftle-ridge"``: the crest of the forward FTLE field over ``horizon``
    (``TracedTruth``) on a grid of ``nodes`` along the longer side of ``region``
    (``testbed.groundtruth.RidgeTruth``), at most 2000 (the side of the largest field
    ``testbed ftle --grid`` computes, 2000 x 2000 nodes)."""

    kind: str = "ftle-ridge"
    nodes: int = field(default=161, metadata={"ge": 3, "le": 2000})


class RidgeTruth(PolylineTruth):
    """The flow's own FTLE ridge near the team (``kind = "ftle-ridge"``), for data with no other
    truth: at times 0, every, 2 every, ... the forward FTLE field over ``horizon`` (the stable
    manifold's analogue, the unstable one's on the time-reversed flow; ``groundtruth.ftle.
    ftle_series``, which computes a steady flow's field once) on a grid of ``nodes`` along the
    longer side of ``region``, and its crest
    line (``groundtruth.crest``) through a segment of half-width ``half_width`` across it: at
    t = 0 the horizontal one centred on ``start``, later the one along the normal of the
    previous time's ridge at its point nearest ``start``. Interpolated in time as
    ``ManifoldTruth``; no side past the ridge's ends. An FTLE ridge is as sharp as its grid: it
    lies within about one grid spacing of the manifold
    (tests/testbed/groundtruth/test_truth_kinds.py).
    """

    def __init__(self, flow: Flow, region: Box, start, half_width: float, every: float,
                 duration: float, horizon: float, nodes: int, window: Box):
        self.every, self.grid = every, Grid.covering(region, nodes)
        start = np.asarray(start, dtype=float)
        times = every * np.arange(int(np.ceil(duration / every)) + 1)
        lines, normal, point = [], np.array([1.0, 0.0]), start
        x, y = self.grid.x, self.grid.y
        for t, ftle_field in zip(times, ftle_series(flow, self.grid, times, horizon), strict=True):
            seg = np.stack([point - half_width * normal, point + half_width * normal])
            try:
                line = crest(ftle_field, x, y, seg)
            except FlowError as err:
                raise FlowError(f"the FTLE-ridge truth at t = {t:g}: {err}") from None
            if len(line) < 2:
                raise FlowError(f"the FTLE-ridge truth at t = {t:g}: the ridge through "
                                f"{np.round(seg, 6).tolist()} is a single point")
            lines.append(line)
            point, normal = _right_normal(line, start)
        points, closed = _common_vertices(lines, 0.25 * float(x[1] - x[0]))
        super().__init__(window, times, points, closed)


def _build(settings: FtleRidgeTruth, context: TruthContext) -> RidgeTruth:
    try:
        return RidgeTruth(context.flow, Box(*settings.region), context.start,
                          settings.half_width, settings.every, context.duration,
                          settings.horizon, settings.nodes, context.flow.domain)
    except FlowError as err:
        raise FlowError(err.reason, table="truth") from None


SPEC = TruthSpec("ftle-ridge", FtleRidgeTruth, _build, shared=True)
