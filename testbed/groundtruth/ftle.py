"""Finite-time Lyapunov exponent fields on regular grids.

sigma = (1 / |T|) log sqrt(lambda_max(C)), C = dPhi^T dPhi, with dPhi the
gradient of the flow map over [t0, t0 + T] by second-order differences on the
grid itself (central inside, one-sided at the edges). Ridges of the forward
field (T > 0) are repelling LCS, the analogues of stable manifolds B_S; ridges
of the backward field (integrated from t0 to t0 - |T|) are attracting LCS,
the analogues of B_U (paper Sec. I and Sec. V).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from testbed.flows.base import Box, Flow, FlowError
from testbed.groundtruth.integrate import advect

__all__ = ["Grid", "ftle", "ftle_from_flow_map", "ftle_series"]


@dataclass(frozen=True)
class Grid:
    """``nx`` x ``ny`` nodes spanning ``box``, edges included (at least 3 per axis)."""

    box: Box
    nx: int
    ny: int

    def __post_init__(self) -> None:
        for name in ("nx", "ny"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 3:
                raise FlowError(f"grid: '{name}' must be an integer >= 3, got {value!r}")

    @classmethod
    def covering(cls, box: Box, n: int = 201) -> Grid:
        """The grid with ``n`` nodes along the longer side of ``box`` and near-square cells."""
        ratio = min(box.width, box.height) / max(box.width, box.height)
        short = max(3, round((n - 1) * ratio) + 1)
        return cls(box, n, short) if box.width >= box.height else cls(box, short, n)

    @property
    def x(self) -> np.ndarray:
        return np.linspace(self.box.xmin, self.box.xmax, self.nx)

    @property
    def y(self) -> np.ndarray:
        return np.linspace(self.box.ymin, self.box.ymax, self.ny)

    def points(self) -> np.ndarray:
        """Node positions of shape (ny, nx, 2)."""
        gx, gy = np.meshgrid(self.x, self.y)
        return np.stack([gx, gy], axis=-1)


def ftle_from_flow_map(phi: np.ndarray, x: np.ndarray, y: np.ndarray, T: float) -> np.ndarray:
    """sigma (ny, nx) from the flow map ``phi`` (ny, nx, 2) of nodes ``x`` (nx), ``y`` (ny).

    lambda_max of the 2 x 2 Cauchy-Green tensor is taken in the form
    (a + c) / 2 + sqrt(((a - c) / 2)^2 + b^2), which has no cancellation when
    the stretching is large. Nodes with no stretching at all give -inf.
    """
    phi = np.asarray(phi, dtype=float)
    if phi.shape != (len(y), len(x), 2):
        raise FlowError(f"flow map must have shape (ny, nx, 2) = ({len(y)}, {len(x)}, 2), "
                        f"got {phi.shape}")
    if not (T != 0 and math.isfinite(T)):
        raise FlowError(f"integration time T must be finite and nonzero, got {T!r}")
    dX_dy, dX_dx = np.gradient(phi[..., 0], y, x, edge_order=2)
    dY_dy, dY_dx = np.gradient(phi[..., 1], y, x, edge_order=2)
    a = dX_dx**2 + dY_dx**2
    c = dX_dy**2 + dY_dy**2
    b = dX_dx * dX_dy + dY_dx * dY_dy
    lam = 0.5 * (a + c) + np.sqrt((0.5 * (a - c)) ** 2 + b**2)
    with np.errstate(divide="ignore"):
        return np.log(lam) / (2.0 * abs(T))


def ftle(
    flow: Flow,
    grid: Grid,
    t0: float,
    T: float,
    *,
    backward: bool = False,
    tol: float | None = None,
    boundary: str = "auto",
    reach: float = 1.0,
    engine: str = "auto",
    scheme: str = "auto",
) -> np.ndarray:
    """The FTLE field sigma (ny, nx) of ``flow`` on ``grid`` from ``t0`` over |T| = ``T`` > 0.

    ``backward`` integrates from t0 to t0 - T (attracting LCS). ``tol``,
    ``boundary``, ``reach``, ``engine`` and ``scheme`` go to ``integrate.advect``: by
    default gridded flows take RK4 steps and stop at the grid's edge, analytic ones
    take DOP853 steps and are extended to one domain size beyond their domain, where
    particles are held.
    """
    if not (T > 0 and math.isfinite(T)):
        raise FlowError(f"FTLE integration time T must be a finite number > 0, got {T!r}")
    signed = -T if backward else T
    phi = advect(flow, grid.points(), t0, signed, tol=tol, boundary=boundary, reach=reach,
                 engine=engine, scheme=scheme)
    return ftle_from_flow_map(phi, grid.x, grid.y, T)


def ftle_series(
    flow: Flow,
    grid: Grid,
    t0s: Sequence[float],
    T: float,
    *,
    backward: bool = False,
    progress: bool = False,
    **options,
) -> np.ndarray:
    """``ftle_series(flow, grid, t0s, T, *, backward=False, progress=False, **options)``:
    the FTLE fields (nt, ny, nx) from each t0 of ``t0s`` over |T| = ``T``, field k equal bit
    for bit to ``ftle(flow, grid, t0s[k], T, backward=backward, **options)``.

    One process reuses the compiled kernels and loops, the grid's nodes and every t0's
    step (memoized rates); a steady flow's fields are one field. Flow maps are not composed
    from shared sub-intervals: the second map would be evaluated off the grid, by
    interpolation, whose error is largest on the ridges the field is for. ``progress``
    shows a tqdm bar (one tick a field) on stderr.
    """
    t0s = [float(t) for t in t0s]
    if not t0s or not all(math.isfinite(t) for t in t0s):
        raise FlowError(f"t0s must be one or more finite times, got {t0s!r}")
    out = np.empty((len(t0s), grid.ny, grid.nx))
    first = None
    for k, t0 in enumerate(tqdm(t0s, desc="ftle", unit="field", disable=not progress,
                                leave=False)):
        if first is None or not flow.steady:
            first = ftle(flow, grid, t0, T, backward=backward, **options)
        out[k] = first
    return out
