"""Dask's and tornado's loggers in this process, which a sweep's quiet close and its embedded
cluster's workers silence (docs/design.md "Studies: many runs")."""

from __future__ import annotations

import logging

__all__ = ["SHUTDOWN_LOGGERS", "shutdown_loggers"]

SHUTDOWN_LOGGERS = ("distributed", "tornado")
"""The loggers that report, with tracebacks, the connections a close after an interrupt breaks
(an ``as_completed`` task still waiting on the scheduler)."""


def shutdown_loggers() -> list[logging.Logger]:
    """Dask's and tornado's loggers in this process, each by name (Dask's logging set-up gives
    some of their children levels of their own)."""
    return [logging.getLogger(name) for name in [*SHUTDOWN_LOGGERS,
                                                 *logging.root.manager.loggerDict]
            if name.split(".")[0] in SHUTDOWN_LOGGERS]
