"""Figures fit for a paper (docs/design.md "Figures"): units on every axis, legends and colour
bars, the paper's Fig. 5 layout, no overlapping text, --format vector copies."""

import numpy as np
import pytest
from matplotlib.text import Text

from testbed.cli import main
from testbed.figures import style
from testbed.figures.plots import plot_gyre_panels, plot_phase_portrait
from testbed.figures.quantities import quantity_unit
from testbed.figures.style import Units, plt, use_formats
from testbed.run.world import build_flow
from testbed.settings.scenario import load_scenario

PAPER = Units("", "")


@pytest.fixture
def drawn(monkeypatch):
    """The figures the plot functions draw, kept open instead of closed."""
    figures = []
    monkeypatch.setattr(plt, "close", figures.append)
    return figures


@pytest.fixture(autouse=True)
def _png_only():
    yield
    use_formats("png")


def _undrawn_ticks(fig) -> set[int]:
    """The tick labels of ``fig`` at locations outside their axis' view: not drawn."""
    found = set()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                if not lo - 1e-9 * (hi - lo) <= tick.get_loc() <= hi + 1e-9 * (hi - lo):
                    found.update((id(tick.label1), id(tick.label2)))
    return found


def _texts(fig):
    """Every visible piece of text of ``fig`` with its extent in pixels."""
    fig.canvas.draw()  # laid out at the figure's own resolution, not the file's
    renderer = fig.canvas.get_renderer()
    undrawn = _undrawn_ticks(fig)
    found = {id(t): t for t in fig.findobj(Text)
             if t.get_visible() and t.get_text().strip() and id(t) not in undrawn}
    return [(t.get_text(), t.get_window_extent(renderer)) for t in found.values()]


def _no_overlap(fig):
    texts = [(s, box) for s, box in _texts(fig) if box.width > 0]
    for i, (a, box_a) in enumerate(texts):
        for b, box_b in texts[i + 1:]:
            assert not box_a.overlaps(box_b), f"{a!r} overlaps {b!r}"


def test_a_run_figure_draws_the_tracks_over_the_flow_at_print_resolution(tmp_path, drawn):
    from matplotlib.collections import LineCollection
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar
    from PIL import Image

    from testbed.run.rundir import execute

    execute(load_scenario("star", ["duration=10"]), tmp_path / "run")
    fig = drawn[-1]
    (plane,) = fig.axes  # the error over time is on the run's page, once
    assert (plane.get_xlabel(), plane.get_ylabel()) == ("x (m)", "y (m)")
    labels = [t.get_text() for t in plane.get_legend().get_texts()]
    assert labels == ["boundary", "estimate", "L", "C", "R", "start", "end", "flow"]
    assert any(isinstance(c, LineCollection) for c in plane.collections), "streamlines"
    (bar,) = [a for a in plane.artists if isinstance(a, AnchoredSizeBar)]
    assert bar.txt_label.get_text() == "d_min = 0.3 m"
    series = np.load(tmp_path / "run" / "run.npz")
    line = next(ln for ln in plane.get_lines() if ln.get_label() == "C")
    assert np.array_equal(line.get_xydata(), series["true_xy"][:, 1])
    with Image.open(tmp_path / "run" / "trajectories.png") as png:
        assert png.size[0] == round(fig.get_size_inches()[0] * style.PRINT_DPI) == 1860
        assert png.info["dpi"] == pytest.approx((300, 300), abs=0.1)
    _no_overlap(fig)


def test_fig1_is_drawn_as_the_papers_panel_not_the_run_plot(tmp_path, drawn):
    from testbed.figures.plots import plot_paper_trajectories
    from testbed.run.rundir import execute

    execute(load_scenario("sine", ["duration=20"]), tmp_path / "run", figures=False)
    from testbed.groundtruth.truth import TruthRecord

    series = dict(np.load(tmp_path / "run" / "run.npz"))
    truth = TruthRecord.load(tmp_path / "run" / "truth.npz")
    plot_paper_trajectories(tmp_path / "fig1a.png", series, truth, "a")
    fig = drawn[-1]
    (ax,) = fig.axes
    assert ax.get_title() == "" and not fig.get_suptitle()
    assert ax.get_xlabel() == "x (m)\n(a)"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["boundary", "estimate", "robots", "start", "end"]
    tracks = [ln for ln in ax.get_lines() if ln.get_linestyle() == "-."]
    assert len(tracks) == 3 and all(ln.get_color() == "tab:blue" for ln in tracks)
    # the part of the plane the team covered, not the whole, mostly empty, arena
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    xy = series["true_xy"].reshape(-1, 2)
    assert x0 <= xy[:, 0].min() and xy[:, 0].max() <= x1
    assert y0 <= xy[:, 1].min() and xy[:, 1].max() <= y1
    assert (x1 - x0) * (y1 - y0) < 0.5 * truth.window.width * truth.window.height
    _no_overlap(fig)


