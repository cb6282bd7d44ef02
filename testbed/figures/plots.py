"""Figures like the paper's: a run's map (its tracks over the flow and the boundary), the
panels of Fig. 1 as the paper draws them, the steady gyre's phase portrait (Fig. 4) and the gyre
panels (Fig. 5)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

from testbed.figures.groundtruth import draw_field, ftle_label
from testbed.figures.style import (
    ESTIMATE_COLOUR,
    ROLE_COLOURS,
    TRUTH_COLOUR,
    Units,
    plt,
    save_figure,
)
from testbed.flows.base import Box, Flow
from testbed.groundtruth.truth import Truth, TruthRecord

__all__ = ["METRES", "draw_flow", "draw_scale", "draw_tracks", "markers", "paper_window",
           "plot_gyre_panels", "plot_paper_trajectories", "plot_phase_portrait",
           "plot_trajectories"]

METRES = Units("m", "s")
PANEL_LETTERS = "abcdefghijklmnopqrstuvwxyz"
FLOW_COLOUR = "0.72"
"""The streamlines beneath a map: light, so that the tracks and the boundary lead."""
PAPER_TRACK_COLOUR = "tab:blue"
"""The robots' trajectories in the paper's Figs. 1-2 (blue dash-dot)."""


def draw_tracks(ax, xy: np.ndarray, roles: Sequence[str], colours=ROLE_COLOURS,
                until: int | None = None) -> None:
    """Tracks of every robot (T, N, 2) to sample ``until``, coloured by its role (``roles``,
    N, as ``TeamStrategy.roles`` gives them): starts as triangles, ends as circles
    (``MARKERS`` gives their legend)."""
    xy = xy[:until] if until else xy
    labelled = set()
    for i, role in enumerate(roles):
        colour = colours[role]
        label = None if role in labelled else role
        labelled.add(role)
        ax.plot(xy[:, i, 0], xy[:, i, 1], "-", color=colour, lw=1.0, label=label)
        ax.plot(*xy[0, i], "^", color=colour, ms=7, mec="k")
        ax.plot(*xy[-1, i], "o", color=colour, ms=7, mec="k")


def markers() -> list[Line2D]:
    """The legend entries of ``draw_tracks``'s start and end markers."""
    return [Line2D([], [], color="0.5", marker="^", mec="k", ls="none", label="start"),
            Line2D([], [], color="0.5", marker="o", mec="k", ls="none", label="end")]


def draw_flow(ax, flow: Flow, t: float, box: Box) -> Line2D | None:
    """Light streamlines of ``flow`` at time ``t`` over ``box`` (where it lies in the flow's
    domain), beneath everything else; returns their legend entry (None if none is drawn)."""
    domain = flow.domain
    x0, x1 = max(box.xmin, domain.xmin), min(box.xmax, domain.xmax)
    y0, y1 = max(box.ymin, domain.ymin), min(box.ymax, domain.ymax)
    if not (x1 > x0 and y1 > y0):
        return None
    t = min(max(t, flow.time_span[0]), flow.time_span[1])
    x, y = np.linspace(x0, x1, 80), np.linspace(y0, y1, 80)
    uv = np.asarray(flow.velocity(t, np.stack(np.meshgrid(x, y), axis=-1)), dtype=float)
    u, v = np.ma.masked_invalid(uv[..., 0]), np.ma.masked_invalid(uv[..., 1])
    if u.mask.all() or not np.ma.max(np.hypot(u, v)) > 0:
        return None
    ax.streamplot(x, y, u, v, density=1.3, color=FLOW_COLOUR, linewidth=0.5, arrowsize=0.6,
                  zorder=0)
    when = "" if flow.steady else f" at t = {t:g}"
    return Line2D([], [], color=FLOW_COLOUR, lw=0.8, label=f"flow{when}")


def draw_scale(ax, length: float, label: str) -> None:
    """A scale bar of ``length`` (data units) labelled ``label`` in the lower left of ``ax``."""
    bar = AnchoredSizeBar(ax.transData, length, label, "lower left", pad=0.4, sep=3,
                          frameon=True, size_vertical=0, fontproperties={"size": 7})
    bar.patch.set(alpha=0.8, edgecolor="none")
    ax.add_artist(bar)


def _plane(ax, box, units: Units) -> None:
    ax.set_xlim(box.xmin, box.xmax)
    ax.set_ylim(box.ymin, box.ymax)
    ax.set_aspect("equal")
    ax.set_xlabel(units.axis("x", units.length))
    ax.set_ylabel(units.axis("y", units.length))


def _boundary_and_estimate(ax, series: dict, truth: Truth | TruthRecord, style: str = "-"
                           ) -> None:
    t_end = float(series["t"][-1]) if len(series["t"]) else 0.0
    for k, line in enumerate(truth.polylines(t_end)):
        ax.plot(line[:, 0], line[:, 1], style, color=TRUTH_COLOUR, lw=1.5,
                label="boundary" if k == 0 else None)
    estimate = series["estimate_xy"]
    for k in range(estimate.shape[1]):
        ax.plot(estimate[:, k, 0], estimate[:, k, 1], "--", color=ESTIMATE_COLOUR, lw=1.5,
                label="estimate" if k == 0 else None)


