"""Stream-function odometry: the stream function psi, relative to a start, integrated onboard
from measured flow and measured displacement (docs/trackers.md "psi-odometry").

In a steady incompressible flow u = -psi_y, v = psi_x, so along any path

    d psi = v dx - u dy = cross(dx, u),

and a robot that integrates it along its own path, by the trapezoid rule on its two samples
of each period, knows psi at its position relative to where it started; on a steady linear
(affine, divergence-free) flow the trapezoid rule is exact. A robot that drifts with the
current gains nothing (cross(u dt, u) = 0): psi is constant along streamlines. A neighbour's
psi follows from the same integral across the formation (``across``).

Where the flow is not divergence-free (the paper's boundary flows, P10) the integral is the
flux across the path, not a potential: holding it constant means following a streamline of
the total flow, which leaves a repelling boundary at its repulsion rate; the tracker corrects
for that (``robots.trackers.psi_odometry``). A time-dependent flow has no psi constant along
particle paths at all.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cross", "increment", "drift_time", "across", "level_point"]


def cross(a: np.ndarray, b: np.ndarray) -> float:
    """a_x b_y - a_y b_x of two (2,) vectors."""
    return float(a[0] * b[1] - a[1] * b[0])


def increment(x0: np.ndarray, u0: np.ndarray, x1: np.ndarray, u1: np.ndarray) -> float:
    """d psi from sample (x0, u0) to sample (x1, u1): cross(x1 - x0, (u0 + u1) / 2), the
    trapezoid rule of v dx - u dy along the straight step (exact for affine u)."""
    return 0.5 * cross(x1 - x0, u0 + u1)


def drift_time(x0: np.ndarray, u0: np.ndarray, x1: np.ndarray, u1: np.ndarray) -> float | None:
    """The time a drifter takes for the step from x0 to x1 along the mean flow u = (u0 + u1) / 2:
    (x1 - x0) . u / |u|^2, negative against the flow; None where u = 0. In a divergent flow the
    flux between a streamline and a point grows by div u times it (docs/trackers.md "A chain that
    loses a robot"), which for a point drifting with the current is the step's duration."""
    u = 0.5 * (u0 + u1)
    speed2 = float(u @ u)
    return float((x1 - x0) @ u) / speed2 if speed2 > 0.0 else None


def across(position: np.ndarray, flow: np.ndarray) -> np.ndarray:
    """(3,) psi at the samples (3, 2) of left, C, right relative to C's, each by the
    trapezoid integral along the straight line from C (``increment``)."""
    return np.array([increment(position[1], flow[1], position[0], flow[0]), 0.0,
                     increment(position[1], flow[1], position[2], flow[2])])


def level_point(position: np.ndarray, psi: np.ndarray, level: float) -> np.ndarray | None:
    """(2,) the point of the polyline left-C-right where psi, linear on each leg, equals
    ``level``: on the leg whose crossing is nearest C; where ``level`` lies outside the values
    psi takes there, the point whose psi is nearest it, C included (C itself where both legs read
    psi on one side and ``level`` lies on the other: a round-off away from C's value is no pull,
    docs/trackers.md "Why every tracker loses the held-out chain star0"); None where psi does
    not change along the polyline (a stagnation point)."""
    best: tuple[float, np.ndarray] | None = None
    for end in (0, 2):
        rise, need = psi[end] - psi[1], level - psi[1]
        if (0.0 <= need <= rise) if rise > 0.0 else (rise <= need <= 0.0 and rise < 0.0):
            share = need / rise
            point = position[1] + share * (position[end] - position[1])
            if best is None or share < best[0]:
                best = (share, point)
    if best is not None:
        return best[1]
    if psi[0] == psi[1] == psi[2]:
        return None
    nearest = min((1, 0, 2), key=lambda place: abs(psi[place] - level))
    return position[nearest].copy()
