"""``kind = "curve"``: a boundary given as a polyline, closed or open, static or moving, from a
file; the polyline geometry the traced truths share (docs/design.md "Ground truth and
scores")."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from testbed.errors import DataFileError
from testbed.flows.base import Box
from testbed.groundtruth.polylines import (
    Projection,
    inside_closed,
    project,
    project_each,
    resample,
    side_each,
    side_of_polyline,
)
from testbed.groundtruth.truth import AnalyticTruth, Truth, TruthContext, TruthRecord, TruthSpec
from testbed.groundtruth.truth_files import TRUTH_PATH, open_truth_file, truth_array

__all__ = ["SPEC", "CurveFileTruth", "PolylineTruth", "read_curve"]


@dataclass(frozen=True, kw_only=True)
class CurveFileTruth(AnalyticTruth):
    """``kind = "curve"``: a polyline from the ``.npz`` file ``path``, in the format ``testbed
    pim`` writes: ``points`` (n, 2), optionally ``closed``, or a moving curve ``points``
    (nt, n, 2) at times ``t`` (nt) (``testbed.groundtruth.PolylineTruth``)."""

    kind: str = "curve"
    path: str = field(metadata={"data_file": True})


def _common_vertices(lines: list[np.ndarray], floor: float) -> tuple[np.ndarray, bool]:
    """Polylines traced at several times on one vertex count, (K, n, 2), and whether all are
    closed (their repeated last vertex dropped). The vertices are equally spaced in arc length,
    at most the shortest chord of any (but at least ``floor``) apart: they lie on each polyline
    and follow it as closely as its own vertices do."""
    closed = all(np.array_equal(line[0], line[-1]) for line in lines)
    lengths = [np.linalg.norm(np.diff(line, axis=0), axis=1) for line in lines]
    shortest = max(min(float(d.min()) for d in lengths), floor)
    count = int(np.ceil(max(float(d.sum()) for d in lengths) / shortest)) + 1
    return np.stack([resample(line, count + 1)[:-1] if closed else resample(line, count)
                     for line in lines]), closed


def _right_normal(line: np.ndarray, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The point of ``line`` nearest ``point`` and the unit normal to the right of it there."""
    hit = project(line, point)
    k = int(hit.segment)
    tangent = line[k + 1] - line[k]
    return hit.point, np.array([tangent[1], -tangent[0]]) / np.linalg.norm(tangent)


