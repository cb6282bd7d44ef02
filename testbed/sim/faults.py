"""Fault episodes of robots in the arena, recorded once at their onset.

A fault is a condition that holds over consecutive control periods (a wall
contact, a robot stuck against something); it is recorded when it starts
and again only after it has cleared and started anew: a verdict instead of
a crash (docs/design.md "Faults and statuses").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from testbed.errors import UsageError
from testbed.sim.base import Fault

__all__ = ["AGROUND", "FaultLimits", "EpisodeTracker", "Grounding", "StuckDetector", "all_inside"]

AGROUND = "aground"
"""The fault of a robot that reached a no-go cell, where the flow has no value."""


@dataclass(frozen=True)
class FaultLimits:
    """Thresholds of the arena's fault checks.

    tip_angle: tilt of the body's up axis from vertical (rad) that counts
    as tipped. A robot is stuck when for ``stuck_time`` (s) its wheels were
    commanded at a rim speed of at least ``stuck_min_speed`` (m/s) but its
    body moved (|dx| + |dtheta| track / 2 per second) at less than
    ``stuck_ratio`` of that.
    """

    tip_angle: float = math.radians(30.0)
    stuck_time: float = 1.0
    stuck_min_speed: float = 0.02
    stuck_ratio: float = 0.2

    def __post_init__(self) -> None:
        checks = {
            "tip_angle": 0 < self.tip_angle < math.pi,
            "stuck_time": self.stuck_time > 0,
            "stuck_min_speed": self.stuck_min_speed > 0,
            "stuck_ratio": 0 < self.stuck_ratio < 1,
        }
        allowed = {"tip_angle": "in (0, pi)", "stuck_ratio": "in (0, 1)"}
        for key, ok in checks.items():
            if not ok:
                raise UsageError(
                    f"FaultLimits.{key} = {getattr(self, key)!r}: must be {allowed.get(key, '> 0')}"
                )


def all_inside(box, xy: np.ndarray) -> bool:
    """Whether every point of ``xy`` (N, 2) lies in ``box`` (a ``Box``, edges included); False
    for a NaN. The per-period checks' shortcut: when it holds, ``box.contains`` is all True
    and no robot lacks a value, so there is nothing to record (in a Python loop: on a handful
    of robots ten times faster than numpy's elementwise calls)."""
    xmin, xmax, ymin, ymax = box.xmin, box.xmax, box.ymin, box.ymax
    for x, y in xy.tolist():
        if not (xmin <= x <= xmax and ymin <= y <= ymax):
            return False
    return True


class EpisodeTracker:
    """Turns per-period conditions of ``n`` robots into onset-only ``Fault`` records."""

    def __init__(self, n: int) -> None:
        self.n = n
        self._active: dict[str, np.ndarray] = {}

    def reset(self) -> None:
        self._active.clear()

    def observe(self, t: float, kind: str, condition: np.ndarray,
                detail: Callable[[int], str] | None = None) -> list[Fault]:
        """Faults for the robots where ``condition`` (n,) became true at time ``t``.

        ``detail(i)`` describes robot i's fault; it is called for onsets only.
        """
        condition = np.array(condition, dtype=bool)  # a copy: it becomes the active set
        before = self._active.pop(kind, None)  # kept only while some robot is in an episode
        if not condition.any():  # the common case: no episode now, so no onset
            return []
        self._active[kind] = condition
        onset = np.flatnonzero(condition if before is None else condition & ~before)
        return [Fault(t, int(i), kind, detail(int(i)) if detail else "") for i in onset]


class StuckDetector:
    """Per-robot timers of 'commanded to move but not moving' (see ``FaultLimits``)."""

    def __init__(self, n: int, limits: FaultLimits) -> None:
        self.limits = limits
        self.timer = np.zeros(n)

    def reset(self) -> None:
        self.timer[:] = 0.0

    def update(self, commanded: np.ndarray, moved: np.ndarray, dt: float) -> np.ndarray:
        """(n,) True where the robot has been stuck for ``stuck_time``.

        commanded, moved: (n,) mean commanded rim speed and achieved body
        speed (m/s) over the last ``dt`` seconds.
        """
        lim = self.limits
        stalled = (commanded >= lim.stuck_min_speed) & (moved < lim.stuck_ratio * commanded)
        self.timer = np.where(stalled, self.timer + dt, 0.0)
        # a tolerance so that stuck_time = k * dt trips after exactly k periods
        return self.timer >= lim.stuck_time - 1e-9 * dt


class Grounding:
    """Robots aground: a robot that reaches a no-go cell, where the flow has no value (a
    gridded flow's NaN cells: land, masked PIV vectors; ``testbed.flows.gridded``), stops there
    for the rest of the run (``stopped``), its ``aground`` fault recorded once. The backends
    decide where a robot is held (docs/design.md "Faults and statuses")."""

    def __init__(self, n: int) -> None:
        self.stopped = np.zeros(n, dtype=bool)
        self.any_stopped = False
        """Whether any robot is aground: the backends skip holding nobody."""

    def reset(self) -> None:
        self.stopped[:] = False
        self.any_stopped = False

    def observe(self, t: float, no_value: np.ndarray, xy: np.ndarray) -> list[Fault]:
        """Faults for the robots not yet aground where ``no_value`` (n,) holds at time ``t``,
        stopped at ``xy`` (n, 2) from now on."""
        onset = np.flatnonzero(np.asarray(no_value, dtype=bool) & ~self.stopped)
        self.stopped[onset] = True
        self.any_stopped = self.any_stopped or onset.size > 0
        return [Fault(t, int(i), AGROUND, f"reached a no-go cell (the flow has no value there); "
                                          f"stopped at ({xy[i, 0]:.3g}, {xy[i, 1]:.3g})")
                for i in onset]
