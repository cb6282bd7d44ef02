"""A study's results table, ``results.csv``, and the lock that keeps it to one writer
(docs/design.md "Studies: many runs").

One process at a time writes a table: it holds ``fcntl.flock`` on ``results.csv.lock`` (which
records its PID) while it runs, and a second one is refused; the file goes when the study ends.
"""

from __future__ import annotations

import csv
import fcntl
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from testbed.errors import OutputError
from testbed.figures.quantities import csv_heading, csv_key
from testbed.figures.style import Units
from testbed.run.recorder import follow_umask

__all__ = ["LEADING", "TRAILING", "LOCK", "ResultsTable", "table_lock"]

LEADING = ("point_id", "block")
TRAILING = ("seed", "verdict", "held", "status", "error", "wall_seconds")
"""The table's first and last fixed columns; the swept parameters go between, the metrics after.
``verdict`` and ``held`` are the run's verdict (``testbed.scoring.verdict``), its label and
whether it held the structure; empty in an error row, and in the rows of a table written before
they were columns."""

METRES = Units("m", "s")
"""The units of a table whose runs' units are not given."""
LOCK = "results.csv.lock"
"""The lock file beside the table (``table_lock``)."""


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


class ResultsTable:
    """The sweep's tidy CSV, one row per finished point, in the order they finished, each
    heading with its unit in ``units`` (``figures.quantities.csv_heading``), the rows keyed by
    the columns' keys.

    ``append`` adds a line and fsyncs it; a row with a column the header lacks
    rewrites the file with the wider header (to a temporary file, renamed into
    place). Reading an existing table drops a torn last line, so an
    interrupted sweep resumes from every complete row.
    """

    def __init__(self, path: Path, columns: list[str], units: Units = METRES) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        self.units = units
        self.rows: list[dict[str, str]] = []
        if self.path.exists():
            with open(self.path, newline="") as fh:
                reader = csv.reader(fh)
                written = next(reader, [])
                header = [csv_key(h) for h in written]
                lines = list(reader)
            complete = [r for r in lines if len(r) == len(header) and r[header.index("status")]] \
                if "status" in header else []
            self.rows = [dict(zip(header, r, strict=True)) for r in complete]
            self.columns = _widened(header, self.columns)
            if len(complete) != len(lines) or self._headings() != written:
                self._rewrite()
        self.done = {r["point_id"] for r in self.rows}

    def _headings(self) -> list[str]:
        """The file's header: each column's key with its unit (``csv_heading``)."""
        return [csv_heading(c, self.units) for c in self.columns]

    def forget(self, ids: set[str]) -> None:
        """Drop the rows of the points ``ids`` (rewriting the table atomically), to run again."""
        if ids & self.done:
            self.rows = [r for r in self.rows if r["point_id"] not in ids]
            self.done -= ids
            self._rewrite()

    def append(self, row: dict[str, Any]) -> bool:
        """Add ``row`` unless its point is in the table already; True if it was added."""
        if row["point_id"] in self.done:
            return False
        cells = {k: _cell(v) for k, v in row.items()}
        self.rows.append(cells)
        self.done.add(row["point_id"])
        new = [k for k in cells if k not in self.columns]
        if new or not self.path.exists():
            self.columns += new
            self._rewrite()
            return True
        with open(self.path, "a", newline="") as fh:
            csv.writer(fh).writerow([cells.get(c, "") for c in self.columns])
            fh.flush()
            os.fsync(fh.fileno())
        return True

    def _rewrite(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", dir=self.path.parent)
        with os.fdopen(fd, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(self._headings())
            writer.writerows([r.get(c, "") for c in self.columns] for r in self.rows)
            fh.flush()
            os.fsync(fh.fileno())
        follow_umask(Path(tmp))
        os.replace(tmp, self.path)


def _widened(header: list[str], wanted: list[str]) -> list[str]:
    """``header`` with the columns of ``wanted`` it lacks, each before the next column of
    ``wanted`` that it has (at the end if none): a table written before a column existed gains
    it where a new table has it, its rows empty there."""
    columns = list(header)
    for k, name in enumerate(wanted):
        if name not in columns:
            after = next((c for c in wanted[k + 1:] if c in columns), None)
            columns.insert(len(columns) if after is None else columns.index(after), name)
    return columns


def _names(path: Path, fd: int) -> bool:
    """Whether ``path`` is the file open as ``fd`` (and not removed, or another one since)."""
    try:
        return os.path.samestat(os.stat(path), os.fstat(fd))
    except FileNotFoundError:
        return False


def _locked(path: Path, out: Path) -> int:
    """An open descriptor of lock file ``path``, which this process alone holds
    ``fcntl.flock`` on; one that another process holds is refused. A file its holder removed
    between our open and our lock is left for a new one."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise OutputError(f"{out / 'results.csv'} is in use (by PID {holder}): wait for "
                              "that process to end, or use another --out") from None
        if _names(path, fd):
            return fd
        os.close(fd)


@contextmanager
def table_lock(out: Path) -> Iterator[None]:
    """Hold ``fcntl.flock`` on ``out/results.csv.lock`` (which records this PID) for the block;
    a table that another process holds is refused. At the end the lock file is removed, still
    locked, then closed, which releases the lock."""
    path = out / LOCK
    fd = _locked(path, out)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        if _names(path, fd):
            path.unlink()
        os.close(fd)
