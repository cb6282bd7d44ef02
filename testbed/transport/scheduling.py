"""How a process of the bus keeps a period's critical path short (docs/hardware.md "The
latency's tail"): Python's cyclic garbage collector out of the periods, and, when asked and
permitted, a real-time scheduling priority.

``settle`` runs once after set-up: a full collection, every object then alive moved out of the
collector's reach (``gc.freeze``: the set-up's many objects are never walked again) and the
automatic collection off. ``collect_due`` is the automatic collection done by hand, at a moment
no one waits for (a node after writing its command, the world before it sleeps to its next
period): on the collector's own thresholds, so memory stays bounded as before (a little more
often for the oldest generation, which CPython also holds back until its pending objects are a
quarter of the long-lived ones). ``unsettle`` gives the process
its automatic collection back.

``raised_priority(priority)``: ``SCHED_FIFO`` at ``priority`` (1-99) for a context, which needs
the privilege (root, ``CAP_SYS_NICE`` or an ``RLIMIT_RTPRIO``); it fails soft, saying what it
did. Every process of a run at one priority: a woken node then waits for the world to finish
its write instead of preempting it, and the machine's other jobs preempt neither.
"""

from __future__ import annotations

import gc
import os
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["settle", "collect_due", "unsettle", "raised_priority"]


def settle() -> None:
    """After set-up: collect, freeze what is alive, automatic collection off (module
    docstring)."""
    gc.collect()
    gc.freeze()
    gc.disable()


def collect_due() -> None:
    """About the collection the automatic collector would have run by now, if any: the youngest
    generation once its count reaches its threshold, an older one as its own count would (the
    oldest without CPython's long-lived gate: as often or more, never less)."""
    counts, thresholds = gc.get_count(), gc.get_threshold()
    if counts[0] < thresholds[0]:
        return
    generation = 0
    while generation < 2 and counts[generation + 1] + 1 >= thresholds[generation + 1]:
        generation += 1
    gc.collect(generation)


def unsettle() -> None:
    """Automatic collection back on, the frozen objects collectable again."""
    gc.unfreeze()
    gc.enable()


@contextmanager
def raised_priority(priority: int | None) -> Iterator[str]:
    """This process at ``SCHED_FIFO`` ``priority`` for the context (None: unchanged), its
    scheduling as before after it; yields what it did, one line for the run's summary or the
    node's log: the policy taken, or why not (normal scheduling kept)."""
    if priority is None:
        yield "normal scheduling"
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as err:  # no privilege (root, CAP_SYS_NICE or RLIMIT_RTPRIO)
        refused = err.strerror
    else:
        refused = None
    if refused is not None:  # yielded outside the handler: the context's errors are its own
        yield f"normal scheduling (SCHED_FIFO {priority} not permitted: {refused})"
        return
    try:
        yield f"SCHED_FIFO {priority}"
    finally:
        os.sched_setscheduler(0, policy, param)
