"""Figures like the paper's: team trajectories (Figs. 1-2, with the error over time beneath),
the steady gyre's phase portrait (Fig. 4) and the gyre panels (Fig. 5)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from testbed.figures.errors import draw_errors
from testbed.figures.style import (
    ESTIMATE_COLOUR,
    ROLE_COLOURS,
    TRUTH_COLOUR,
    Units,
    plt,
    save_figure,
)
from testbed.flows.base import Flow
from testbed.groundtruth.truth import Truth

__all__ = ["METRES", "plot_trajectories", "plot_gyre_panels", "plot_phase_portrait",
           "draw_tracks"]

METRES = Units("m", "s")
PANEL_LETTERS = "abcdefghijklmnopqrstuvwxyz"


def draw_tracks(ax, xy: np.ndarray, roles: Sequence[str], colours=ROLE_COLOURS,
                until: int | None = None) -> None:
    """Tracks of every robot (T, N, 2) to sample ``until``, coloured by its role (``roles``,
    N, as ``TeamStrategy.roles`` gives them): starts as triangles, ends as circles."""
    xy = xy[:until] if until else xy
    labelled = set()
    for i, role in enumerate(roles):
        colour = colours[role]
        label = None if role in labelled else role
        labelled.add(role)
        ax.plot(xy[:, i, 0], xy[:, i, 1], "-", color=colour, lw=1.0, label=label)
        ax.plot(*xy[0, i], "^", color=colour, ms=7, mec="k")
        ax.plot(*xy[-1, i], "o", color=colour, ms=7, mec="k")


def _plane(ax, box, units: Units) -> None:
    ax.set_xlim(box.xmin, box.xmax)
    ax.set_ylim(box.ymin, box.ymax)
    ax.set_aspect("equal")
    ax.set_xlabel(units.axis("x", units.length))
    ax.set_ylabel(units.axis("y", units.length))


def plot_trajectories(path: Path, series: dict, truth: Truth, title: str,
                      roles: Sequence[str], units: Units = METRES,
                      d_min: float | None = None) -> None:
    """The true boundary in black, the estimate red dashed, every robot's track coloured by its
    role (``roles``, one per robot; Figs. 1-2), and beneath it the error over time
    (``testbed.figures.errors``)."""
    box = truth.window
    plane = 5.4 * min(max(box.height / box.width, 0.3), 1.6)  # the map's height, inches
    fig, (ax, below) = plt.subplots(2, 1, figsize=(6.2, plane + 3.2), height_ratios=(plane, 2.0))
    t_end = float(series["t"][-1]) if len(series["t"]) else 0.0
    for k, line in enumerate(truth.polylines(t_end)):
        ax.plot(line[:, 0], line[:, 1], "-", color=TRUTH_COLOUR, lw=1.5,
                label="boundary" if k == 0 else None)
    estimate = series["estimate_xy"]
    for k in range(estimate.shape[1]):
        ax.plot(estimate[:, k, 0], estimate[:, k, 1], "--", color=ESTIMATE_COLOUR, lw=1.5,
                label="estimate" if k == 0 else None)
    draw_tracks(ax, series["true_xy"], roles)
    _plane(ax, box, units)
    ax.set_title(title)
    ax.legend(loc="upper right")
    draw_errors(below, series, units, d_min)
    save_figure(fig, path, dpi=120)
    plt.close(fig)


def plot_phase_portrait(path: Path, flow: Flow, title: str, units: Units) -> None:
    """Fig. 4: streamlines of a steady flow over its whole domain, coloured by speed."""
    box = flow.domain
    x = np.linspace(box.xmin, box.xmax, 201)
    y = np.linspace(box.ymin, box.ymax, 101)
    uv = flow.velocity(0.0, np.stack(np.meshgrid(x, y), axis=-1))
    speed = np.hypot(uv[..., 0], uv[..., 1])
    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    lines = ax.streamplot(x, y, uv[..., 0], uv[..., 1], density=1.6, color=speed,
                          cmap="Greys", linewidth=0.8, arrowsize=0.8)
    _plane(ax, box, units)
    fig.colorbar(lines.lines, ax=ax, shrink=0.8,
                 label=units.axis("speed |u|", f"{units.length}/{units.time}"
                                  if units.length else ""))
    ax.set_title(title)
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def plot_gyre_panels(path: Path, series: dict, fields: list[tuple[float, np.ndarray,
                     np.ndarray, np.ndarray]], title: str, roles: Sequence[str],
                     units: Units = METRES) -> None:
    """Fig. 5, laid out as the paper's: two rows of four FTLE panels, each captioned
    "(a) t = 0.8" beneath, the straddlers' tracks so far in black, the estimate in white, one
    colour bar for every panel.

    fields: (t, x (nx), y (ny), ftle (ny, nx)) per panel; roles: every robot's role
    (``TeamStrategy.roles``), the straddlers being those that are not "C".
    """
    n = len(fields)
    cols = 4
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 1.9 * rows + 1.0),
                             squeeze=False, sharex=True, sharey=True)
    t = series["t"]
    xy = series["true_xy"]
    straddlers = [i for i, role in enumerate(roles) if role != "C"]
    estimate = series["estimate_xy"]
    low = min(float(np.nanmin(f[3])) for f in fields)
    high = max(float(np.nanmax(f[3])) for f in fields)
    image = None
    for k, (ax, (t_panel, x, y, field)) in enumerate(zip(axes.flat, fields, strict=False)):
        upto = int(np.searchsorted(t, t_panel, side="right"))
        image = ax.pcolormesh(x, y, field, shading="auto", cmap="viridis", vmin=low,
                              vmax=high, rasterized=True)
        for j, i in enumerate(straddlers):
            ax.plot(xy[:upto, i, 0], xy[:upto, i, 1], "k-", lw=1.0,
                    label="straddlers L, R" if j == 0 else None)
        for j in range(estimate.shape[1]):
            ax.plot(estimate[:upto, j, 0], estimate[:upto, j, 1], "w-", lw=1.5,
                    label="estimated LCS" if j == 0 else None)
        ax.set_aspect("equal")
        ax.set_xlim(float(x[0]), float(x[-1]))
        ax.set_ylim(float(y[0]), float(y[-1]))
        caption = f"({PANEL_LETTERS[k]}) t = {t_panel:g}"
        ax.set_xlabel(caption if k < (rows - 1) * cols else
                      f"{units.axis('x', units.length)}\n{caption}")
        if k % cols == 0:
            ax.set_ylabel(units.axis("y", units.length))
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    if image is not None:
        fig.colorbar(image, ax=axes, shrink=0.9,
                     label=units.axis("forward FTLE", f"1/{units.time}" if units.time else ""))
        handles, labels = axes.flat[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside upper right", ncols=2, facecolor="0.6")
    fig.suptitle(title)
    save_figure(fig, path, dpi=110)
    plt.close(fig)