class PolylineTruth(Truth):
    """A boundary given as a polyline: ``points`` (K, n, 2) at ``times`` (K,), interpolated
    linearly in time vertex by vertex (K = 1: static); NaN vertices are left out.

    Signed side: of a ``closed`` curve, -1 inside (nonzero winding number) and +1 outside, as
    gamma of the star; of an open one, +1 right of its direction and -1 left where a normal
    projection onto it exists, and beyond its ends 0, where the truth says nothing, or with
    ``extend`` the side of its end segments' lines extended. A closed curve is turned
    counter-clockwise, so that its right is its outside.
    """

    def __init__(self, window: Box, times: np.ndarray, points: np.ndarray, closed: bool,
                 extend: bool = False):
        self.window, self.closed, self.extend = window, bool(closed), extend
        self.times = np.asarray(times, dtype=float).reshape(-1)
        self.points = np.asarray(points, dtype=float).reshape(len(self.times), -1, 2).copy()
        if self.closed:
            first = self.line(float(self.times[0]))
            x, y = first[:, 0], first[:, 1]
            if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0:
                self.points = self.points[:, ::-1].copy()
        lengths = np.linalg.norm(np.diff(self.line(float(self.times[0])), axis=0), axis=1)
        self.period = float(lengths.sum()) if self.closed else None
        self._finite = bool(np.isfinite(self.points).all())

    def line(self, t: float) -> np.ndarray:
        """(n, 2) the polyline at time ``t``, closed ones with their first vertex last too."""
        k = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 1))
        line = self.points[k]
        if k + 1 < len(self.times):
            w = min(max((t - self.times[k]) / (self.times[k + 1] - self.times[k]), 0.0), 1.0)
            line = (1 - w) * line + w * self.points[k + 1]
        line = line[np.isfinite(line).all(axis=1)]
        if self.closed and len(line) and not np.array_equal(line[0], line[-1]):
            line = np.vstack([line, line[:1]])
        return line

    def _projection(self, t, xy) -> tuple[np.ndarray, np.ndarray, Projection] | None:
        """The polyline at each time of ``t`` (T, n, 2), the points ``xy`` (T, ..., 2) as
        (T, M, 2) and their projection onto it, all times at once (``project_each``, bit for bit
        ``project`` time by time); None where that does not apply (a static or closed curve, NaN
        vertices, a vertex repeated), and the caller goes time by time."""
        t, xy = np.asarray(t, dtype=float), np.asarray(xy, dtype=float)
        if len(self.times) == 1 or self.closed or not len(t) or not self._finite:
            return None
        k = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 1)
        lines = self.points[k]  # each time's as ``line``: interpolated up to the last time
        inner = np.flatnonzero(k + 1 < len(self.times))
        if len(inner):
            ki = k[inner]
            w = np.clip((t[inner] - self.times[ki]) / (self.times[ki + 1] - self.times[ki]),
                        0.0, 1.0)[:, None, None]
            lines[inner] = (1 - w) * self.points[ki] + w * self.points[ki + 1]
        if (np.diff(lines, axis=1) == 0).all(axis=-1).any():
            return None
        flat = xy.reshape(len(t), -1, 2)
        return lines, flat, project_each(lines, flat)

    def _each_time(self, t, xy, fn):
        t = np.asarray(t, dtype=float)
        if len(self.times) == 1:
            return fn(xy, self.line(float(self.times[0])))
        out = np.empty(xy.shape[:-1])
        for k, tk in enumerate(t):
            out[k] = fn(xy[k], self.line(float(tk)))
        return out

    def _side(self, p, line):
        if self.closed:
            return np.where(inside_closed(line, p), -1, 1) * (project(line, p).distance > 0)
        return -side_of_polyline(line, p, extend=self.extend)

    def distance(self, t, xy):
        if (at_once := self._projection(t, xy)) is not None:
            return at_once[2].distance.reshape(np.shape(xy)[:-1])
        return self._each_time(t, xy, lambda p, line: project(line, p).distance)

    def side(self, t, xy):
        if (at_once := self._projection(t, xy)) is not None:
            side = -side_each(*at_once, extend=self.extend).astype(float)
            return side.reshape(np.shape(xy)[:-1])
        return self._each_time(t, xy, self._side)

    def arc_position(self, t, xy):
        if (at_once := self._projection(t, xy)) is not None:
            return at_once[2].arclength.reshape(np.shape(xy)[:-1])
        return self._each_time(t, xy, lambda p, line: project(line, p).arclength)

    def polylines(self, t):
        return [self.line(t)]

    def record(self):
        points = np.concatenate([self.points, self.points[:, :1]], axis=1) if self.closed \
            else self.points
        return TruthRecord(self.window, self.times, points)

    def anchor(self, point):
        return _right_normal(self.line(float(self.times[0])), np.asarray(point, dtype=float))


def read_curve(path: str, window: Box) -> PolylineTruth:
    """A ``kind = "curve"`` file: ``points`` (n, 2), the format ``testbed pim`` writes, or
    (nt, n, 2) with ``t`` (nt) increasing for a moving curve; ``closed`` (a boolean scalar,
    default: whether the first vertex equals the last)."""
    with open_truth_file(path) as data:
        points = truth_array(data, "points", path, "(n, 2) vertices, or (nt, n, 2) with t (nt)")
        if points.ndim == 2:
            points, times = points[None], np.zeros(1)
        elif points.ndim == 3:
            times = truth_array(data, "t", path, "(nt) times of a moving curve's points (nt, n, 2)")
            if times.shape != (len(points),) or not np.all(np.diff(times) > 0) \
                    or not np.all(np.isfinite(times)):
                raise DataFileError(f"{path}: 't' must be {len(points)} increasing finite "
                                    f"times, one per row of 'points', got shape {times.shape}",
                                    key=TRUTH_PATH)
        else:
            points, times = np.zeros((1, 0, 2)), np.zeros(1)
        if points.shape[-1] != 2 or points.shape[1] < 2:
            raise DataFileError(f"{path}: 'points' must be (n, 2) or (nt, n, 2) with n >= 2, "
                                f"got shape {truth_array(data, 'points', path, '').shape}",
                                key=TRUTH_PATH)
        if np.isfinite(points).all(axis=-1).sum(axis=1).min() < 2:
            raise DataFileError(f"{path}: 'points' has fewer than 2 finite vertices at some "
                                "time", key=TRUTH_PATH)
        first, last = points[0, 0], points[0, -1]
        closed = bool(truth_array(data, "closed", path, "")) if "closed" in data.files \
            else bool(np.array_equal(first, last))
    if closed and np.array_equal(first, last):
        points = points[:, :-1]
    return PolylineTruth(window, times, points, closed)


def _build(settings: CurveFileTruth, context: TruthContext) -> PolylineTruth:
    return read_curve(settings.path, context.flow.domain)


SPEC = TruthSpec("curve", CurveFileTruth, _build)
