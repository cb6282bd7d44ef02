"""The transports by name (docs/design.md "Registries"): how the world hands each period to the
teams' onboard software. ``inprocess`` calls it (``testbed.run.runner.decide``); ``ros2`` sends
it to one node process per robot over DDS (``testbed.transport.bus``). A transport's ``build``
takes the world and its settings and gives a ``Link``, a context manager whose ``decide`` the run
loop calls (``testbed.run.runner.run_world``); the context starts and stops whatever the
transport needs. A transport from another package registers under ``lcs_testbed.transports``.
"""

from __future__ import annotations

from typing import Protocol

from testbed.registry import Registry, Spec
from testbed.run.runner import Decision, Sensing, decide
from testbed.run.world import World
from testbed.transport.settings import InProcessSettings, Ros2Settings

__all__ = ["TRANSPORTS", "InProcess", "Link"]


class Link(Protocol):
    """A transport's hold on a run: ``decide`` is the onboard software's turn each period
    (``testbed.run.runner.decide``), ``annotate`` adds what the transport measured to the run's
    series and summary once it has ended."""

    def decide(self, world: World, sensing: Sensing) -> Decision: ...

    def annotate(self, series: dict, summary: dict) -> None: ...


class InProcess:
    """The onboard software called in the world's process: nothing to start, nothing to add."""

    def __init__(self, world: World, settings: InProcessSettings) -> None:
        self.decide = decide

    def __enter__(self) -> InProcess:
        return self

    def __exit__(self, *exc) -> None:
        pass

    def annotate(self, series: dict, summary: dict) -> None:
        pass


def _ros2(world: World, settings: Ros2Settings):
    from testbed.transport.bus import Bus  # cyclonedds only when asked for

    return Bus(world, settings)


TRANSPORTS: Registry[Spec] = Registry("transport", "lcs_testbed.transports")
"""The transports, by the name ``testbed run --transport`` takes."""
TRANSPORTS.register(Spec("inprocess", InProcessSettings, InProcess))
TRANSPORTS.register(Spec("ros2", Ros2Settings, _ros2))
