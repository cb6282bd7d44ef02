"""A local affine model of the flow, fitted onboard to the team's samples (docs/trackers.md
"The local affine model").

u(x) ~ u0 + J (x - centre), fitted by weighted, ridge-regularized least squares
to velocity samples. The ridge shrinks J toward zero along directions the
samples do not span (three robots on one line, docs/paper-readings.md "What local
samples can and cannot tell"), in proportion to the samples' own spread, so
it is scale-free. For the fitted field the closed forms of an affine flow
apply: its flow map (a matrix exponential, also where J is singular) and,
when J is a saddle, its stable invariant line, the model's boundary B_S.

What such a model cannot give: the offset of the true boundary from a nearby
streamline (it reads a curved boundary as a straight one, biased by about
kappa / mu^2; docs/paper-readings.md "What local samples can and cannot tell").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

__all__ = ["AffineFlow", "AffineSaddle", "fit_affine"]


@dataclass(frozen=True)
class AffineSaddle:
    """The saddle of an affine field: fixed point, unit eigenvectors, eigenvalues.

    ``stable`` (2,) spans the stable invariant line through ``point``; the
    field repels from that line along ``unstable`` at rate ``rate`` > 0 and
    contracts along it at ``contraction`` < 0.
    """

    point: np.ndarray
    stable: np.ndarray
    unstable: np.ndarray
    rate: float
    contraction: float

    def offset(self, x: np.ndarray) -> np.ndarray:
        """(...,) signed offset of points (..., 2) from the stable line, measured
        along ``unstable`` (the coordinate that grows as e^(rate t))."""
        basis = np.column_stack([self.stable, self.unstable])
        coords = np.linalg.solve(basis, (np.asarray(x, dtype=float) - self.point).T)
        return coords[1]


@dataclass(frozen=True)
class AffineFlow:
    """u(x) = u0 + J (x - centre); ``jacobian`` J is du_i/dx_j (2, 2)."""

    centre: np.ndarray
    u0: np.ndarray
    jacobian: np.ndarray

    def velocity(self, x: np.ndarray) -> np.ndarray:
        """(..., 2) model velocity at points (..., 2)."""
        return self.u0 + (np.asarray(x, dtype=float) - self.centre) @ self.jacobian.T

    def flow_map(self, x: np.ndarray, horizon: float) -> np.ndarray:
        """(..., 2) positions after ``horizon`` of points (..., 2) carried by the model.

        Exact for any J: d/dt [x; 1] = [[J, u0 - J c], [0, 0]] [x; 1], so one
        3x3 matrix exponential carries every point.
        """
        generator = np.zeros((3, 3))
        generator[:2, :2] = self.jacobian
        generator[:2, 2] = self.u0 - self.jacobian @ self.centre
        step = expm(generator * horizon)
        x = np.asarray(x, dtype=float)
        return x @ step[:2, :2].T + step[:2, 2]

    def saddle(self) -> AffineSaddle | None:
        """The model's saddle, or None where J has no real eigenvalues of opposite sign."""
        det = float(np.linalg.det(self.jacobian))
        trace = float(np.trace(self.jacobian))
        disc = trace * trace - 4.0 * det
        if det >= 0.0 or disc <= 0.0:
            return None
        root = np.sqrt(disc)
        rate, contraction = 0.5 * (trace + root), 0.5 * (trace - root)
        unstable = _eigenvector(self.jacobian, rate)
        stable = _eigenvector(self.jacobian, contraction)
        point = self.centre - np.linalg.solve(self.jacobian, self.u0)
        return AffineSaddle(point, stable, unstable, float(rate), float(contraction))


def _eigenvector(jac: np.ndarray, value: float) -> np.ndarray:
    """Unit eigenvector of a 2x2 matrix for a real eigenvalue, from its better-scaled row."""
    rows = jac - value * np.eye(2)
    row = rows[0] if np.hypot(*rows[0]) >= np.hypot(*rows[1]) else rows[1]
    vector = np.array([-row[1], row[0]])
    return vector / np.hypot(*vector)


def fit_affine(points: np.ndarray, flows: np.ndarray, weights: np.ndarray,
               centre: np.ndarray, ridge: float = 0.0) -> AffineFlow:
    """The weighted least-squares affine model of samples (S, 2) -> (S, 2).

    Minimizes sum_k w_k |u0 + J (x_k - c) - u_k|^2 + ridge * s^2 * ||J||_F^2,
    where s^2 is the weighted mean squared distance of the samples from
    ``centre``, so ``ridge`` is dimensionless. Samples with weight 0 (and
    non-finite ones) are ignored. Raises ValueError when fewer than three
    samples remain or they cannot fix the model (collinear with ridge = 0).
    """
    points, flows = np.asarray(points, dtype=float), np.asarray(flows, dtype=float)
    weights = np.asarray(weights, dtype=float)
    keep = (weights > 0) & np.isfinite(points).all(-1) & np.isfinite(flows).all(-1)
    if keep.sum() < 3:
        raise ValueError(f"an affine fit needs at least 3 usable samples (got {keep.sum()})")
    w, dx, u = weights[keep], points[keep] - centre, flows[keep]
    design = np.column_stack([np.ones(len(w)), dx])
    normal = design.T @ (w[:, None] * design)
    spread = float(w @ (dx * dx).sum(1)) / float(w.sum())
    normal[1:, 1:] += ridge * spread * float(w.sum()) * np.eye(2)
    if np.linalg.cond(normal) > 1e12:
        raise ValueError("the samples do not determine an affine model (collinear, no ridge)")
    theta = np.linalg.solve(normal, design.T @ (w[:, None] * u))
    return AffineFlow(np.asarray(centre, dtype=float).copy(), theta[0], theta[1:].T)
