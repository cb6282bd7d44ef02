"""One ridge of a gridded field, traced as a crest line from a seed (for the FTLE-ridge truth).

``ridges.ridges`` finds every ridge of a field at once, in pieces wherever the second-derivative
test flickers (near a sharp FTLE ridge a coarse grid often shows it as two crests side by side).
A truth needs the one ridge near the team, whole: from a seed segment across it, the crest point
is the maximum of the field's bicubic spline along the segment (refined by a parabola through
the three samples around it), and the crest is continued both ways as a PIM manifold is
(``manifold``): a short segment across the predicted continuation, its maximum the next point,
until the crest leaves the grid, falls below ``min_value`` or has no interior maximum on the
segment; a crest that returns to its first point is closed.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import RectBivariateSpline

from testbed.flows.base import Box, FlowError

__all__ = ["crest"]

_SAMPLES = 41
"""Samples along each crossing segment."""


class _Field:
    def __init__(self, field, x, y) -> None:
        field = np.asarray(field, dtype=float)
        finite = np.isfinite(field)
        if not finite.any():
            raise FlowError("the field has no finite value")
        self.low = float(field[finite].min())
        self.high = float(field[finite].max())
        self.spline = RectBivariateSpline(y, x, np.where(finite, field, self.low))
        self.box = Box(float(x[0]), float(x[-1]), float(y[0]), float(y[-1]))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        return self.spline.ev(points[..., 1], points[..., 0])

    def peak(self, centre, normal, reach):
        """The crest point on the segment centre +- reach normal and its value, or None."""
        s = np.linspace(-reach, reach, _SAMPLES)
        points = centre + s[:, None] * normal
        inside = self.box.contains(points)
        values = np.where(inside, self(points), -np.inf)
        k = int(np.argmax(values))
        if k in (0, _SAMPLES - 1) or not inside[k - 1:k + 2].all():
            return None
        a, b, c = values[k - 1:k + 2]
        curvature = a - 2 * b + c
        shift = 0.5 * (a - c) / curvature if curvature < 0 else 0.0
        return centre + (s[k] + shift * (s[1] - s[0])) * normal, float(b)


def _follow(field, origin, tangent, step, min_value, max_points):
    points, prev = [], origin
    for _ in range(max_points):
        centre = prev + step * tangent
        normal = np.array([-tangent[1], tangent[0]])
        found = field.peak(centre, normal, 3.0 * step)
        if found is None or found[1] < min_value or np.dot(found[0] - prev, tangent) <= 0:
            break
        p = found[0]
        tangent = (p - prev) / np.linalg.norm(p - prev)
        points.append(p)
        prev = p
        if len(points) > 4 and np.linalg.norm(p - origin) < step:
            points.append(origin.copy())
            return np.array(points), True
    return np.array(points).reshape(-1, 2), False


def crest(field: np.ndarray, x: np.ndarray, y: np.ndarray, segment, *, step: float | None = None,
          min_value: float | None = None, max_points: int = 5000) -> np.ndarray:
    """(n, 2) the crest line of ``field`` (ny, nx) on nodes ``x`` (nx), ``y`` (ny) through
    the segment ``segment`` (2, 2) across it, its points ``step`` apart (default the grid's
    spacing), ordered so that the segment's second end lies on its right; closed when its
    last point is its first. ``min_value``: default halfway between the field's finite
    minimum and maximum, as ``ridges``. Raises FlowError when the field has no interior
    maximum on the segment above ``min_value``."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    field = _Field(field, x, y)
    seg = np.asarray(segment, dtype=float)
    step = float(min(np.diff(x).min(), np.diff(y).min())) if step is None else float(step)
    min_value = 0.5 * (field.low + field.high) if min_value is None else float(min_value)
    along = seg[1] - seg[0]
    half = 0.5 * float(np.linalg.norm(along))
    along = along / (2 * half)
    found = field.peak(0.5 * (seg[0] + seg[1]), along, half)
    if found is None or found[1] < min_value:
        raise FlowError(f"no ridge of the field above {min_value:.4g} crosses the segment "
                        f"{np.round(seg, 6).tolist()}")
    origin = found[0]
    tangent = np.array([-along[1], along[0]])  # the segment's second end on its right
    ahead, closed = _follow(field, origin, tangent, step, min_value, max_points)
    if closed:
        return np.vstack([origin, ahead])
    behind, _ = _follow(field, origin, -tangent, step, min_value, max_points)
    return np.vstack([behind[::-1], origin, ahead])
