"""How every figure is drawn: one headless backend, chosen once, and the project's style.

Figures are files that runs, sweeps and studies write, never windows, so the
non-interactive Agg backend is selected here, before pyplot is first imported,
and every module that draws takes pyplot from here (``from
testbed.figures.style import plt``; docs/design.md). The style starts from
matplotlib's own defaults rather than the user's matplotlibrc, so that a
figure comes out the same on every machine.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (pyplot only once the backend is chosen)

__all__ = ["ESTIMATE_COLOUR", "FORMATS", "PAPER_UNIT_FLOWS", "PRINT_DPI", "ROLE_COLOURS", "STYLE",
           "TRUTH_COLOUR", "Units", "figure_paths", "flow_units", "plt", "save_figure",
           "flow_settings_units", "use_formats"]

ROLE_COLOURS = {"L": "tab:blue", "C": "tab:green", "R": "tab:orange", "S": "tab:purple"}
"""The colour of each robot role: straddlers L and R, tracker C, and S for a chain's
straddlers where their side is not shown (docs/trackers.md)."""
TRUTH_COLOUR = "k"
"""The true boundary (analytic curve or traced manifold)."""
ESTIMATE_COLOUR = "r"
"""The team's estimate of the boundary."""

PRINT_DPI = 300.0
"""The resolution every figure file is written at, dots per inch: print resolution."""

STYLE = {
    "font.size": 10.0,
    "axes.titlesize": "large",
    "axes.labelsize": "medium",
    "legend.fontsize": 8.0,
    "figure.dpi": 100.0,
    "figure.constrained_layout.use": True,
    "savefig.dpi": PRINT_DPI,
    "image.cmap": "viridis",
    "svg.fonttype": "none",
    "pdf.fonttype": 42,
}
"""rcParams every figure is drawn with (sizes in points, resolutions in dots per inch):
constrained layout, so that titles, labels and colour bars never overlap; text kept as text in
SVG and PDF copies."""

PAPER_UNIT_FLOWS = ("double-gyre", "wind-double-gyre")
"""Flows defined in the paper's own units (docs/design.md "Units, frames, rates"); every other
flow, and any flow mapped into the arena, is in metres and seconds."""


class Units(NamedTuple):
    """The length and time units of a scenario, as axis labels write them."""

    length: str
    time: str

    def axis(self, what: str, unit: str) -> str:
        """``what (unit)``, or ``what (paper units)`` when the unit is the paper's."""
        return f"{what} ({unit})" if unit else f"{what} (paper units)"

    @property
    def rate(self) -> str:
        """The unit of a rate (an FTLE): 1/s, or one over the paper's time unit."""
        return f"1/{self.time}" if self.time else "1/time, paper units"

    @property
    def time_text(self) -> str:
        """The time unit as a figure writes it after a number: "s" or "(paper units)"."""
        return self.time or "(paper units)"


def flow_units(slug: str, mapped: bool) -> Units:
    """The units of a scenario whose flow is ``slug``, ``mapped`` into the arena or not:
    metres and seconds, or the paper's units for a gyre in its own frame."""
    return Units("", "") if slug in PAPER_UNIT_FLOWS and not mapped else Units("m", "s")


def flow_settings_units(flow) -> Units:
    """The units of a scenario's ``[flow]`` settings (``testbed.settings.scenario.FlowSettings``:
    ``flow_units`` of its slug, mapped when it has a transform)."""
    return flow_units(flow.slug, flow.transform is not None)


plt.style.use("default")
plt.rcParams.update(STYLE)

FORMATS = ("png", "pdf", "svg")
"""The formats a figure can be written in: PNG always (the reports show it), PDF and SVG as
vector copies beside it (``--format png,pdf,svg``)."""
_chosen: list[str] = ["png"]


def use_formats(text: str) -> tuple[str, ...]:
    """Choose the formats of every figure this process writes from ``--format`` (comma-
    separated); ValueError names an unknown one and the allowed ones."""
    names = [name.strip().lower() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in FORMATS]
    if not names or unknown:
        raise ValueError(f"--format {text!r}: allowed: {', '.join(FORMATS)} (comma-separated)")
    _chosen[:] = ["png", *(name for name in FORMATS[1:] if name in names)]
    return tuple(_chosen)


def figure_paths(path: Path) -> list[Path]:
    """``path`` and its copies in the other chosen formats (the same name, their suffixes)."""
    path = Path(path)
    own = path.suffix.lstrip(".")
    return [path, *(path.with_suffix(f".{name}") for name in _chosen if name != own)]


def save_figure(fig, path: Path, **options) -> list[Path]:
    """Write ``fig`` to ``path`` and its copies in the chosen formats; returns their paths."""
    paths = figure_paths(path)
    for target in paths:
        fig.savefig(target, format=target.suffix.lstrip("."), **options)
    return paths
