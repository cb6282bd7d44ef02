"""Tracker "paper": the paper's literal rule (Sec. III-B, eqs. 3-4, read per
docs/paper-readings.md P3, P4, P5, P6).

Each period C lays J_t from its left straddler to its right one (through x_C or straight,
``segment_path``), interpolates its triple's samples on the M points by IDW (P5), picks
(q_B, u_B) by its q_B rule (P6) and steers to p_C = q_B + b u_B / ||u_B|| (P3) with the go-to
command (P1). p_C is the midpoint of J_hat, whose normal n is C's measured flow turned by 90
degrees and oriented from left to right (P4).

Laid through C, J_t holds C's own sample, so the cosine rule returns q_B = x_C: C follows its
own flow direction and nothing pulls it back to the boundary (docs/paper-readings.md "What the
literal tracker can and cannot do").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from robots.estimators.idw import idw_interpolate
from robots.team.goto import goto_velocity
from robots.team.segment import SEGMENT_PATHS, lookahead_target, projected_normal
from robots.team.settings import TeamSettings
from robots.team.tracker import Tracker, TrackerCommand, TrackerSpec, TripleView

__all__ = ["PaperSettings", "PaperTracker", "QB_RULES", "select_q_b", "SPEC"]


@dataclass(frozen=True)
class PaperSettings:
    """The paper tracker's settings.

    lookahead: b, the look-ahead length of C's target q_B + b u_B / ||u_B|| (P3), in the flow's
        length unit; >= 0.
    segment_points: M, the points q_1 = x_L ... q_M = x_R on J_t (P5, P6); >= 3.
    segment_path: how J_t is laid (docs/paper-readings.md "The segment J_t"): "through_tracker"
        (x_L -> x_C -> x_R, the PIM triple's segment through its interior point, so C's own
        sample is one of the q_k) or "straddlers" (the straight chord x_L -> x_R as printed,
        which misses x_C whenever C is off the chord).
    qb_rule: how q_B is picked (P6): "cosine" (the normalized dot product) or "dot" (the raw
        dot product u(q_k)^T u_C as printed, which favours faster aligned flow).
    """

    lookahead: float = field(default=0.1, metadata={"ge": 0})
    segment_points: int = field(default=41, metadata={"ge": 3})
    segment_path: Literal["through_tracker", "straddlers"] = "through_tracker"
    qb_rule: Literal["cosine", "dot"] = "cosine"


_TINY = np.finfo(float).tiny


def _cosine(segment_flow: np.ndarray, u_c: np.ndarray) -> np.ndarray:
    """P6 normalized; a point with no interpolated flow scores 0."""
    speed = np.hypot(segment_flow[..., 0], segment_flow[..., 1])
    score = _dot(segment_flow, u_c)
    score /= np.maximum(speed, _TINY, out=speed)
    return score


def _dot(segment_flow: np.ndarray, u_c: np.ndarray) -> np.ndarray:
    """P6 as printed."""
    return (segment_flow @ u_c[..., None])[..., 0]


QB_RULES: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    "cosine": _cosine,
    "dot": _dot,
}
"""The score (..., M) of each interpolated flow (..., M, 2) against C's flow u_C (..., 2), by
``qb_rule``."""


def select_q_b(segment: np.ndarray, segment_flow: np.ndarray, x_c: np.ndarray, u_c: np.ndarray,
               rule: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(q_B, u_B), each (2,), of each of K trackers: the point of its segment (``segment``
    (K, M, 2)) whose interpolated flow (``segment_flow``, the same shape) best matches its u_C
    (``u_c`` (K, 2)) by ``rule`` (a name of ``QB_RULES``), and that flow (P6). Where C measures
    no flow every score ties and the rule has no answer; C then holds its position
    (q_B = x_C, u_B = 0)."""
    best = QB_RULES[rule](segment_flow, u_c).argmax(axis=-1).tolist()
    return [(segment[k, b], segment_flow[k, b]) if any(u) else (x_c[k].copy(), np.zeros(2))
            for k, (b, u) in enumerate(zip(best, u_c.tolist(), strict=True))]  # NaN is flow


def _stacked(arrays: list[np.ndarray]) -> np.ndarray:
    """``arrays`` along a new leading axis: one as a view (a tracker alone), more as a copy."""
    return arrays[0][None] if len(arrays) == 1 else np.array(arrays)


class PaperTracker(Tracker):
    """C steers to q_B + b u_B / ||u_B|| on J_t (P3, P6); J_hat is normal to C's flow (P4).

    Trackers whose segments have the same points and path, rule and buffer depth (their
    ``batch_key``) lay, interpolate and score their segments as one array (``command_batch``);
    one alone is a batch of one."""

    def __init__(self, settings: PaperSettings, team: TeamSettings) -> None:
        self.settings, self.team = settings, team
        # what the shared arrays depend on: the segment's points and path, the rule, and the
        # samples per robot; the look-ahead and the gain are each tracker's own
        self.batch_key = (settings.segment_points, settings.segment_path, settings.qb_rule,
                          team.history)
        self._lay = SEGMENT_PATHS[settings.segment_path](settings.segment_points)
        self.q_b = np.full(2, np.nan)
        """The last period's q_B on J_t."""

    def command(self, view: TripleView) -> TrackerCommand:
        return self.command_batch([self], [view])[0]

    @classmethod
    def command_batch(cls, trackers: Sequence[PaperTracker], views: Sequence[TripleView]
                      ) -> list[TrackerCommand]:
        """J_t laid, its flow interpolated by IDW (P5) and q_B picked (P6) for all ``trackers``
        along one leading axis; then each steers to its p_C (P3, P4)."""
        first = trackers[0]
        position = _stacked([view.position for view in views])
        x_l, x_c, x_r = position[:, 0], position[:, 1], position[:, 2]
        u_c = _stacked([view.flow[1] for view in views])
        segment = first._lay(x_l, x_c, x_r)
        segment_flow = idw_interpolate(segment, _stacked([v.sample_position for v in views]),
                                       _stacked([v.sample_flow for v in views]))
        picked = select_q_b(segment, segment_flow, x_c, u_c, first.settings.qb_rule)
        return [tracker._steer(view, q_b, u_b)
                for tracker, view, (q_b, u_b) in zip(trackers, views, picked, strict=True)]

    def _steer(self, view: TripleView, q_b: np.ndarray, u_b: np.ndarray) -> TrackerCommand:
        """C's command from its (q_B, u_B): to p_C (P3), J_hat normal to C's flow (P4)."""
        p_c = lookahead_target(q_b, u_b, self.settings.lookahead)
        self.q_b = q_b
        x_l, x_c, x_r = view.position
        u_c = view.flow[1]
        return TrackerCommand(goto_velocity(p_c, x_c, u_c, self.team.gain), p_c,
                              projected_normal(u_c, x_l, x_r))


SPEC = TrackerSpec(PaperSettings, PaperTracker,
                   "the paper's literal rule: q_B on J_t by IDW and the cosine or dot rule, "
                   "look-ahead b (Sec. III-B, docs/paper-readings.md P3-P6)")
