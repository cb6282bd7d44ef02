"""The Dask client a sweep runs on: an embedded LocalCluster or a ``--scheduler``, started
deaf to Ctrl-C and closed quietly while an error unwinds (docs/design.md "Studies: many runs")."""

from __future__ import annotations

import logging
import os
import re
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from testbed.errors import UsageError
from testbed.studies.dask_loggers import shutdown_loggers

__all__ = ["SCHEDULER_ADDRESS", "SWEEP_EXTRA", "WORKER_TIMEOUT", "close_client", "deaf_workers",
           "import_distributed", "open_client"]

log = logging.getLogger(__name__)

SWEEP_EXTRA = "pip install 'lcs-testbed[sweep]'"
"""How to install Dask's distributed scheduler, an extra of the package (README "Install")."""

SCHEDULER_ADDRESS = re.compile(r"(?:(?:tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.-]+):(\d{1,5})")
"""A ``--scheduler`` address: [tcp:// or tls://]HOST:PORT, HOST a name, IPv4 or [IPv6]."""
WORKER_TIMEOUT = 30.0
"""Seconds a ``--scheduler`` has to offer its first worker before the sweep gives up."""


def import_distributed():
    """``dask.distributed``, or a UsageError saying how to install it: the scheduler is an
    extra (``sweep``), needed only for studies on more than one worker and their dashboard."""
    try:
        import dask.distributed as distributed
    except ImportError as err:
        raise UsageError(f"Dask's distributed scheduler is not installed ({err}); sweeps and "
                         f"comparisons on a cluster need it: {SWEEP_EXTRA} (--workers 1 runs "
                         f"them in this process without it)") from None
    return distributed


def open_client(scheduler: str | None, workers: int | None):
    """A Dask client on ``scheduler``, or on an embedded LocalCluster of ``workers`` processes
    (one thread each, loopback only); returns (client, cluster or None). A malformed address,
    a scheduler that cannot be reached and one with no worker within ``WORKER_TIMEOUT`` are
    UsageErrors."""
    if scheduler:
        match = SCHEDULER_ADDRESS.fullmatch(scheduler)
        if not match or not 0 < int(match[2]) < 65536:
            raise UsageError(f"--scheduler {scheduler!r}: not an address tcp://HOST:PORT "
                             "(e.g. tcp://127.0.0.1:8786)")
    # imported here, not at the top: it would cost every other command a second at start-up
    distributed = import_distributed()
    Client, LocalCluster = distributed.Client, distributed.LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except OSError as err:
            raise UsageError(f"--scheduler {scheduler}: cannot connect ({err})") from None
        try:
            client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
        except TimeoutError:
            client.close()
            raise UsageError(f"--scheduler {scheduler}: no worker joined the scheduler within "
                             f"{WORKER_TIMEOUT:g} s") from None
        log.info("Dask dashboard: %s", client.dashboard_link)
        return client, None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0")
    client = Client(cluster)
    from testbed.studies.quiet_workers import QuietWorkers

    client.register_plugin(QuietWorkers())
    log.debug("embedded LocalCluster: %d worker processes, one thread each", n)
    log.info("Dask dashboard: %s", client.dashboard_link)
    return client, cluster


@contextmanager
def deaf_workers() -> Iterator[None]:
    """Ignore SIGINT while the embedded cluster starts its worker processes, which keep it
    ignored (Python turns SIGINT into KeyboardInterrupt only if its parent left it alone): a
    Ctrl-C in the terminal, sent to the whole process group, then interrupts only this process,
    which closes them. Outside the main thread, which alone handles signals, nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_DFL if old is None else old)


def close_client(client, cluster, quiet: bool = False) -> None:
    """Close the client, then the cluster; ``quiet`` (while an error unwinds) lets no failure
    of either, nor a second interrupt, replace the error that is reported, and silences Dask's
    and tornado's loggers first, so that the one-line report is all the command prints."""
    if quiet:  # Dask's logging set-up gives some of their children levels of their own
        for logger in shutdown_loggers():
            logger.disabled = True
    for part in (client, cluster):
        try:
            if part is not None:
                part.close()
        except BaseException:
            if not quiet:
                raise
