"""Exact point-to-polyline distance and side tests, for scoring against ground truth.

A polyline is an (n, 2) array of vertices; segment i runs from vertex i to
i + 1. Consecutive duplicate vertices are dropped. A polyline whose last
vertex equals its first is closed (the star boundary): it has no ends, and
``inside_closed`` tells its inside by the winding number.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.spatial import cKDTree

from testbed.flows.base import FlowError

__all__ = ["METHODS", "Projection", "Segments", "distance_to_polyline", "hausdorff",
           "inside_closed", "project", "project_each", "resample", "side_each",
           "side_of_polyline"]

METHODS = ("auto", "brute", "tree")
_BRUTE_PAIRS = 2_000_000
"""Point-segment pairs evaluated per chunk, and the size up to which 'auto' stays brute."""


@dataclass(frozen=True)
class Projection:
    """The closest points on a polyline of query points (...).

    distance (...); point (..., 2); segment (...) index of the segment holding
    the closest point; t (...) in [0, 1], its position along that segment;
    arclength (...) from the polyline's first vertex.
    """

    distance: np.ndarray
    point: np.ndarray
    segment: np.ndarray
    t: np.ndarray
    arclength: np.ndarray


def _polyline(polyline) -> np.ndarray:
    line = np.asarray(polyline, dtype=float)
    if line.ndim != 2 or line.shape[1] != 2 or not np.all(np.isfinite(line)):
        raise FlowError(f"a polyline must be a finite (n, 2) array, got shape {line.shape}")
    keep = np.concatenate([[True], np.any(np.diff(line, axis=0) != 0, axis=1)])
    line = line[keep]
    if len(line) < 2:
        raise FlowError("a polyline needs at least two distinct vertices")
    return line


def _queries(points) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 0 or pts.shape[-1] != 2:
        raise FlowError(f"query points must have shape (..., 2), got shape {pts.shape}")
    return pts


def _closest_on(a: np.ndarray, d: np.ndarray, p: np.ndarray):
    """(t, squared distance) of points p to segments a + t d, broadcasting."""
    length2 = np.sum(d * d, axis=-1)
    t = np.clip(np.sum((p - a) * d, axis=-1) / length2, 0.0, 1.0)
    r = p - (a + t[..., None] * d)
    return t, np.sum(r * r, axis=-1)


def _brute(a, d, p):
    seg = np.empty(len(p), dtype=np.int64)
    chunk = max(1, _BRUTE_PAIRS // len(a))
    for start in range(0, len(p), chunk):
        q = p[start:start + chunk, None, :]
        _, dist2 = _closest_on(a[None], d[None], q)
        seg[start:start + chunk] = np.argmin(dist2, axis=1)
    return seg


def _tree(a, d, p, tree: cKDTree, half: float):
    """Exact: a first guess (the segment of the nearest midpoint, ``tree`` of the midpoints)
    bounds the distance r; any closer segment has its midpoint within r + ``half``, half the
    longest segment."""
    _, guess = tree.query(p)
    _, bound2 = _closest_on(a[guess], d[guess], p)
    lists = tree.query_ball_point(p, np.sqrt(bound2) * (1 + 1e-12) + half + 1e-300)
    counts = np.fromiter((len(c) for c in lists), dtype=np.int64, count=len(p))
    cand = np.concatenate([np.asarray(c, dtype=np.int64) for c in lists])
    owner = np.repeat(np.arange(len(p)), counts)
    _, dist2 = _closest_on(a[cand], d[cand], p[owner])
    order = np.lexsort((cand, dist2, owner))
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    return cand[order[first]]


class Segments:
    """A polyline's segments, checked and measured once for many projections (a truth's
    static curve): ``project`` then skips the checks, and its ``"tree"`` method builds its
    cKDTree on first use and keeps it."""

    def __init__(self, polyline):
        self.line = _polyline(polyline)
        self.a, self.d = self.line[:-1], np.diff(self.line, axis=0)
        self.lengths = np.linalg.norm(self.d, axis=-1)
        self.start = np.concatenate([[0.0], np.cumsum(self.lengths)[:-1]])
        self._tree: tuple[cKDTree, float] | None = None

    def tree(self) -> tuple[cKDTree, float]:
        """The cKDTree of segment midpoints and half the longest segment (``_tree``)."""
        if self._tree is None:
            self._tree = cKDTree(self.a + 0.5 * self.d), 0.5 * float(np.max(self.lengths))
        return self._tree

    def project(self, points, *, method: str = "auto") -> Projection:
        """Closest points of ``points`` (..., 2), as the function ``project``."""
        if method not in METHODS:
            raise FlowError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
        a, d = self.a, self.d
        pts = _queries(points)
        flat = pts.reshape(-1, 2)
        if flat.shape[0] == 0:
            seg = np.zeros(0, dtype=np.int64)
        elif method == "tree" or (method == "auto" and len(flat) * len(a) > _BRUTE_PAIRS):
            seg = _tree(a, d, flat, *self.tree())
        else:
            seg = _brute(a, d, flat)
        t, dist2 = _closest_on(a[seg], d[seg], flat)
        closest = a[seg] + t[:, None] * d[seg]
        shape = pts.shape[:-1]
        return Projection(
            distance=np.sqrt(dist2).reshape(shape),
            point=closest.reshape(pts.shape),
            segment=seg.reshape(shape),
            t=t.reshape(shape),
            arclength=(self.start[seg] + t * self.lengths[seg]).reshape(shape),
        )


def project(polyline, points, *, method: str = "auto") -> Projection:
    """Closest points on ``polyline`` (n, 2) of ``points`` (..., 2), exactly.

    ``method`` ``"brute"`` checks every segment (in chunks); ``"tree"`` preselects
    segments with a cKDTree of segment midpoints; ``"auto"`` uses the tree when
    points x segments exceeds a few million. Ties go to the lower segment index, so
    both give the same segment and the same numbers.
    """
    return Segments(polyline).project(points, method=method)


def project_each(lines: np.ndarray, points: np.ndarray) -> Projection:
    """Closest points on ``lines`` (T, n, 2), polyline k at time k, of ``points`` (T, M, 2),
    row k projected onto line k: ``project(lines[k], points[k])`` for every k, the same numbers
    bit for bit, in whole-array steps of at most ``_BRUTE_PAIRS`` point-segment pairs. The lines
    must be finite, with no two consecutive vertices equal (``_polyline`` would drop them)."""
    lines, pts = np.asarray(lines, dtype=float), np.asarray(points, dtype=float)
    a, d = lines[:, :-1], np.diff(lines, axis=1)
    lengths = np.linalg.norm(d, axis=-1)
    start = np.concatenate([np.zeros((len(lines), 1)), np.cumsum(lengths, axis=1)[:, :-1]],
                           axis=1)
    seg = np.empty(pts.shape[:2], dtype=np.int64)
    chunk = max(1, _BRUTE_PAIRS // max(1, pts.shape[1] * a.shape[1]))
    for k in range(0, len(pts), chunk):
        rows = slice(k, k + chunk)
        _, dist2 = _closest_on(a[rows, None], d[rows, None], pts[rows, :, None])
        seg[rows] = np.argmin(dist2, axis=2)
    at = np.arange(len(pts))[:, None]
    t, dist2 = _closest_on(a[at, seg], d[at, seg], pts)
    return Projection(
        distance=np.sqrt(dist2),
        point=a[at, seg] + t[..., None] * d[at, seg],
        segment=seg,
        t=t,
        arclength=start[at, seg] + t * lengths[at, seg],
    )


def distance_to_polyline(polyline, points, *, method: str = "auto") -> np.ndarray:
    """Distance (...) from ``points`` (..., 2) to ``polyline`` (n, 2)."""
    return project(polyline, points, method=method).distance


def side_of_polyline(polyline, points, *, atol: float = 0.0, extend: bool = True) -> np.ndarray:
    """+1 left of the oriented ``polyline``, -1 right, 0 within ``atol`` of it; int (...).

    The side is taken at the closest point: across its segment there; at a
    vertex, against the bisector of the two segments' left normals (the
    pseudo-normal, correct at convex and reflex corners alike); beyond an end
    of an open polyline, against the end segment's line extended, so points
    past the ends keep a meaningful side, or, with ``extend=False``, 0 there
    (no normal projection onto the polyline is defined).
    """
    line = _polyline(polyline)
    pts = _queries(points)
    flat = pts.reshape(1, -1, 2)
    proj = project(line, flat[0])
    one = Projection(**{f.name: getattr(proj, f.name)[None] for f in fields(Projection)})
    return _sides(line[None], flat, one, atol, extend).reshape(pts.shape[:-1])


def side_each(lines: np.ndarray, points: np.ndarray, projection: Projection, *,
              atol: float = 0.0, extend: bool = True) -> np.ndarray:
    """``side_of_polyline(lines[k], points[k])`` for every k, int8 (T, M), from their
    ``project_each`` ``projection``; the lines as ``project_each`` takes them."""
    return _sides(np.asarray(lines, dtype=float), np.asarray(points, dtype=float), projection,
                  atol, extend)


def _sides(lines, pts, proj: Projection, atol: float, extend: bool) -> np.ndarray:
    """The sides (T, M) of ``pts`` (T, M, 2) of ``lines`` (T, n, 2), row by row, from their
    projections (fields (T, M)): ``side_of_polyline``'s rule."""
    d = np.diff(lines, axis=1)
    normal = np.stack([-d[..., 1], d[..., 0]], axis=-1) / np.linalg.norm(d, axis=-1)[..., None]
    closed = (lines[:, 0] == lines[:, -1]).all(axis=-1)[:, None]
    seg, t, at = proj.segment, proj.t, np.arange(len(lines))[:, None]
    last = d.shape[1] - 1
    # Past an open end the closest point is the end vertex and before = after = the end
    # segment, so the test below is against that segment's line extended.
    at_start = (t == 0.0) & ((seg > 0) | closed)
    at_end = (t == 1.0) & ((seg < last) | closed)
    before = np.where(at_start, (seg - 1) % d.shape[1], seg)
    after = np.where(at_end, (seg + 1) % d.shape[1], seg)
    vertex_normal = normal[at, before] + normal[at, after]
    lengths = np.linalg.norm(vertex_normal, axis=-1)
    # Where the polyline folds back on itself the bisector vanishes: use the segment's own.
    use = np.where(lengths[..., None] > 1e-12, vertex_normal, normal[at, seg])
    value = np.sum(use * (pts - proj.point), axis=-1)
    out = np.sign(value).astype(np.int8)
    out[proj.distance <= atol] = 0
    if not extend:
        along = np.sum((pts - lines[at, seg]) * d[at, seg], axis=-1)
        beyond = ((seg == 0) & (along < 0)) | ((seg == last) & (along > np.sum(d[at, seg] ** 2,
                                                                               axis=-1)))
        out[beyond & ~closed] = 0
    return out


