"""The camera network's localizer as a node, from recorded footage: ``testbed localize FOOTAGE
--calibration FILE --publish`` (docs/hardware.md "The camera network from footage").

Each frame of the footage is localized as ``testbed localize`` localizes it
(``testbed.cameras.replay.localized_frames``, the same code, the same fixes) and every robot
seen in it goes out on ``/robot_<i>/pose`` (``PoseStamped``, stamped at the frame's time, frame
``arena``); a robot a frame does not show gets no pose for that frame, as a camera that does not
see it gives none. The first frame goes out once every robot's pose topic has a reader (the
base station). Two clocks: ``realtime``, frame j at (t_j - t_0) wall seconds after the first, the
footage's pace; ``lockstep``, each frame once every reader has acknowledged the last (as fast as
the readers take them).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np
from cyclonedds.util import duration

from testbed.cameras.replay import LocalizedFrame
from testbed.errors import UsageError
from testbed.transport.dds import participant, writer
from testbed.transport.messages import PoseStamped, pose_message, robot_topic

__all__ = ["PublishStats", "publish_frames"]

ACK_TIMEOUT = 5.0
"""Lockstep: wall seconds a frame waits for its readers' acknowledgements before it goes on
(a reader that died is unmatched within its lease and waits for nothing)."""
POLL = 0.02
"""Wall seconds between looks for the pose topics' readers."""


@dataclass
class PublishStats:
    """What a publication did: ``frames`` published, ``poses`` written, ``wall_seconds`` from
    the first frame to the last, ``cpu_seconds`` of the process over the same span,
    ``lateness`` (s) of each frame against its schedule (real time; 0 in lockstep)."""

    frames: int = 0
    poses: int = 0
    wall_seconds: float = 0.0
    cpu_seconds: float = 0.0
    lateness: list[float] = field(default_factory=list)


def publish_frames(frames: Iterator[LocalizedFrame], robots: int, domain: int, clock: str,
                   startup_timeout: float, seen: Callable[[LocalizedFrame], None] = lambda f: None
                   ) -> PublishStats:
    """Publish each of ``frames`` (``robots`` robots) on domain ``domain`` at ``clock``'s pace
    (module docstring), handing each to ``seen`` once published; UsageError when some robot's
    pose topic has no reader within ``startup_timeout`` wall seconds."""
    dp = participant(domain, fast_acks=clock == "lockstep")
    writers = [writer(dp, robot_topic(i, "pose"), PoseStamped) for i in range(robots)]
    _wait_for_readers(writers, startup_timeout, domain)
    stats = PublishStats()
    first: tuple[float, float] | None = None
    cpu = time.process_time()
    for frame in frames:
        now = time.monotonic()
        if first is None:
            first = (now, frame.t)
        if clock == "realtime":
            due = first[0] + (frame.t - first[1])
            if due > now:
                time.sleep(due - now)
            stats.lateness.append(max(time.monotonic() - due, 0.0))
        else:
            stats.lateness.append(0.0)
        for i in np.flatnonzero(frame.fresh):
            writers[i].write(pose_message(frame.t, frame.pose[i]))
            stats.poses += 1
        if clock == "lockstep":
            for w in writers:
                w.wait_for_acks(duration(seconds=ACK_TIMEOUT))
        stats.frames += 1
        seen(frame)
    if first is not None:
        stats.wall_seconds = time.monotonic() - first[0]
    stats.cpu_seconds = time.process_time() - cpu
    for w in writers:  # the last frame reaches its readers before the process goes
        w.wait_for_acks(duration(seconds=ACK_TIMEOUT))
    return stats


def _wait_for_readers(writers: list, timeout: float, domain: int) -> None:
    deadline = time.monotonic() + timeout
    while True:
        missing = [i for i, w in enumerate(writers) if not w.get_matched_subscriptions()]
        if not missing:
            return
        if time.monotonic() > deadline:
            raise UsageError(f"no reader of /robot_<i>/pose for robot(s) {missing} within "
                             f"{timeout:g} s; start the base station first (`testbed "
                             f"base-station SCENARIO --domain {domain}`)")
        time.sleep(POLL)