def plot_trajectories(path: Path, series: dict, truth: Truth, title: str,
                      roles: Sequence[str], units: Units = METRES,
                      d_min: float | None = None, flow: Flow | None = None) -> None:
    """A run's map: the ``flow``'s streamlines at the run's end, the true boundary in black,
    the estimate red dashed, every robot's track coloured by its role (``roles``, one per
    robot; as Figs. 1-2) from its start (triangle) to its end (circle), and a scale bar of
    ``d_min``. The error over time is on the run's page (``testbed.report``)."""
    box = truth.window
    height = 5.4 * min(max(box.height / box.width, 0.3), 1.6)
    fig, ax = plt.subplots(figsize=(6.2, height + 0.9))
    t_end = float(series["t"][-1]) if len(series["t"]) else 0.0
    streamlines = draw_flow(ax, flow, t_end, box) if flow is not None else None
    _boundary_and_estimate(ax, series, truth)
    draw_tracks(ax, series["true_xy"], roles)
    _plane(ax, box, units)
    if d_min:
        draw_scale(ax, d_min, f"d_min = {d_min:g} {units.length or '(paper units)'}")
    ax.set_title(title)
    handles, _ = ax.get_legend_handles_labels()
    handles += markers() + ([streamlines] if streamlines else [])
    ax.legend(handles=handles, loc="upper right", framealpha=0.85)
    save_figure(fig, path)
    plt.close(fig)


def paper_window(series: dict, boundary: Sequence[np.ndarray], within: Box,
                 margin: float = 0.08) -> Box:
    """What a figure of the paper shows: the team's tracks and estimate, and the boundary
    within half the tracks' extent of them, ``margin`` of that extent wider on each side, inside
    the window ``within`` (the truth's)."""
    team = np.concatenate([series["true_xy"].reshape(-1, 2),
                           series["estimate_xy"].reshape(-1, 2)])
    team = team[np.all(np.isfinite(team), axis=1)]
    low, high = team.min(axis=0), team.max(axis=0)
    reach = 0.5 * float(np.hypot(*(high - low)))
    points = [team]
    for line in boundary:
        near = np.all((line >= low - reach) & (line <= high + reach), axis=1)
        points.append(line[near])
    points = np.concatenate(points)
    low, high = points.min(axis=0), points.max(axis=0)
    pad = margin * float(max(high - low))
    return Box(max(low[0] - pad, within.xmin), min(high[0] + pad, within.xmax),
               max(low[1] - pad, within.ymin), min(high[1] + pad, within.ymax))


def plot_paper_trajectories(path: Path, series: dict, truth: Truth | TruthRecord, letter: str,
                            units: Units = METRES) -> None:
    """One panel of the paper's Fig. 1 as the paper draws it: the desired boundary solid black,
    its estimate red dashed, the three robots' trajectories blue dash-dot, starts as open
    triangles and ends as blue triangles in circles, over the part of the plane the team
    covered (``paper_window``), captioned "(a)" beneath; no title, no other panel."""
    t_end = float(series["t"][-1]) if len(series["t"]) else 0.0
    box = paper_window(series, truth.polylines(t_end), truth.window)
    fig, ax = plt.subplots(figsize=(3.6, 3.6 * min(max(box.height / box.width, 0.5), 1.5) + 0.5))
    _boundary_and_estimate(ax, series, truth)
    xy = series["true_xy"]
    for i in range(xy.shape[1]):
        ax.plot(xy[:, i, 0], xy[:, i, 1], "-.", color=PAPER_TRACK_COLOUR, lw=1.0,
                label="robots" if i == 0 else None)
        ax.plot(*xy[0, i], "^", mfc="none", mec="k", ms=7)
        ax.plot(*xy[-1, i], "o", mfc="none", mec="k", ms=10)
        ax.plot(*xy[-1, i], "^", color=PAPER_TRACK_COLOUR, ms=5)
    _plane(ax, box, units)
    ax.set_xlabel(f"{units.axis('x', units.length)}\n({letter})")
    handles, labels = ax.get_legend_handles_labels()
    handles += [Line2D([], [], marker="^", mfc="none", mec="k", ls="none", ms=7)]
    handles += [(Line2D([], [], marker="o", mfc="none", mec="k", ls="none", ms=10),
                 Line2D([], [], marker="^", color=PAPER_TRACK_COLOUR, ls="none", ms=5))]
    ax.legend(handles=handles, labels=[*labels, "start", "end"], loc="best", fontsize=7,
              framealpha=0.85)
    save_figure(fig, path)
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
    save_figure(fig, path)
    plt.close(fig)


def plot_gyre_panels(path: Path, series: dict, fields: list[tuple[float, np.ndarray,
                     np.ndarray, np.ndarray]], title: str, roles: Sequence[str],
                     units: Units = METRES, T: float | None = None) -> None:
    """Fig. 5, laid out as the paper's: two rows of four FTLE panels (smooth,
    ``figures.groundtruth.draw_field``), each captioned "(a) t = 0.8" beneath, the straddlers'
    tracks so far in black, the estimate in white, one colour bar for every panel in 1/time,
    the FTLE's integration time ``T`` in the title.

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
        image = draw_field(ax, x, y, field, vmin=low, vmax=high)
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
        fig.colorbar(image, ax=axes, shrink=0.9, label=ftle_label(units))
        handles, labels = axes.flat[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside upper right", ncols=2, facecolor="0.6")
    fig.suptitle(title if T is None else
                 f"{title}\nFTLE over an integration time T = {T:g} {units.time_text}")
    save_figure(fig, path)
    plt.close(fig)
