"""Figures of the ground truth: FTLE fields with their ridges, traced manifolds, with axes in
the flow's units and the project's style (``testbed.figures.style``).

Drawn on a bare ``matplotlib.figure.Figure`` with the Agg canvas, so no pyplot figure is left
open.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from testbed.figures.style import Units, save_figure
from testbed.flows.base import Box, Flow

__all__ = ["plot_ftle", "plot_manifold"]


def _figure(box: Box, units: Units) -> tuple[Figure, object]:
    aspect = box.height / box.width
    fig = Figure(figsize=(8.0, max(3.0, min(8.0, 8.0 * aspect)) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_aspect("equal")
    ax.set_xlim(box.xmin, box.xmax)
    ax.set_ylim(box.ymin, box.ymax)
    ax.set_xlabel(units.axis("x", units.length))
    ax.set_ylabel(units.axis("y", units.length))
    return fig, ax


def plot_ftle(path: Path, x: np.ndarray, y: np.ndarray, field: np.ndarray,
              ridges: list[np.ndarray], title: str, units: Units) -> None:
    """The field (ny, nx) as an image with the ridge polylines drawn over it."""
    fig, ax = _figure(Box(float(x[0]), float(x[-1]), float(y[0]), float(y[-1])), units)
    image = ax.pcolormesh(x, y, np.ma.masked_invalid(field), shading="auto", cmap="viridis",
                          rasterized=True)
    fig.colorbar(image, ax=ax, shrink=0.8,
                 label=units.axis("FTLE", f"1/{units.time}" if units.time else ""))
    for k, line in enumerate(ridges):
        ax.plot(line[:, 0], line[:, 1], color="w", linewidth=0.9,
                label="ridges" if k == 0 else None)
    if ridges:
        ax.legend(loc="upper right", facecolor="0.6")
    ax.set_title(f"{title} ({len(ridges)} ridges)")
    save_figure(fig, path, dpi=110)


def plot_manifold(path: Path, flow: Flow, t: float, region: Box, segment: np.ndarray,
                  polylines: list[np.ndarray], reference: np.ndarray | None, title: str,
                  units: Units) -> None:
    """Streamlines of the flow at time t in ``region`` D, the user's segment, the traced
    manifold and, when the flow has one, its analytic boundary (``reference``)."""
    fig, ax = _figure(region, units)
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
    ax.legend(loc="upper right")
    ax.set_title(title)
    save_figure(fig, path, dpi=110)
