"""Diagnostics on stderr through ``logging`` (docs/design.md "Errors"; the CLI's ``-v``).

A command's own output (the lines that say what it wrote and what it found) is printed to
stdout; what the testbed says along the way (a Dask dashboard's address, a run of a study that
failed, a data file read and with which engine) goes to the ``testbed`` logger and its children
(``logging.getLogger(__name__)`` in each module). ``configure(verbosity)`` sends them to stderr,
through ``tqdm.write`` so that they never tear a progress bar:

- 0 (the default): INFO and above, each message as it is written;
- 1 (``-v``): DEBUG too, each prefixed ``debug: LOGGER:``;
- 2 (``-vv``): the same for every library's logger (Dask, numba, matplotlib, ...).
"""

from __future__ import annotations

import logging
import sys

__all__ = ["ROOT", "configure"]

ROOT = "testbed"
"""The logger every testbed module logs under."""


class _Stderr(logging.Handler):
    """Each record on the stderr of the moment (a test's captured one included), through
    ``tqdm.write`` so that a progress bar on the same stream is redrawn below it."""

    def emit(self, record: logging.LogRecord) -> None:
        from tqdm import tqdm

        try:
            tqdm.write(self.format(record), file=sys.stderr)
        except Exception:  # logging's own rule: a handler never raises
            self.handleError(record)


class _Format(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        text = super().format(record)
        return f"debug: {record.name}: {text}" if record.levelno < logging.INFO else text


_HANDLER = _Stderr()
_HANDLER.setFormatter(_Format("%(message)s"))


def configure(verbosity: int = 0) -> None:
    """Send the testbed's diagnostics (and with ``verbosity`` >= 2 every library's) to stderr
    at the level of ``verbosity`` (module docstring); calling it again replaces the setting."""
    ours, root = logging.getLogger(ROOT), logging.getLogger()
    for logger in (ours, root):
        logger.removeHandler(_HANDLER)
    ours.setLevel(logging.INFO if verbosity <= 0 else logging.DEBUG)
    ours.addHandler(_HANDLER)
    ours.propagate = False  # once, by our handler, whatever the root logger has
    if verbosity >= 2:
        root.setLevel(logging.DEBUG)
        root.addHandler(_HANDLER)