def inside_closed(polyline, points) -> np.ndarray:
    """True (...) where ``points`` (..., 2) have a nonzero winding number about the closed
    ``polyline`` (n, 2) (its last vertex is joined to its first if they differ)."""
    line = _polyline(polyline)
    if not np.array_equal(line[0], line[-1]):
        line = np.vstack([line, line[:1]])
    pts = _queries(points)
    flat = pts.reshape(-1, 1, 2)
    a, b = line[None, :-1], line[None, 1:]
    cross = (b[..., 0] - a[..., 0]) * (flat[..., 1] - a[..., 1]) \
        - (flat[..., 0] - a[..., 0]) * (b[..., 1] - a[..., 1])
    up = (a[..., 1] <= flat[..., 1]) & (b[..., 1] > flat[..., 1]) & (cross > 0)
    down = (a[..., 1] > flat[..., 1]) & (b[..., 1] <= flat[..., 1]) & (cross < 0)
    winding = up.sum(axis=-1) - down.sum(axis=-1)
    return (winding != 0).reshape(pts.shape[:-1])


def resample(polyline, n: int) -> np.ndarray:
    """(n, 2) points of ``polyline`` equally spaced in arc length, both ends kept."""
    line = _polyline(polyline)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    s = np.linspace(0.0, arc[-1], n)
    return np.column_stack([np.interp(s, arc, line[:, 0]), np.interp(s, arc, line[:, 1])])


