"""Figures like the paper's: team trajectories (Figs. 1-2) and the gyre panels (Fig. 5)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from testbed.figures.style import ESTIMATE_COLOUR, ROLE_COLOURS, TRUTH_COLOUR, plt
from testbed.scoring.truth import Truth

__all__ = ["plot_trajectories", "plot_gyre_panels", "draw_tracks"]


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


def plot_trajectories(path: Path, series: dict, truth: Truth, title: str,
                      roles: Sequence[str]) -> None:
    """The true boundary in black, the estimate red dashed, every robot's track coloured by its
    role (``roles``, one per robot; Figs. 1-2)."""
    fig, ax = plt.subplots(figsize=(6, 6))
    t_end = float(series["t"][-1]) if len(series["t"]) else 0.0
    for k, line in enumerate(truth.polylines(t_end)):
        ax.plot(line[:, 0], line[:, 1], "-", color=TRUTH_COLOUR, lw=1.5,
                label="boundary" if k == 0 else None)
    estimate = series["estimate_xy"]
    for k in range(estimate.shape[1]):
        ax.plot(estimate[:, k, 0], estimate[:, k, 1], "--", color=ESTIMATE_COLOUR, lw=1.5,
                label="estimate" if k == 0 else None)
    draw_tracks(ax, series["true_xy"], roles)
    box = truth.window
    ax.set_xlim(box.xmin, box.xmax)
    ax.set_ylim(box.ymin, box.ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_gyre_panels(path: Path, series: dict, fields: list[tuple[float, np.ndarray,
                     np.ndarray, np.ndarray]], title: str, roles: Sequence[str]) -> None:
    """Fig. 5: FTLE panels at given times, straddlers' tracks in black, the estimate in white.

    fields: (t, x (nx), y (ny), ftle (ny, nx)) per panel; roles: every robot's role
    (``TeamStrategy.roles``), the straddlers being those that are not "C".
    """
    n = len(fields)
    cols = 4
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.3 * rows), squeeze=False)
    t = series["t"]
    xy = series["true_xy"]
    straddlers = [i for i, role in enumerate(roles) if role != "C"]
    estimate = series["estimate_xy"]
    for ax, (t_panel, x, y, field) in zip(axes.flat, fields, strict=False):
        upto = int(np.searchsorted(t, t_panel, side="right"))
        ax.pcolormesh(x, y, field, shading="auto", cmap="viridis")
        for i in straddlers:
            ax.plot(xy[:upto, i, 0], xy[:upto, i, 1], "k-", lw=1.0)
        for k in range(estimate.shape[1]):
            ax.plot(estimate[:upto, k, 0], estimate[:upto, k, 1], "w-", lw=1.5)
        ax.set_title(f"t = {t_panel:g}")
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
