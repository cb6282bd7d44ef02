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
from testbed.groundtruth.ridges import joined_ridges

__all__ = ["RIDGE_GAP", "RIDGE_SHORTEST", "draw_field", "ftle_label", "plot_ftle",
           "plot_manifold"]

RIDGE_GAP = 3.0
"""The widest gap, in grid steps, that the figure's ridge curves close."""
RIDGE_SHORTEST = 0.05
"""The shortest ridge curve the figure draws, as a fraction of the field's diagonal."""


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


def draw_field(ax, x: np.ndarray, y: np.ndarray, field: np.ndarray, **options):
    """The field (ny, nx) on nodes ``x``, ``y`` as a smooth image (bilinear between the nodes,
    so no cell shows as a block; NaN transparent); returns the image for a colour bar."""
    return ax.imshow(np.ma.masked_invalid(field), origin="lower", interpolation="bilinear",
                     extent=(float(x[0]), float(x[-1]), float(y[0]), float(y[-1])),
                     aspect="equal", cmap="viridis", rasterized=True, **options)


def ftle_label(units: Units, backward: bool = False) -> str:
    """The colour bar of an FTLE field: a rate, one over the flow's time unit."""
    return f"{'backward' if backward else 'forward'} FTLE ({units.rate})"


def plot_ftle(path: Path, x: np.ndarray, y: np.ndarray, field: np.ndarray,
              ridges: list[np.ndarray], title: str, units: Units, T: float,
              backward: bool = False) -> None:
    """The field (ny, nx) as a smooth image (``draw_field``), its colour bar in 1/time, the
    ridge polylines joined into continuous curves over it (``joined_ridges``: gaps of up to
    ``RIDGE_GAP`` grid steps closed, curves shorter than ``RIDGE_SHORTEST`` of the diagonal
    left out), and the integration time ``T`` written on the figure."""
    fig, ax = _figure(Box(float(x[0]), float(x[-1]), float(y[0]), float(y[-1])), units)
    image = draw_field(ax, x, y, field)
    fig.colorbar(image, ax=ax, shrink=0.8, label=ftle_label(units, backward))
    step = float(min(np.min(np.diff(x)), np.min(np.diff(y))))
    curves = joined_ridges(ridges, RIDGE_GAP * step,
                           RIDGE_SHORTEST * float(np.hypot(x[-1] - x[0], y[-1] - y[0])))
    for k, line in enumerate(curves):
        ax.plot(line[:, 0], line[:, 1], color="w", linewidth=1.0,
                label="ridges" if k == 0 else None)
    if curves:
        ax.legend(loc="upper right", facecolor="0.6")
    ax.text(0.01, 0.985, f"integration time T = {T:g} {units.time_text}", transform=ax.transAxes,
            ha="left", va="top", fontsize=8, color="w",
            bbox={"facecolor": "0.2", "alpha": 0.6, "edgecolor": "none", "pad": 2})
    ax.set_title(f"{title} ({len(curves)} ridge curves)")
    save_figure(fig, path)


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
    save_figure(fig, path)
