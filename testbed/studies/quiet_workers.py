"""The embedded cluster's workers log only CRITICAL (docs/design.md "Studies: many runs"): a
task that fails is the sweep's error row, and a worker's heartbeat to a scheduler that a Ctrl-C
closed printed its traceback after the interrupt's one line. Imported only when a sweep starts
its cluster, as Dask is."""

from __future__ import annotations

import logging

from distributed import WorkerPlugin

from testbed.studies.dask_loggers import shutdown_loggers

__all__ = ["QuietWorkers"]


class QuietWorkers(WorkerPlugin):
    """Sets each worker's Dask and tornado loggers to CRITICAL when it joins."""

    def setup(self, worker) -> None:
        for logger in shutdown_loggers():
            logger.setLevel(logging.CRITICAL)
