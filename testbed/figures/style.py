"""How every figure is drawn: one headless backend, chosen once, and the project's style.

Figures are files that runs, sweeps and studies write, never windows, so the
non-interactive Agg backend is selected here, before pyplot is first imported,
and every module that draws takes pyplot from here (``from
testbed.figures.style import plt``; docs/design.md). The style starts from
matplotlib's own defaults rather than the user's matplotlibrc, so that a
figure comes out the same on every machine.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (pyplot only once the backend is chosen)

__all__ = ["ESTIMATE_COLOUR", "ROLE_COLOURS", "STYLE", "TRUTH_COLOUR", "plt"]

ROLE_COLOURS = {"L": "tab:blue", "C": "tab:green", "R": "tab:orange", "S": "tab:purple"}
"""The colour of each robot role: straddlers L and R, tracker C, and S for a chain's
straddlers where their side is not shown (docs/trackers.md)."""
TRUTH_COLOUR = "k"
"""The true boundary (analytic curve or traced manifold)."""
ESTIMATE_COLOUR = "r"
"""The team's estimate of the boundary."""

STYLE = {
    "font.size": 10.0,
    "axes.titlesize": "large",
    "axes.labelsize": "medium",
    "legend.fontsize": 8.0,
    "figure.dpi": 100.0,
    "savefig.dpi": 110.0,
    "image.cmap": "viridis",
}
"""rcParams every figure is drawn with (sizes in points, resolutions in dots per inch)."""

plt.style.use("default")
plt.rcParams.update(STYLE)
