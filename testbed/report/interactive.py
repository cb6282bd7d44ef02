"""The interactive plots of a run's page: the error over time and the trajectories, with zoom,
pan and hover, drawn by Bokeh (docs/design.md "Reports"). Bokeh is made for plots in a browser
page and embeds them in static HTML with its JavaScript inline (``bokeh.embed.components``,
``Resources(mode="inline")``), so the page stays one file that works from its folder, offline,
with no server; it is also what Dask's dashboard already uses. Where Bokeh is not installed
the page draws the same panels as pictures (``available``)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from testbed.figures.style import Units

__all__ = ["MAX_SAMPLES", "available", "interactive_plots"]

MAX_SAMPLES = 4000
"""The most samples a line of an interactive plot carries (every k-th, k the least that fits):
a long run's page stays small and quick."""
ROLE_COLOURS = {"L": "#1f77b4", "C": "#2ca02c", "R": "#ff7f0e", "S": "#9467bd"}
"""``figures.style.ROLE_COLOURS`` as the browser writes them."""
TOOLS = "pan,wheel_zoom,box_zoom,reset,save"
MAP_PIXELS = 560
"""The longer side of the trajectories' frame, pixels."""


def available() -> bool:
    """Whether Bokeh is installed (the interactive plots need it)."""
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return False
    return True


def _every(n: int) -> slice:
    return slice(None, None, max(1, -(-n // MAX_SAMPLES)))


def _errors(series: dict, units: Units, d_min: float | None):
    from bokeh.models import BoxAnnotation, HoverTool, Span
    from bokeh.plotting import figure

    fig = figure(height=300, sizing_mode="stretch_width", tools=TOOLS,
                 x_axis_label=units.axis("time t", units.time),
                 y_axis_label=units.axis("distance to the truth", units.length))
    t = series["t"]
    keep = _every(len(t))
    renderers = []
    for j in range(series["c_error"].shape[1]):
        renderers.append(fig.line(t[keep], series["c_error"][keep, j], color=ROLE_COLOURS["C"],
                                  line_width=1.5, legend_label="C (tracker)"))
    if "estimate_error" in series:
        for j in range(series["estimate_error"].shape[1]):
            renderers.append(fig.line(t[keep], series["estimate_error"][keep, j], color="red",
                                      line_dash="dashed", line_width=1.5,
                                      legend_label="estimate"))
    if "straddle_ok" in series and len(t) > 1:
        lost = ~np.all(series["straddle_ok"], axis=1)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], lost.astype(int), [0]])))
        step = float(t[1] - t[0])
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            fig.add_layout(BoxAnnotation(left=float(t[a]), right=float(t[b - 1]) + step,
                                         fill_color="grey", fill_alpha=0.25))
    if d_min is not None:
        fig.add_layout(Span(location=d_min, dimension="width", line_dash="dotted",
                            line_color="black"))
    fig.add_tools(HoverTool(renderers=renderers, mode="vline",
                            tooltips=[("t", "@x{0.00}"), ("distance", "@y{0.0000e}")]))
    fig.legend.location = "top_left"
    fig.legend.click_policy = "hide"
    return fig


def _frame(width: float, height: float) -> tuple[int, int]:
    """The plot's frame in pixels for a window ``width`` x ``height``: one unit of x as long as
    one of y (a circle stays round), at most ``MAP_PIXELS`` on its longer side."""
    if not (width > 0 and height > 0):
        return MAP_PIXELS, MAP_PIXELS
    scale = MAP_PIXELS / max(width, height)
    return max(120, round(width * scale)), max(120, round(height * scale))


def _tracks(series: dict, roles: Sequence[str], boundary: list[np.ndarray], units: Units,
            window: tuple[float, float, float, float] | None):
    from bokeh.models import ColumnDataSource, HoverTool
    from bokeh.plotting import figure

    if window is None:
        xy = series["true_xy"].reshape(-1, 2)
        window = (float(np.nanmin(xy[:, 0])), float(np.nanmax(xy[:, 0])),
                  float(np.nanmin(xy[:, 1])), float(np.nanmax(xy[:, 1])))
    width, height = _frame(window[1] - window[0], window[3] - window[2])
    fig = figure(frame_width=width, frame_height=height, tools=TOOLS,
                 x_range=window[:2], y_range=window[2:],
                 x_axis_label=units.axis("x", units.length),
                 y_axis_label=units.axis("y", units.length))
    for k, line in enumerate(boundary):
        fig.line(line[:, 0], line[:, 1], color="black", line_width=2,
                 legend_label="boundary" if k == 0 else None)
    t, xy = series["t"], series["true_xy"]
    keep = _every(len(t))
    hovered = []
    for i, role in enumerate(roles):
        source = ColumnDataSource({"x": xy[keep, i, 0], "y": xy[keep, i, 1], "t": t[keep],
                                   "robot": [f"{i} ({role})"] * len(t[keep])})
        colour = ROLE_COLOURS.get(role, "grey")
        hovered.append(fig.line("x", "y", source=source, color=colour, line_width=1.5,
                                legend_label=role))
        fig.scatter([xy[0, i, 0]], [xy[0, i, 1]], marker="triangle", size=10, color=colour,
                    line_color="black", legend_label="start")
        fig.scatter([xy[-1, i, 0]], [xy[-1, i, 1]], marker="circle", size=9, color=colour,
                    line_color="black", legend_label="end")
    if "estimate_xy" in series:
        estimate = series["estimate_xy"]
        for k in range(estimate.shape[1]):
            fig.line(estimate[keep, k, 0], estimate[keep, k, 1], color="red",
                     line_dash="dashed", line_width=1.5, legend_label="estimate")
    fig.add_tools(HoverTool(renderers=hovered, tooltips=[
        ("robot", "@robot"), ("t", "@t{0.00}"), ("x, y", "@x{0.000}, @y{0.000}")]))
    fig.legend.click_policy = "hide"
    fig.add_layout(fig.legend[0], "right")
    fig.match_aspect = True  # a wheel or box zoom keeps one unit of x as long as one of y
    return fig


def interactive_plots(series: dict, roles: Sequence[str], boundary: list[np.ndarray],
                      units: Units, d_min: float | None,
                      window: tuple[float, float, float, float] | None) -> tuple[str, str, str]:
    """The page's HTML for Bokeh (its JavaScript, inline) and the two plots: the error over
    time (``c_error``, ``estimate_error``, straddle losses shaded, ``d_min`` dotted; as
    ``figures.errors.draw_errors``) and the trajectories over the ``boundary`` polylines in
    ``window`` (xmin, xmax, ymin, ymax), hover giving each robot's t and position. Returns
    (head, errors, tracks)."""
    from bokeh.embed import components
    from bokeh.resources import Resources

    script, (errors, tracks) = components([_errors(series, units, d_min),
                                           _tracks(series, roles, boundary, units, window)])
    head = Resources(mode="inline", components=["bokeh"]).render_js() + script
    return head, errors, tracks
