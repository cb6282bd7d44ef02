"""Parameters of the saddle-straddle team strategy (paper Sec. III-B), validated.

Lengths are in the flow's length unit (metres in the arena, paper units in
the kinematic double gyre), times in its time unit. Scenario files set these
fields by name.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from robots.segment import SEGMENT_PATHS
from robots.straddler import SWITCHING
from robots.tracker import TRACKER_RULES

__all__ = ["StrategyParameterError", "SaddleStraddleParams"]


class StrategyParameterError(ValueError):
    """A team-strategy parameter out of its range or not among its allowed values."""


@dataclass(frozen=True)
class SaddleStraddleParams:
    """The team's settings; each field is checked when the object is built.

    d_min: straddler target distance from p_C along J_hat (p_L, p_R = p_C -/+ d_min n),
        and the lower edge of the passive band (P2, P4); > 0.
    d_max: upper edge of the passive band (P2); > d_min.
    lookahead: b, the look-ahead length of the tracker's target q_B + b u_B/||u_B|| (P3); >= 0.
    gain: k of the go-to command v = k (p - x) - u, in 1/time (P1); > 0.
    top_speed: the robots' top through-water speed; commands are scaled down to it; > 0.
    segment_points: M, the number of points q_1 = x_L ... q_M = x_R on J_t; >= 3.
    segment_path: how J_t is laid (P6): "through_tracker" (x_L -> x_C -> x_R, the PIM
        triple's segment through its interior point, so C's own sample is one of
        the q_k) or "straddlers" (the straight chord x_L -> x_R as printed, which
        misses x_C whenever C is off the chord).
    switching: straddler switching reading (P2), "hysteresis" or "memoryless".
    qb_rule: tracker rule for q_B (P6), "cosine" (normalized) or "dot" (raw dot product).
    history: h, velocity samples per robot in the interpolation, the current one
        included (P5); >= 1.
    history_period: Delta T, the minimum time between two kept samples of a robot (P5); > 0.
    filter_tau: tau of the boundary estimate's low-pass filter (P7); >= 0, 0 = unfiltered.
    arrive_tol: distance to p_i at which an active straddler counts as arrived and
        turns passive (P2 "hysteresis"); > 0. An active straddler chasing a
        target that moves with the tracker lags it by about ``lookahead``
        (the tracker's ground speed k b divided by the gain k), so below
        ``lookahead`` the automaton stays in U_A once there; the default is
        1.5 x the default lookahead.
    """

    d_min: float = 0.3
    d_max: float = 0.6
    lookahead: float = 0.1
    gain: float = 1.0
    top_speed: float = 0.3
    segment_points: int = 41
    segment_path: str = "through_tracker"
    switching: str = "hysteresis"
    qb_rule: str = "cosine"
    history: int = 1
    history_period: float = 0.1
    filter_tau: float = 1.0
    arrive_tol: float = 0.15

    def __post_init__(self) -> None:
        self._number("d_min", 0, strict=True)
        self._number("d_max", self.d_min, strict=True, low_name="d_min")
        self._number("lookahead", 0, strict=False)
        self._number("gain", 0, strict=True)
        self._number("top_speed", 0, strict=True)
        self._integer("segment_points", 3)
        self._choice("segment_path", SEGMENT_PATHS)
        self._choice("switching", SWITCHING)
        self._choice("qb_rule", TRACKER_RULES)
        self._integer("history", 1)
        self._number("history_period", 0, strict=True)
        self._number("filter_tau", 0, strict=False)
        self._number("arrive_tol", 0, strict=True)

    def _fail(self, name: str, allowed: str) -> None:
        raise StrategyParameterError(
            f"{type(self).__name__}.{name} must be {allowed} (got {getattr(self, name)!r})"
        )

    def _number(self, name: str, low: float, *, strict: bool, low_name: str = "") -> None:
        value = getattr(self, name)
        bound = f"{low_name} = {low}" if low_name else f"{low}"
        allowed = f"a finite number {'>' if strict else '>='} {bound}"
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            self._fail(name, allowed)
        if not math.isfinite(value) or value < low or (strict and value == low):
            self._fail(name, allowed)
        object.__setattr__(self, name, float(value))

    def _integer(self, name: str, low: int) -> None:
        value = getattr(self, name)
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
            self._fail(name, f"an integer >= {low}")
        object.__setattr__(self, name, int(value))

    def _choice(self, name: str, allowed: dict) -> None:
        value = getattr(self, name)
        if not isinstance(value, str) or value not in allowed:
            self._fail(name, "one of " + ", ".join(repr(k) for k in allowed))
