"""``kind = "levelset"``: the zero level of a gridded scalar field from a file, static
(docs/design.md "Ground truth and scores")."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from testbed.errors import DataFileError
from testbed.flows.base import Box, FlowError
from testbed.groundtruth.levelset import LevelSet
from testbed.groundtruth.polylines import Segments, project
from testbed.groundtruth.truth import AnalyticTruth, Truth, TruthContext, TruthRecord, TruthSpec
from testbed.groundtruth.truth_files import TRUTH_PATH, open_truth_file, truth_array

__all__ = ["SPEC", "LevelSetTruth", "LevelsetTruth", "read_levelset"]


@dataclass(frozen=True, kw_only=True)
class LevelsetTruth(AnalyticTruth):
    """``kind = "levelset"``: the zero level of a gridded scalar field in the ``.npz`` file
    ``path``: ``x`` (nx), ``y`` (ny), ``field`` (ny, nx)
    (``testbed.groundtruth.LevelSetTruth``)."""

    kind: str = "levelset"
    path: str = field(metadata={"data_file": True})


class LevelSetTruth(Truth):
    """The zero level of a gridded field (``testbed.groundtruth.levelset.LevelSet``), static:
    the side is the sign of the interpolated field (0 outside its grid), the distance is to the
    nearest of its zero contours, the arc position along that contour (the contours one after
    another)."""

    def __init__(self, levelset: LevelSet, window: Box):
        self.levelset, self.window = levelset, window
        lines = levelset.lines
        self.segments = [Segments(line) for line in lines]
        self.offsets = np.concatenate([[0.0], np.cumsum(
            [np.linalg.norm(np.diff(line, axis=0), axis=1).sum() for line in lines])])
        closed = len(lines) == 1 and np.array_equal(lines[0][0], lines[0][-1])
        self.period = float(self.offsets[-1]) if closed else None

    def _nearest(self, xy):
        hits = [segments.project(xy, method="tree") for segments in self.segments]
        distance = np.stack([h.distance for h in hits])
        best = np.argmin(distance, axis=0)
        arc = np.stack([h.arclength for h in hits]) + self.offsets[:-1].reshape(
            (-1,) + (1,) * best.ndim)
        return np.take_along_axis(distance, best[None], 0)[0], \
            np.take_along_axis(arc, best[None], 0)[0]

    def distance(self, t, xy):
        return self._nearest(xy)[0]

    def side(self, t, xy):
        return np.nan_to_num(np.sign(self.levelset.value(xy)), nan=0.0)

    def arc_position(self, t, xy):
        return self._nearest(xy)[1]

    def polylines(self, t):
        return list(self.levelset.lines)

    def record(self):
        lines = self.levelset.lines
        width = max(len(line) for line in lines)
        points = np.full((1, sum(width + 1 for _ in lines), 2), np.nan)
        for k, line in enumerate(lines):  # one NaN row between contours
            points[0, k * (width + 1):k * (width + 1) + len(line)] = line
        return TruthRecord(self.window, np.zeros(1), points)

    def anchor(self, point):
        point = np.asarray(point, dtype=float)
        line = min(self.levelset.lines, key=lambda ln: float(project(ln, point).distance))
        c = project(line, point).point
        grad = self.levelset.gradient(c)
        return c, grad / np.linalg.norm(grad)


def read_levelset(path: str, window: Box) -> LevelSetTruth:
    """A ``kind = "levelset"`` file: ``x`` (nx), ``y`` (ny) and ``field`` (ny, nx)."""
    with open_truth_file(path) as data:
        x = truth_array(data, "x", path, "(nx) node x")
        y = truth_array(data, "y", path, "(ny) node y")
        field = truth_array(data, "field", path,
                            "(ny, nx) the scalar field whose zero is the truth")
    try:
        levelset = LevelSet(x, y, field)
    except FlowError as err:
        raise DataFileError(f"{path}: {err.reason}", key=TRUTH_PATH) from None
    box = levelset.box
    inner = Box(max(window.xmin, box.xmin), min(window.xmax, box.xmax),
                max(window.ymin, box.ymin), min(window.ymax, box.ymax))
    return LevelSetTruth(levelset, inner)


def _build(settings: LevelsetTruth, context: TruthContext) -> LevelSetTruth:
    return read_levelset(settings.path, context.flow.domain)


SPEC = TruthSpec("levelset", LevelsetTruth, _build)
