"""What every test shares: headless figures, and worlds that are closed after use.

MPLBACKEND is set before anything imports matplotlib, so that no test can open a
window whichever module draws first (``testbed.figures.style`` selects Agg too).
"""

import os
import sys

import pytest

os.environ["MPLBACKEND"] = "Agg"


@pytest.fixture(autouse=True)
def _close_figures():
    """Close every pyplot figure a test left open."""
    yield
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")


@pytest.fixture
def make_world():
    """``make_world(name, *overrides, seed=None)`` builds a scenario's world (docs/design.md);
    every world it built is closed when the test ends, pass or fail."""
    # Imported here, not at the top, so that the robots-only tests never load the testbed.
    from testbed.run.world import build_world
    from testbed.settings.scenario import load_scenario

    worlds = []

    def make(name, *overrides, seed=None):
        worlds.append(build_world(load_scenario(name, list(overrides), seed)))
        return worlds[-1]

    yield make
    for world in worlds:
        world.close()
