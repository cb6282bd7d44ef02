"""PNG figures of the ground truth: FTLE fields with their ridges, traced manifolds.

Drawn on a bare ``matplotlib.figure.Figure`` with the Agg canvas, so nothing
depends on (or changes) pyplot's global backend.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from testbed.flows.base import Box, Flow

__all__ = ["plot_ftle", "plot_manifold"]


def _figure(box: Box) -> tuple[Figure, object]:
    aspect = box.height / box.width
    fig = Figure(figsize=(8.0, max(3.0, min(8.0, 8.0 * aspect)) + 0.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_aspect("equal")
    ax.set_xlim(box.xmin, box.xmax)
    ax.set_ylim(box.ymin, box.ymax)
    return fig, ax


def plot_ftle(path: Path, x: np.ndarray, y: np.ndarray, field: np.ndarray,
              ridges: list[np.ndarray], title: str) -> None:
    """The field (ny, nx) as an image with the ridge polylines drawn over it."""
    fig, ax = _figure(Box(float(x[0]), float(x[-1]), float(y[0]), float(y[-1])))
    image = ax.pcolormesh(x, y, np.ma.masked_invalid(field), shading="auto", cmap="viridis")
    fig.colorbar(image, ax=ax, label="FTLE", shrink=0.8)
    for line in ridges:
        ax.plot(line[:, 0], line[:, 1], color="w", linewidth=0.9)
    ax.set_title(f"{title} ({len(ridges)} ridges)")
    fig.savefig(path, dpi=110)


def plot_manifold(path: Path, flow: Flow, t: float, region: Box, segment: np.ndarray,
                  polylines: list[np.ndarray], reference: np.ndarray | None, title: str) -> None:
    """Streamlines of the flow at time t in ``region`` D, the user's segment, the traced
    manifold and, when the flow has one, its analytic boundary (``reference``)."""
    fig, ax = _figure(region)
    gx = np.linspace(region.xmin, region.xmax, 40)
    gy = np.linspace(region.ymin, region.ymax, 40)
    uv = flow.velocity(t, np.stack(np.meshgrid(gx, gy), axis=-1))
    speed = np.hypot(uv[..., 0], uv[..., 1])
    ax.streamplot(gx, gy, uv[..., 0], uv[..., 1], color=speed, cmap="Greys", density=1.0,
                  linewidth=0.6)
    if reference is not None:
        ax.plot(reference[:, 0], reference[:, 1], "k--", linewidth=1.0, label="analytic boundary")
    for k, line in enumerate(polylines):
        ax.plot(line[:, 0], line[:, 1], "r-", linewidth=1.6,
                label="PIM manifold" if k == 0 else None)
    ax.plot(segment[:, 0], segment[:, 1], "g-o", markersize=3, linewidth=1.2, label="segment J")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)
    fig.savefig(path, dpi=110)