def test_an_ftle_figure_is_smooth_in_1_per_time_with_continuous_ridges(tmp_path):
    from matplotlib.image import AxesImage
    from matplotlib.text import Text

    from testbed.figures import groundtruth

    x, y = np.linspace(0, 2, 101), np.linspace(0, 1, 51)
    gx, gy = np.meshgrid(x, y)
    field = np.exp(-((np.hypot(gx - 1.0, gy - 0.5) - 0.3) / 0.04) ** 2)
    # its ridge, the circle, in six pieces with gaps of two grid steps (0.04) between them
    angle = np.linspace(0, 2 * np.pi, 601)[:-1]
    ring = np.stack([1.0 + 0.3 * np.cos(angle), 0.5 + 0.3 * np.sin(angle)], axis=-1)
    pieces = [ring[k * 100:k * 100 + 87] for k in range(6)]
    figures = []
    saved = groundtruth.save_figure
    groundtruth.save_figure = lambda fig, path: figures.append(fig) or saved(fig, path)
    try:
        groundtruth.plot_ftle(tmp_path / "ftle.png", x, y, field, pieces, "ring",
                              Units("m", "s"), 2.5)
    finally:
        groundtruth.save_figure = saved
    fig = figures[-1]
    ax, bar = fig.axes
    assert bar.get_ylabel() == "forward FTLE (1/s)"
    (image,) = [a for a in ax.get_children() if isinstance(a, AxesImage)]
    assert image.get_interpolation() == "bilinear", "no visible blocks"
    curves = [ln for ln in ax.get_lines()]
    assert len(curves) == 1, "one continuous curve"
    assert ax.get_title() == "ring (1 ridge curves)"
    texts = [t.get_text() for t in ax.findobj(Text)]
    assert "integration time T = 2.5 s" in texts


def test_joined_ridges_close_facing_gaps_only():
    from testbed.groundtruth.ridges import joined_ridges

    angle = np.linspace(0, 2 * np.pi, 361)[:-1]
    ring = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    arcs = [ring[k * 60:k * 60 + 57] for k in range(6)]  # gaps of 4 degrees, 0.07
    (whole,) = joined_ridges(arcs, gap=0.1)
    assert len(whole) == sum(len(a) for a in arcs)
    assert len(joined_ridges(arcs, gap=0.05)) == 6, "a gap wider than allowed stays"
    # two ends near each other but side by side, not facing: not joined
    side = [np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[0.0, 0.05], [1.0, 0.05]])]
    assert len(joined_ridges(side, gap=0.1)) == 2
    assert joined_ridges(arcs, gap=0.1, min_length=100.0) == []


def test_fig5_is_laid_out_as_the_papers_panels(tmp_path, drawn):
    times = (0.8, 1.4, 1.8, 2.6, 3.0, 3.2, 3.6, 4.0)
    x, y = np.linspace(0, 100, 21), np.linspace(0, 50, 11)
    field = np.outer(np.ones(11), np.linspace(0, 1, 21))
    t = np.linspace(0, 4, 401)
    series = {"t": t, "true_xy": np.zeros((401, 3, 2)) + 50, "estimate_xy": np.zeros((401, 1, 2))}
    plot_gyre_panels(tmp_path / "fig5.png", series, [(s, x, y, field) for s in times], "Fig. 5",
                     ["L", "C", "R"], PAPER)
    fig = drawn[-1]
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(panels) == 8 and len(fig.axes) == 9  # eight panels and one colour bar
    rows = sorted({round(ax.get_position().y0, 3) for ax in panels})
    assert len(rows) == 2  # two rows of four, as in the paper
    captions = [ax.get_xlabel().splitlines()[-1] for ax in panels]
    assert captions == [f"({c}) t = {s:g}" for c, s in zip("abcdefgh", times, strict=True)]
    assert panels[4].get_xlabel().startswith("x (paper units)")
    assert panels[0].get_ylabel() == "y (paper units)" and panels[1].get_ylabel() == ""
    assert fig.axes[-1].get_ylabel() == "forward FTLE (1/time, paper units)"
    _no_overlap(fig)


