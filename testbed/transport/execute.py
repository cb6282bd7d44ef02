"""A run over a transport, written as the usual run directory (docs/hardware.md "Running a
scenario over ROS 2"): ``testbed.run.rundir.execute`` with the onboard software reached through
the transport, what the transport measured added to ``run.npz`` and ``summary.json``, and, when
asked, the run as a ROS 2 bag beside them (``run.mcap``, ``testbed.transport.bag``)."""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path

from testbed.run.recorder import atomic_directory
from testbed.run.rundir import recording_footage, summarize, write_run
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.settings.scenario import Scenario
from testbed.transport.transports import TRANSPORTS

__all__ = ["execute_over"]


def execute_over(scn: Scenario, out: Path, transport: str, settings, *, progress: bool = False,
                 force: bool = False, figures: bool = True, video: bool = False,
                 footage: bool = False, mcap: bool = False) -> dict:
    """Run ``scn`` over ``transport`` (its ``settings``) and write ``out`` atomically; returns
    the summary. ``video`` adds ``video.mp4``; ``mcap`` (a transport that keeps its messages,
    ``log``) adds ``run.mcap``. Nothing is left in place when the run stops halfway (Ctrl-C, a
    node that will not start)."""
    spec = TRANSPORTS.get(transport)
    with build_world(scn) as world, atomic_directory(out, force=force) as tmp:
        with (spec.build(world, settings) as link,
              recording_footage(world, tmp / "footage.mkv") if footage else nullcontext()):
            record = run_world(world, progress, link.decide)
        summary = summarize(world, record)
        link.annotate(record.series, summary)
        write_run(tmp, world, record, summary, progress=progress, figures=figures, video=video)
        if mcap:
            from testbed.transport.bag import write_bag  # mcap only when asked for

            write_bag(tmp / "run.mcap", world, record, link.log)
    return summary
