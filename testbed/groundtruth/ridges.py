"""Ridges of a scalar field on a grid (FTLE ridges = LCS), as polylines.

Second-derivative ridge criterion: a ridge point is where the gradient g is
orthogonal to n, the eigenvector of the Hessian's most negative eigenvalue,
with that eigenvalue < 0 and the field above a threshold. g . n is evaluated
at the nodes; along each grid edge whose two nodes qualify, n is oriented
consistently (eigenvectors have no sign) and a sign change of g . n gives a
crossing by linear interpolation. Crossings on the edges of one cell are
joined, and the joins are chained into polylines. ``joined_ridges`` joins the pieces of one
ridge that the criterion broke (where the ridge is under-resolved or the field saturates) into
continuous curves, for figures.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from testbed.flows.base import FlowError

__all__ = ["joined_ridges", "ridges"]


def _ridge_normal(field: np.ndarray, x: np.ndarray, y: np.ndarray):
    """(g . n, n, lambda_min) per node; n (ny, nx, 2) is a unit vector."""
    fy, fx = np.gradient(field, y, x, edge_order=2)
    fxy_a, fxx = np.gradient(fx, y, x, edge_order=2)
    fyy, fxy_b = np.gradient(fy, y, x, edge_order=2)
    fxy = 0.5 * (fxy_a + fxy_b)
    lam = 0.5 * (fxx + fyy) - np.sqrt((0.5 * (fxx - fyy)) ** 2 + fxy**2)
    # Two algebraically equivalent eigenvectors; the longer one is the well-conditioned one.
    first = np.stack([fxy, lam - fxx], axis=-1)
    second = np.stack([lam - fyy, fxy], axis=-1)
    pick = np.linalg.norm(first, axis=-1) >= np.linalg.norm(second, axis=-1)
    n = np.where(pick[..., None], first, second)
    size = np.linalg.norm(n, axis=-1)
    n = np.where(size[..., None] > 0, n / np.where(size > 0, size, 1.0)[..., None], [1.0, 0.0])
    return fx * n[..., 0] + fy * n[..., 1], n, lam


def _edge_crossings(s, n, ok, pts, axis):
    """Crossings on the edges between node (j, i) and its neighbour along ``axis``.

    Returns (mask of edges with a crossing, crossing points (..., 2)).
    """
    lo = (slice(None, -1), slice(None)) if axis == 0 else (slice(None), slice(None, -1))
    hi = (slice(1, None), slice(None)) if axis == 0 else (slice(None), slice(1, None))
    flip = np.where(np.sum(n[lo] * n[hi], axis=-1) < 0, -1.0, 1.0)
    s_a, s_b = s[lo], s[hi] * flip
    # Zero counts as positive, so a crest through a node is found on that node's edges.
    found = ok[lo] & ok[hi] & ((s_a >= 0) != (s_b >= 0))
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(found, s_a / (s_a - s_b), 0.0)
    return found, pts[lo] + w[..., None] * (pts[hi] - pts[lo])


def _pairs(ids: list[int], where: np.ndarray) -> list[tuple[int, int]]:
    """Joins inside one cell: two crossings are joined; of four, the shorter pairing."""
    if len(ids) == 2:
        return [(ids[0], ids[1])]
    if len(ids) == 4:
        p = where[ids]
        options = [((0, 1), (2, 3)), ((0, 2), (1, 3)), ((0, 3), (1, 2))]
        cost = [sum(np.linalg.norm(p[a] - p[b]) for a, b in opt) for opt in options]
        best = options[int(np.argmin(cost))]
        return [(ids[a], ids[b]) for a, b in best]
    if len(ids) == 3:
        p = where[ids]
        d = [np.linalg.norm(p[a] - p[b]) for a, b in ((0, 1), (0, 2), (1, 2))]
        a, b = ((0, 1), (0, 2), (1, 2))[int(np.argmin(d))]
        return [(ids[a], ids[b])]
    return []


def _chains(links: list[tuple[int, int]]) -> list[list[int]]:
    """Chains of crossing ids; every id has at most two links (one per adjacent cell)."""
    adj: dict[int, list[int]] = defaultdict(list)
    for a, b in links:
        adj[a].append(b)
        adj[b].append(a)
    seen: set[int] = set()
    chains = []
    starts = [v for v in adj if len(adj[v]) == 1] + [v for v in adj if len(adj[v]) != 1]
    for start in starts:
        if start in seen:
            continue
        chain, prev, cur = [start], None, start
        seen.add(start)
        while True:
            nxt = [v for v in adj[cur] if v != prev and v not in seen]
            if not nxt:
                if len(chain) > 2 and start in adj[cur] and prev is not None:
                    chain.append(start)
                break
            prev, cur = cur, nxt[0]
            chain.append(cur)
            seen.add(cur)
        chains.append(chain)
    return chains


def ridges(
    field: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    *,
    min_value: float | None = None,
    min_points: int = 5,
) -> list[np.ndarray]:
    """Ridge polylines, each (n, 2), of ``field`` (ny, nx) on nodes ``x`` (nx), ``y`` (ny).

    ``min_value`` is the threshold on the field (default: halfway between its
    finite minimum and maximum); polylines of fewer than ``min_points`` points
    are dropped. A field flat to round-off (relative range < 1e-9) has none.
    """
    field = np.asarray(field, dtype=float)
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if field.ndim != 2 or field.shape != (len(y), len(x)) or min(field.shape) < 3:
        raise FlowError(f"field must have shape (ny, nx) = ({len(y)}, {len(x)}) with nx, ny >= 3, "
                        f"got {field.shape}")
    finite = np.isfinite(field)
    if not finite.any():
        return []
    lo, hi = float(field[finite].min()), float(field[finite].max())
    if hi - lo <= 1e-9 * max(abs(lo), abs(hi)):
        return []
    threshold = 0.5 * (lo + hi) if min_value is None else float(min_value)
    clean = np.where(finite, field, lo)
    s, n, lam = _ridge_normal(clean, x, y)
    ok = finite & (field >= threshold) & (lam < 0)
    gx, gy = np.meshgrid(x, y)
    pts = np.stack([gx, gy], axis=-1)
    ny, nx = field.shape
    h_found, h_pts = _edge_crossings(s, n, ok, pts, axis=1)  # (ny, nx - 1)
    v_found, v_pts = _edge_crossings(s, n, ok, pts, axis=0)  # (ny - 1, nx)
    h_id = np.full(h_found.shape, -1)
    h_id[h_found] = np.arange(h_found.sum())
    v_id = np.full(v_found.shape, -1)
    v_id[v_found] = h_found.sum() + np.arange(v_found.sum())
    where = np.concatenate([h_pts[h_found], v_pts[v_found]])
    cell_edges = np.stack(
        [h_id[:-1, :], h_id[1:, :], v_id[:, :-1], v_id[:, 1:]], axis=-1
    )  # (ny - 1, nx - 1, 4): bottom, top, left, right
    links = []
    for j, i in zip(*np.nonzero((cell_edges >= 0).sum(axis=-1) >= 2), strict=True):
        links.extend(_pairs([int(e) for e in cell_edges[j, i] if e >= 0], where))
    out = []
    for chain in _chains(links):
        line = where[chain]
        keep = np.concatenate([[True], np.any(np.diff(line, axis=0) != 0, axis=1)])
        if keep.sum() >= min_points:
            out.append(line[keep])
    return out


def _outward(line: np.ndarray, end: int, reach: int = 3) -> np.ndarray:
    """The unit direction in which ``line`` leaves through its start (``end`` 0) or end (1)."""
    k = min(reach, len(line) - 1)
    step = line[0] - line[k] if end == 0 else line[-1] - line[-1 - k]
    size = float(np.hypot(*step))
    return step / size if size > 0 else step


def joined_ridges(lines: list[np.ndarray], gap: float, min_length: float = 0.0,
                  facing: float = 0.5) -> list[np.ndarray]:
    """``lines`` (ridge polylines) with the ends that face each other across at most ``gap``
    joined, nearest first, each end at most once: two ends face each other when the cosine
    between one's outward direction and the other's inward one exceeds ``facing``. Curves
    shorter than ``min_length`` are dropped. A figure's continuous curves, not new truth: the
    points are those of ``lines``."""
    open_lines = [np.asarray(line, dtype=float) for line in lines if len(line) >= 2]
    if not open_lines:
        return []
    ends = np.array([line[0] if e == 0 else line[-1] for line in open_lines for e in (0, 1)])
    out = np.array([_outward(line, e) for line in open_lines for e in (0, 1)])
    distance = np.hypot(*(ends[:, None, :] - ends[None, :, :]).transpose(2, 0, 1))
    face = -out @ out.T
    a, b = np.nonzero(np.triu((distance <= gap) & (face > facing), 1))
    partner: dict[int, int] = {}
    for k in np.argsort(distance[a, b], kind="stable"):
        e, f = int(a[k]), int(b[k])
        if e // 2 != f // 2 and e not in partner and f not in partner:
            partner[e], partner[f] = f, e
    curves, done = [], set()
    starts = [e for e in range(len(ends)) if e not in partner] + list(range(len(ends)))
    for start in starts:
        if start // 2 in done:
            continue
        pieces, enter = [], start
        while enter // 2 not in done:
            line = open_lines[enter // 2]
            done.add(enter // 2)
            pieces.append(line if enter % 2 == 0 else line[::-1])
            leave = enter ^ 1
            if leave not in partner:
                break
            enter = partner[leave]
        curve = np.concatenate(pieces)
        if float(np.sum(np.hypot(*np.diff(curve, axis=0).T))) >= min_length:
            curves.append(curve)
    return curves
