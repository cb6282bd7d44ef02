"""Straddler switching between U_P (drift) and U_A (go to p_i) (paper eq. 3,
docs/paper-readings.md P2).

Both readings take one straddler's current mode and distances and return
its next mode as ``active`` (True = U_A, False = U_P):

- ``hysteresis`` (the text's hybrid automaton): a passive straddler turns
  active when ||x_i - x_C|| leaves the open band (d_min, d_max); an active
  one turns passive when it has reached p_i within ``arrive_tol``.
- ``memoryless`` (the equation as printed): passive iff
  d_min < ||x_i - x_C|| < d_max.

Both make one transition per control period. The straddlers initialize
passive (paper); Assumption 1 puts them at exactly d_min, outside the open
band, so the first period turns them active.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["hysteresis", "memoryless", "SWITCHING", "outrun"]


EDGE_TOL = 1e-9
"""Relative tolerance of the band's edges: a straddler placed at d_min by a
computation (2.4 - 0.3 vs 2.4 + 0.3) lands a few ulps either side of it, and
both must read "at d_min" so that a symmetric start stays symmetric."""


def _outside_band(to_tracker: float, d_min: float, d_max: float) -> bool:
    return not d_min * (1 + EDGE_TOL) < to_tracker < d_max * (1 - EDGE_TOL)


def hysteresis(
    active: bool,
    to_tracker: float,
    to_target: float,
    d_min: float,
    d_max: float,
    arrive_tol: float,
) -> bool:
    """Next mode of the hybrid automaton (P2, the text's reading).

    ``to_tracker`` = ||x_i - x_C||, ``to_target`` = ||p_i - x_i||.
    """
    if active:
        return to_target > arrive_tol
    return _outside_band(to_tracker, d_min, d_max)


def memoryless(
    active: bool,
    to_tracker: float,
    to_target: float,
    d_min: float,
    d_max: float,
    arrive_tol: float,
) -> bool:
    """Next mode of the printed equation (P2): active iff outside (d_min, d_max)."""
    return _outside_band(to_tracker, d_min, d_max)


Switching = Callable[[bool, float, float, float, float, float], bool]

SWITCHING: dict[str, Switching] = {"hysteresis": hysteresis, "memoryless": memoryless}
"""Switching readings by ``TeamSettings.switching``."""


def outrun(command: np.ndarray, return_margin: float, top_speed: float) -> bool:
    """The return guard (docs/trackers.md): True when a straddler's return command (2,)
    v = k (p_i - x_i) - u_i needs more than ``return_margin`` of the top speed, so that it
    turns active while the current cannot yet outrun it. Where the repulsion is strong the flow
    at d_max outruns the robot (measured: the sine at a = 0.1 carried a straddler out of the
    arena). ``return_margin = 0`` is no guard (the paper's straddlers)."""
    return return_margin > 0.0 and math.hypot(*command) > return_margin * top_speed
