"""Tracker rules: how robot C picks q_B on the straddle segment (paper Sec. III-B, P6).

A rule sees the discretized segment J_t, the flow interpolated on it and the
team's sample buffer, and returns (q_B, u_B). Strategies take any rule, so a
better tracker replaces the paper's one without touching the straddlers.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from robots.estimators.history import SampleHistory

__all__ = ["TrackerRule", "AlignmentRule", "CosineRule", "DotRule", "TRACKER_RULES"]


class TrackerRule(ABC):
    """Chooses the segment point the tracker steers by."""

    @abstractmethod
    def select(
        self,
        segment: np.ndarray,
        segment_flow: np.ndarray,
        samples: SampleHistory,
        tracker: int,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(q_B, u_B), each (2,), from ``segment`` (M, 2) and ``segment_flow`` (M, 2).

        ``samples`` is the team's buffer (read only); ``tracker`` is C's
        index in it, so ``samples.position[0, tracker]`` and
        ``samples.flow[0, tracker]`` are C's newest position and flow.
        """


class AlignmentRule(TrackerRule):
    """q_B = argmax_k score(u(q_k), u_C) (P6); u_B = u(q_B).

    Where C measures no flow every score ties and the rule has no answer;
    the tracker then holds its position (q_B = x_C, u_B = 0).
    """

    @abstractmethod
    def score(self, segment_flow: np.ndarray, u_c: np.ndarray) -> np.ndarray:
        """(M,) how well each interpolated flow matches C's flow."""

    def select(self, segment, segment_flow, samples, tracker):
        u_c = samples.flow[0, tracker]
        if not u_c.any():
            return samples.position[0, tracker].copy(), np.zeros(2)
        best = int(self.score(segment_flow, u_c).argmax())
        return segment[best], segment_flow[best]


class CosineRule(AlignmentRule):
    """P6 normalized: the cosine of the angle between u(q_k) and u_C.

    IDW reproduces C's own sample where the segment passes through C, so
    there this rule returns q_B = x_C (PAPER-NOTES, "What the literal tracker
    can and cannot do"). A point with no interpolated flow scores 0.
    """

    def score(self, segment_flow, u_c):
        speed = np.hypot(segment_flow[:, 0], segment_flow[:, 1])
        return (segment_flow @ u_c) / np.maximum(speed, np.finfo(float).tiny)


class DotRule(AlignmentRule):
    """P6 as printed: the raw dot product u(q_k)^T u_C; favours faster aligned flow."""

    def score(self, segment_flow, u_c):
        return segment_flow @ u_c


TRACKER_RULES: dict[str, type[TrackerRule]] = {"cosine": CosineRule, "dot": DotRule}
"""Rules by the name a scenario's ``qb_rule`` field uses."""
