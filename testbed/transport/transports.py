"""The transports by name (docs/design.md "Registries"): how the world hands each period to the
teams' onboard software. ``inprocess`` calls it (``testbed.run.runner.decide``); ``ros2`` sends
it to one node process per robot over DDS (``testbed.transport.bus``). A transport's ``build``
takes the world and its settings and gives a ``Link``, a context manager whose ``decide`` the run
loop calls (``testbed.run.runner.run_world``); the context starts and stops whatever the
transport needs. A transport from another package registers under ``lcs_testbed.transports``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from testbed.errors import UsageError
from testbed.registry import Registry, Spec
from testbed.run.runner import Decision, Sensing, decide
from testbed.run.world import World
from testbed.transport.settings import InProcessSettings, Ros2Settings

__all__ = ["TRANSPORTS", "InProcess", "Link", "TransportSpec", "domain_id", "priority_of"]


@dataclass(frozen=True)
class TransportSpec(Spec):
    """A transport: ``build(world, settings)`` gives its ``Link``; ``configure(launch,
    **options)`` its settings from the ``testbed run`` options it takes (``options``, names
    without the dashes; another transport's option is refused), ``launch`` being the run's
    scenario arguments (scenario, --set, --seed) for nodes it starts. Capabilities: ``seeds``,
    it runs a batch of seeds in one process (``--seeds``); ``video``, it writes ``video.mp4``."""

    configure: Callable[..., Any] = lambda launch, **options: None
    options: tuple[str, ...] = ()
    seeds: bool = False
    video: bool = False


def domain_id(text: str | None) -> int:
    """A DDS domain id, 0 ... 232 (ROS 2's range), from ``text``, else from $ROS_DOMAIN_ID,
    else 0; UsageError for anything else."""
    text = os.environ.get("ROS_DOMAIN_ID", "0") if text is None else text
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 232:
        raise UsageError(f"the DDS domain must be an integer 0 ... 232, got {text!r}",
                         key="--domain / ROS_DOMAIN_ID")
    return value


def priority_of(text: str | None) -> int | None:
    """A SCHED_FIFO priority, 1 ... 99, from ``text`` (None: none asked for); UsageError for
    anything else."""
    if text is None:
        return None
    try:
        value = int(text)
    except ValueError:
        value = 0
    if not 1 <= value <= 99:
        raise UsageError(f"the priority must be an integer 1 ... 99, got {text!r}",
                         key="--priority")
    return value


def _ros2_settings(launch: tuple[str, ...], *, domain: str | None = None,
                   clock: str | None = None, nodes: str | None = None,
                   mcap: bool = False, priority: str | None = None) -> Ros2Settings:
    return Ros2Settings(domain=domain_id(domain), clock=clock or "lockstep",
                        launch=None if nodes == "external" else launch, record=mcap,
                        priority=priority_of(priority))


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


TRANSPORTS: Registry[TransportSpec] = Registry("transport", "lcs_testbed.transports",
                                               TransportSpec)
"""The transports, by the name ``testbed run --transport`` takes."""
TRANSPORTS.register(TransportSpec("inprocess", InProcessSettings, InProcess,
                                  configure=lambda launch: InProcessSettings(), seeds=True,
                                  video=True))
TRANSPORTS.register(TransportSpec("ros2", Ros2Settings, _ros2, configure=_ros2_settings,
                                  options=("clock", "domain", "nodes", "mcap", "priority")))
