"""The go-to-point command and its saturation, shared by every robot of the team
(docs/paper-readings.md P1, P3)."""

from __future__ import annotations

import numpy as np

__all__ = ["goto_velocity", "saturate"]


def goto_velocity(
    target: np.ndarray, position: np.ndarray, flow: np.ndarray, gain: float
) -> np.ndarray:
    """(..., 2) through-water velocity v = k (p - x) - u (P1).

    With the measured flow equal to the true one the ground velocity v + u is
    k (p - x): the robot cancels the current and closes on its target.
    """
    if target.shape == position.shape == flow.shape == (2,):  # one robot: on floats, the
        (px, py), (xx, xy), (ux, uy) = target.tolist(), position.tolist(), flow.tolist()
        return np.array((gain * (px - xx) - ux, gain * (py - xy) - uy))  # same operations
    return gain * (target - position) - flow


def saturate(
    velocity: np.ndarray, top_speed: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(speed, heading, saturated), each (...,), of ``velocity`` (..., 2) capped at ``top_speed``.

    The vector is scaled, not clipped per axis, so the heading is kept; a
    zero vector has heading 0 (the paper's theta_i = 0 in U_P).
    """
    speed = np.hypot(velocity[..., 0], velocity[..., 1])
    heading = np.arctan2(velocity[..., 1], velocity[..., 0])
    saturated = speed > top_speed
    return np.minimum(speed, top_speed), heading, saturated
