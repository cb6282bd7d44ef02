"""What every test shares: headless figures, worlds that are closed after use, and a SIGINT the
test processes' children can receive.

MPLBACKEND is set before anything imports matplotlib, so that no test can open a
window whichever module draws first (``testbed.figures.style`` selects Agg too).

A suite started as a background job of a shell (``make test &``, a CI runner's job without a
terminal) inherits SIGINT ignored, and so would every command a test starts: the tests that send
a command SIGINT, as a user's Ctrl-C, would see it ignored (``testbed.os_signals`` keeps an
ignored signal ignored, as ``nohup`` asks) and the command run on. Python's own handler is put
back here, so that the commands start with SIGINT at its default, as from a terminal.
"""

import os
import signal
import sys

import pytest

os.environ["MPLBACKEND"] = "Agg"
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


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