def _dense(line: np.ndarray, per_segment: int) -> np.ndarray:
    w = np.linspace(0.0, 1.0, per_segment, endpoint=False)[:, None, None]
    inner = (line[:-1] + w * np.diff(line, axis=0)).transpose(1, 0, 2).reshape(-1, 2)
    return np.vstack([inner, line[-1:]])


def _one_way(a: np.ndarray, b: np.ndarray, per_segment: int, common: bool) -> float:
    proj = project(b, _dense(a, per_segment))
    keep = np.ones(proj.distance.shape, dtype=bool)
    if common and not np.array_equal(b[0], b[-1]):  # past b's ends: not on the common part
        keep = ~(((proj.segment == 0) & (proj.t == 0.0))
                 | ((proj.segment == len(b) - 2) & (proj.t == 1.0)))
    return float(proj.distance[keep].max()) if keep.any() else 0.0


def hausdorff(a, b, *, per_segment: int = 8, common: bool = False) -> float:
    """The Hausdorff distance between polylines ``a`` and ``b`` (each (n, 2)), each side
    sampled at ``per_segment`` points per segment (exact to the sampling). ``common=True``
    leaves out the points of either whose closest point is an end of the other: the distance
    over the part of the curve both cover, for two tracings that stop at different places."""
    a, b = _polyline(a), _polyline(b)
    return max(_one_way(a, b, per_segment, common), _one_way(b, a, per_segment, common))
