"""The gradient-normal estimate of the boundary on the straddle segment (docs/trackers.md
"normal").

Across a repelling boundary the flow's normal component changes sign:
u_n = lam n to first order, n the offset. With no shear (the along-boundary
speed the same on both sides) the velocity difference u_R - u_L between the
straddlers points along the boundary normal, so the normal is
n_hat = (u_R - u_L) / |u_R - u_L| and the boundary is where the normal flow
u . n_hat, fitted linearly along n_hat through the team's samples, is zero.

Exact for a linear saddle and for straight, unsheared boundaries. A shear
sigma across the boundary turns u_R - u_L by atan(sigma / lam) off the
normal and moves the zero by about u_t sigma / lam^2 (docs/paper-readings.md "What
local samples can and cannot tell"): small where the repulsion is strong,
metres where it is weak.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["NormalFlowZero", "normal_flow_zero"]


@dataclass(frozen=True)
class NormalFlowZero:
    """The estimate: the boundary point ``point`` (2,) on the line through the
    reference along ``normal`` (2,, oriented from L to R), its signed position
    ``offset`` along ``normal`` from the reference, ``rate`` lam (> 0), the
    slope of the normal flow along ``normal``, and ``inside``: False when the
    zero fell beyond a straddler and ``point`` was held at that straddler."""

    point: np.ndarray
    normal: np.ndarray
    offset: float
    rate: float
    inside: bool


def normal_flow_zero(position: np.ndarray, flow: np.ndarray,
                     reference: np.ndarray) -> NormalFlowZero | None:
    """The gradient-normal estimate from samples (N >= 2, 2) ordered L ... R.

    The first and last samples are the straddlers; all samples enter the
    linear fit of u . n_hat against (x - reference) . n_hat. None when the
    straddlers measure the same flow, the samples do not spread along n_hat
    or the fit finds no repulsion (slope <= 0). A zero beyond a straddler is
    held at that straddler's position along n_hat: the team's premise is that
    the boundary lies between them, and such an estimate says it is at least
    that far over. Dropping it instead leaves the tracker to drift off just
    when it most needs pulling back (measured: the "hybrid" team then lost the
    straddle on the noisy sine at a = 0.1 in each of 3 seeds, and held it in
    each with the estimate held).
    """
    diff = flow[-1] - flow[0]
    size = math.hypot(diff[0], diff[1])
    if size == 0.0:
        return None
    normal = diff / size
    if normal @ (position[-1] - position[0]) < 0.0:
        normal = -normal
    along = (position - reference) @ normal
    normal_flow = flow @ normal
    centred = along - along.mean()
    spread = float(centred @ centred)
    if spread <= 0.0:
        return None
    rate = float(centred @ (normal_flow - normal_flow.mean())) / spread
    if not rate > 0.0:
        return None
    zero = float(along.mean() - normal_flow.mean() / rate)
    offset = min(max(zero, float(along[0])), float(along[-1]))
    return NormalFlowZero(reference + offset * normal, normal, offset, rate, offset == zero)

