"""The settings of the transports (docs/hardware.md "Running a scenario over ROS 2")."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

__all__ = ["CLOCKS", "IDLE_TIMEOUT", "Clock", "InProcessSettings", "Ros2Settings"]

IDLE_TIMEOUT = 30.0
"""Wall seconds a node that has started waits for the world's next period before it gives up."""

Clock = Literal["lockstep", "realtime"]
"""What drives a run over the bus: simulated time, the world waiting for every node, or the
wall clock."""
CLOCKS = get_args(Clock)


@dataclass(frozen=True)
class InProcessSettings:
    """The in-process transport has no settings: the onboard software is a function call."""


@dataclass(frozen=True)
class Ros2Settings:
    """domain: the DDS domain (ROS_DOMAIN_ID); clock: lockstep or realtime; node_timeout: wall
    seconds without a command after which a node is a robot lost; startup_timeout: wall seconds
    the world waits for every node it expects; launch: the arguments after ``testbed node
    ROBOT_ID`` with which the world starts each node itself (the scenario, its --set and
    --seed), or None when the nodes are started by hand; record: keep every message of the run
    for its bag (``testbed.transport.bag``); priority: the ``SCHED_FIFO`` priority (1-99) of
    the world's run loop and of the nodes it starts, if the OS permits it, else None (normal
    scheduling; ``testbed.transport.scheduling``)."""

    domain: int = 0
    clock: Clock = "lockstep"
    node_timeout: float = 5.0
    startup_timeout: float = 60.0
    launch: tuple[str, ...] | None = None
    record: bool = False
    priority: int | None = None
