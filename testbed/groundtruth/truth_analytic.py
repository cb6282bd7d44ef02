"""``kind = "analytic"``: the flow's own curve (gamma = 0 of a boundary flow, a line of the
saddle), static (docs/design.md "Ground truth and scores")."""

from __future__ import annotations

import numpy as np

from testbed.flows.base import AnalyticCurve, Box, FlowError
from testbed.groundtruth.polylines import Segments
from testbed.groundtruth.truth import AnalyticTruth, Truth, TruthContext, TruthRecord, TruthSpec

__all__ = ["SPEC", "CurveTruth"]


class CurveTruth(Truth):
    """A static analytic curve, sampled finely for distances (error ~ kappa h^2 / 8)."""

    def __init__(self, curve: AnalyticCurve, window: Box, samples: int = 20001):
        self.curve, self.window = curve, window
        self.line = curve.polyline(samples)
        self.segments = Segments(self.line)
        closed = np.allclose(self.line[0], self.line[-1])
        self.period = float(np.sum(np.linalg.norm(np.diff(self.line, axis=0), axis=1))) \
            if closed else None

    def distance(self, t, xy):
        return self.segments.project(xy, method="tree").distance

    def side(self, t, xy):
        return np.sign(self.curve.gamma(xy))

    def arc_position(self, t, xy):
        return self.segments.project(xy, method="tree").arclength

    def polylines(self, t):
        return [self.line]

    def record(self):
        return TruthRecord(self.window, np.zeros(1), self.line[None])

    def anchor(self, point):
        c = self.segments.project(point, method="tree").point
        for _ in range(3):  # Newton steps onto gamma = 0 from the polyline's chord
            g, grad = self.curve.gamma(c), self.curve.grad(c)
            c = c - g * grad / (grad @ grad)
        grad = self.curve.grad(c)
        return c, grad / np.linalg.norm(grad)


def _build(settings: AnalyticTruth, context: TruthContext) -> CurveTruth:
    curve = context.flow.analytic_boundary(stable=True)
    if curve is None:
        raise FlowError(f"flow {context.flow_name!r} has no analytic boundary; use "
                        "kind = \"pim\"", key="truth.kind")
    return CurveTruth(curve, context.flow.domain)


SPEC = TruthSpec("analytic", AnalyticTruth, _build)
