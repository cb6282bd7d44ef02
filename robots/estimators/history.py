"""The team's buffer of velocity samples, keyed on their time stamps (docs/paper-readings.md
P5).

Samples arrive over a radio, so a robot's latest sample may be old, repeated
or missing. The buffer keeps, per robot, its newest sample (slot 0) and up to
h - 1 earlier ones spaced at least Delta T apart, all exactly as measured:
the position where the velocity was taken, the velocity and the stamp. A
sample replaces the current one only when its stamp is newer and it is
finite; nothing is extrapolated to the present.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PERIOD_SLACK", "SampleHistory"]

PERIOD_SLACK = 1e-9
"""Relative slack on Delta T, so that stamps a float rounding short of a
multiple of the control period still count as one period apart."""


class SampleHistory:
    """Fixed-size sample buffer of ``depth`` = h slots for ``robots`` = N robots.

    ``position``, ``flow``: (h, N, 2); ``stamp``: (h, N); slot 0 holds each
    robot's newest sample, slots 1.. the history, newest first. Unfilled
    slots have an infinite position, zero flow and stamp -inf, so that the
    inverse-distance weights give them weight 0 (see ``idw_interpolate``).
    """

    def __init__(self, robots: int, depth: int, period: float) -> None:
        if depth < 1:
            raise ValueError(f"history depth must be >= 1 (got {depth})")
        if not period > 0.0:
            raise ValueError(f"history period must be > 0 (got {period})")
        self.robots = robots
        self.depth = depth
        self._min_gap = period * (1.0 - PERIOD_SLACK)
        self.position = np.full((depth, robots, 2), np.inf)
        self.flow = np.zeros((depth, robots, 2))
        self.stamp = np.full((depth, robots), -np.inf)
        self.sample_position = self.position.reshape(-1, 2)
        self.sample_flow = self.flow.reshape(-1, 2)
        self._heard_all = False

    @property
    def filled(self) -> bool:
        """True once every robot has delivered at least one sample."""
        return bool(np.isfinite(self.stamp[0]).all())

    def update(self, position: np.ndarray, flow: np.ndarray, stamp: np.ndarray) -> np.ndarray:
        """Take in the latest (N, 2), (N, 2), (N,) samples; return the (N,) mask of new ones."""
        # A sum is finite only if all its terms are, so one test covers the sample; each
        # robot's (x + y) + (u + v) + stamp, summed column by column.
        total = position[:, 0] + position[:, 1]
        total += flow[:, 0] + flow[:, 1]
        total += stamp
        fresh = np.isfinite(total)
        fresh &= stamp > self.stamp[0]
        everyone = all(fresh.tolist())
        if self.depth > 1:
            # Written as a sum so that empty slots (-inf) compare without NaN.
            shift = fresh & (self.stamp[0] >= self.stamp[1] + self._min_gap)
            if shift.all():
                self._push(slice(None))
            elif shift.any():
                self._push(shift)
        if everyone:
            self.position[0] = position
            self.flow[0] = flow
            self.stamp[0] = stamp
        else:
            self.position[0, fresh] = position[fresh]
            self.flow[0, fresh] = flow[fresh]
            self.stamp[0, fresh] = stamp[fresh]
        return fresh

    def receive(self, position: np.ndarray, flow: np.ndarray, stamp: np.ndarray) -> np.ndarray:
        """``update``, for a strategy that needs every robot's sample: ValueError naming
        the robots that have not delivered a finite sample yet."""
        fresh = self.update(position, flow, stamp)
        if not self._heard_all:
            self._heard_all = self.filled
            if not self._heard_all:
                missing = np.flatnonzero(~np.isfinite(self.stamp[0])).tolist()
                raise ValueError(f"no finite sample received yet from robots {missing}")
        return fresh

    def _push(self, robots: slice | np.ndarray) -> None:
        """Move the chosen robots' samples one slot down, dropping the oldest."""
        self.position[1:, robots] = self.position[:-1, robots]
        self.flow[1:, robots] = self.flow[:-1, robots]
        self.stamp[1:, robots] = self.stamp[:-1, robots]