def test_fig4_has_axes_and_a_colour_bar(tmp_path, drawn):
    flow = build_flow(load_scenario("double-gyre-static"))
    plot_phase_portrait(tmp_path / "fig4.png", flow, "Fig. 4\n(A = 10)", PAPER)
    fig = drawn[-1]
    ax, bar = fig.axes
    assert ax.get_xlabel() == "x (paper units)" and ax.get_ylabel() == "y (paper units)"
    assert bar.get_ylabel() == "speed |u| (paper units)"
    _no_overlap(fig)


def test_sweep_axes_name_their_units():
    metres, paper = Units("m", "s"), PAPER
    assert quantity_unit("straddle_fraction", metres) == "fraction"
    assert quantity_unit("c_error_mean_dmin", metres) == "d_min"
    assert quantity_unit("c_error_mean", metres) == "m"
    assert quantity_unit("arc_speed", metres) == "m/s"
    assert quantity_unit("radio.latency", metres) == "s"
    assert quantity_unit("radio.latency", paper) == "paper units"
    assert quantity_unit("radio.drop", metres) == "fraction"
    assert quantity_unit("strategy.robots", metres) == "robots"
    assert quantity_unit("flow.a", metres) == ""


def test_format_writes_vector_copies_and_refuses_unknown_ones(tmp_path, capsys):
    assert main(["run", "star", "--set", "duration=2", "--out", str(tmp_path / "r"), "--quiet",
                 "--no-report", "--format", "png,pdf,svg"]) == 0
    out = tmp_path / "r"
    assert (out / "trajectories.pdf").read_bytes().startswith(b"%PDF")
    assert b"<svg" in (out / "trajectories.svg").read_bytes()[:2000]
    assert (out / "trajectories.png").read_bytes().startswith(b"\x89PNG")
    use_formats("png")
    assert main(["run", "star", "--set", "duration=2", "--out", str(tmp_path / "s"),
                 "--format", "png,eps"]) == 2
    assert capsys.readouterr().err.strip().endswith("allowed: png, pdf, svg (comma-separated)")
    assert not (tmp_path / "s").exists()
    assert style.figure_paths(tmp_path / "a.png") == [tmp_path / "a.png"]


def test_the_compare_grid_has_a_legend_and_a_readable_width(tmp_path, drawn):
    from testbed.studies.compare import compare
    from tests.testbed.studies.test_compare import TINY

    compare(["paper"], TINY, (0,), tmp_path / "c", workers=1)
    fig = drawn[-1]
    assert fig.get_size_inches()[0] >= 6.4  # one tracker is not a 416 px strip
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["truth", "L", "C", "R", "start", "end"]
    panels = fig.axes  # one column: the tracker under the last case, each case at its left
    assert panels[-1].get_xlabel() == "paper"
    assert [ax.get_ylabel() for ax in panels] == [case.label for case in TINY.cases]
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    for ax in panels:  # axes with their numbers, and a scale
        assert len(ax.get_xticks()) > 1 and len(ax.get_yticks()) > 1
        (bar,) = [a for a in ax.artists if isinstance(a, AnchoredSizeBar)]
        assert bar.txt_label.get_text().startswith("d_min = ")
    _no_overlap(fig)


def test_the_localization_figure_keeps_mm_and_degrees_apart(drawn):
    from testbed.figures.studies import localization_figure

    rows = [{"sweep": "noise", "pixel_noise": p, "latency": 0.0, "mode": "analytic",
             "position_error_mean": 1e-4 * (1 + p), "heading_error_mean_deg": 0.1 * (1 + p),
             "c_error_mean": 1e-3, "straddle_fraction": 1.0} for p in (0.0, 0.1, 1.0)]
    fig = localization_figure(rows, 0.1)
    for ax in fig.axes:
        label = ax.get_ylabel()
        assert label, "every axis says what it shows"
        assert not ("mm" in label and "degree" in label)
    assert fig.axes[0].get_lines()[0].get_ydata()[-1] == pytest.approx(0.2)  # mm
    assert fig.axes[2].get_lines()[0].get_ydata()[-1] == pytest.approx(0.2)  # degrees
