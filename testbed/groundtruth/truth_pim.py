"""``kind = "pim"``: the stable manifold of a possibly time-dependent flow from the PIM-triple
procedure, recomputed every ``every`` time units inside a region D (docs/design.md "Ground
truth and scores")."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from testbed.flows.base import Box, Flow, FlowError
from testbed.groundtruth.manifold import manifold
from testbed.groundtruth.pim import PimError
from testbed.groundtruth.polylines import hausdorff, side_of_polyline
from testbed.groundtruth.truth import TracedTruth, TruthContext, TruthSpec
from testbed.groundtruth.truth_curve import PolylineTruth, _common_vertices, _right_normal

__all__ = ["SPEC", "ManifoldTruth", "PimTruth"]


@dataclass(frozen=True, kw_only=True)
class PimTruth(TracedTruth):
    """``kind = "pim"``: the manifold of the PIM-triple procedure (``TracedTruth``), traced along
    the curve, with escape times capped at ``horizon``; its point spacing starts at D's height /
    (``levels`` - 1) and is halved until the polyline is within ``accuracy`` d_min of a converged
    one (``testbed.groundtruth.ManifoldTruth``); ``levels`` at most 200 (the shipped truths
    use at most 15; every level is a point traced at every recomputation)."""

    kind: str = "pim"
    levels: int = field(default=15, metadata={"ge": 2, "le": 200})
    accuracy: float = field(default=0.01, metadata={"gt": 0})


class ManifoldTruth(PolylineTruth):
    """The PIM-triple stable manifold of a possibly time-dependent flow inside a region D.

    At times 0, every, 2 every, ... the manifold at that time is traced by PIM continuation
    (``testbed.groundtruth.manifold``, escape times capped at ``horizon``) from a segment of
    half-width ``half_width`` across it: at t = 0 the horizontal one centred on ``start``, later
    the one along the normal of the previous time's manifold at its point nearest ``start``
    (the manifold moves: docs/design.md "Ground truth and scores"). Ordered along the curve,
    it may be a closed loop or fold back across a height. Between those times the manifold is
    interpolated linearly, each time's polyline resampled to a common number of vertices by arc
    length. Beyond its ends, where D's edge cuts it, the side is that of the end segments'
    lines extended (the manifold goes on outside D).

    Resolution, the check: points are at most D's height / (``levels`` - 1) apart, closer where
    the manifold bends, so that each chord stays within a tolerance of its arc
    (``manifold``'s ``chord``). Starting from ``accuracy`` d_min, the tolerance is halved until
    two successive tracings at t = 0 lie within ``accuracy`` d_min of each other (Hausdorff
    distance over the part both cover, ``curves.hausdorff``); the finer of the two is kept and
    its tolerance used at every time. The chord error falls as h^2, so the kept polyline is
    within about ``accuracy`` / 3 d_min of the converged one. ``chord`` and ``converged_by``
    (that last Hausdorff distance) say what the check found.
    """

    HALVINGS = 6
    """The most halvings of the chord tolerance before the resolution check gives up."""

    def __init__(self, flow: Flow, region: Box, start, half_width: float, every: float,
                 duration: float, horizon: float, levels: int, window: Box, d_min: float,
                 accuracy: float = 0.01):
        self.every = every
        start = np.asarray(start, dtype=float)
        options = {"t_max": horizon, "tol": 1e-6 * region.width,
                   "spacing": region.height / (levels - 1)}
        self.chord, self.converged_by, first = self._resolve(flow, region, start, half_width,
                                                             accuracy * d_min, options)
        options["chord"] = self.chord
        times = every * np.arange(int(np.ceil(duration / every)) + 1)
        lines = [first]
        for t in times[1:]:
            point, normal = _right_normal(lines[-1], start)
            seg = np.stack([point - half_width * normal, point + half_width * normal])
            lines.append(self._trace(flow, seg, region, float(t), options))
        points, closed = _common_vertices(lines, options["spacing"] / 16)
        super().__init__(window, times, points, closed, extend=True)

    @staticmethod
    def _trace(flow, segment, region, t, options) -> np.ndarray:
        """(n, 2) the manifold at ``t`` through ``segment``, its second end on its right."""
        try:
            lines = manifold(flow, segment, region, t, **options)
        except PimError as err:
            raise FlowError(f"the PIM truth found no manifold across the segment "
                            f"{np.round(segment, 6).tolist()} at t = {t:g}: {err}") from None
        line = lines[0]
        if len(line) < 2:
            raise FlowError(f"the PIM truth found fewer than 2 manifold points inside {region} "
                            f"at t = {t:g}; widen the region or half_width")
        return line[::-1].copy() if side_of_polyline(line, segment[1]) > 0 else line

    @classmethod
    def _resolve(cls, flow, region, start, half_width, tolerance, options):
        """The chord tolerance that passes the resolution check (class docstring), the
        Hausdorff distance of its tracing to the coarser one, and that tracing (at t = 0)."""
        segment = np.stack([start - [half_width, 0.0], start + [half_width, 0.0]])
        chord = tolerance
        coarse = cls._trace(flow, segment, region, 0.0, {**options, "chord": chord})
        for _ in range(cls.HALVINGS):
            fine = cls._trace(flow, segment, region, 0.0, {**options, "chord": chord / 2})
            gap = hausdorff(coarse, fine, common=True)
            if gap < tolerance:
                return chord / 2, gap, fine
            coarse, chord = fine, chord / 2
        raise FlowError(f"the PIM truth did not converge to {tolerance:g} (accuracy x d_min) "
                        f"in {cls.HALVINGS} halvings of its chord tolerance: successive "
                        f"tracings at {chord:g} are {gap:g} apart; raise truth.levels")


def _build(settings: PimTruth, context: TruthContext) -> ManifoldTruth:
    try:
        return ManifoldTruth(context.flow, Box(*settings.region), context.start,
                             settings.half_width, settings.every, context.duration,
                             settings.horizon, settings.levels, context.flow.domain,
                             context.d_min, settings.accuracy)
    except FlowError as err:
        raise FlowError(err.reason, table="truth") from None


SPEC = TruthSpec("pim", PimTruth, _build, shared=True)
