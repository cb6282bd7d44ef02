"""A local PIM: bisect the straddle segment for the point whose neighbours part
(docs/trackers.md "local-pim").

The paper finds B_S with PIM triples (Sec. III-A): points of a segment across
the boundary escape to opposite sides, and bisection keeps the pair that
does. Onboard there is no global flow to escape through, only a local model,
so the side a virtual particle goes to is the sign of its displacement along
the segment, from L (negative) toward R (positive), after a short ``horizon``
in the model. On a straight, unsheared boundary the displacement of a point at
offset n is n (e^(lam T) - 1) and the split point is the boundary for any
horizon; in a linear saddle it converges to the stable manifold as e^(-lam T)
for a segment that crosses it obliquely. Through an affine model fitted to
local samples the split inherits the model's straight-boundary bias (about
kappa / mu^2, docs/paper-readings.md "What local samples can and cannot tell"), and the
along-track drift over the horizon adds a curvature term that grows with it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["split_point"]

FlowMap = Callable[[np.ndarray, float], np.ndarray]


def split_point(flow_map: FlowMap, left: np.ndarray, right: np.ndarray, horizon: float,
                tol: float, grid: int = 17) -> tuple[float, np.ndarray] | None:
    """(fraction, point) on the segment left -> right where the virtual particles split.

    ``flow_map(points (K, 2), horizon) -> (K, 2)`` carries particles through
    the local model. The displacement along the segment is scanned on ``grid``
    seeds in one call, then the first sign change from L's side to R's is
    bisected to ``tol`` (a length, > 0). When every seed goes one way the
    split lies beyond the end they move away from, and that end is returned
    (as ``normal_flow_zero`` holds its zero at a straddler); None when the
    ends close in on each other (no repulsion across the segment).
    """
    if not (tol > 0 and horizon > 0 and grid >= 2):
        raise ValueError(f"split_point needs tol > 0, horizon > 0, grid >= 2 "
                         f"(got {tol}, {horizon}, {grid})")
    chord = right - left
    length = float(np.hypot(*chord))
    if length == 0.0:
        return None
    direction = chord / length

    def parting(fractions: np.ndarray) -> np.ndarray:
        seeds = left + fractions[:, None] * chord
        return (flow_map(seeds, horizon) - seeds) @ direction

    fractions = np.linspace(0.0, 1.0, grid)
    moved = parting(fractions)
    if moved[0] >= 0.0 and moved[-1] <= 0.0:
        return None
    if moved[0] >= 0.0:
        return 0.0, left.copy()
    if moved[-1] <= 0.0:
        return 1.0, right.copy()
    k = int(np.argmax(moved >= 0.0))
    low, high = fractions[k - 1], fractions[k]
    while (high - low) * length > tol:
        middle = 0.5 * (low + high)
        if parting(np.array([middle]))[0] < 0.0:
            low = middle
        else:
            high = middle
    fraction = 0.5 * (low + high)
    return fraction, left + fraction * chord
