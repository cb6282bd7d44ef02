"""Parameter sweeps on Dask: a grid or a random sample over scenario fields, times seeds.

A sweep spec is a TOML file (shipped ones in ``testbed/sweeps/``)::

    name = "radio"
    seeds = [0, 1]                 # or a count: seeds = 3 means 0, 1, 2
    metrics = ["straddle_fraction", "c_error_mean_dmin"]   # the summary figures
    [[block]]                      # one base scenario and what varies on it
    scenario = "star"              # a shipped name, or a path relative to the spec
    label = "star"                 # the block's name in the table (default: scenario)
    set = ["duration=40"]          # fixed --set overrides
    [block.grid]                   # every combination ...
    "radio.latency" = [0.0, 1.0]
    [block.random]                 # ... or a seeded random sample
    samples = 8
    seed = 0
    params = { "radio.drop" = { low = 0.0, high = 0.9 } }   # or log, integer, choices

Without ``[[block]]``, the top-level ``scenario``, ``set``, ``grid`` and
``random`` make the one block. The points (block, swept values, seed) run on
Dask workers in batches on the batch engine (``batches``, ``run_points``); each
point's row (its id, block, swept values, seed, verdict, status, error, wall
time and every metric) is appended to ``results.csv`` and fsynced as soon as
its batch completes, so a crash loses nothing finished and ``resume`` skips every point
already in the table. A point that fails is
recorded with status ``error`` and the sweep goes on (a run that diverged is a result, with its
own status); a worker that dies has its tasks rescheduled by the Dask scheduler, and the table
takes each point once.

The sweep directory also holds ``spec.toml`` (the spec as written) and ``spec.sha256`` (the hash
of its resolved points, ``spec_hash``): ``resume`` refuses a spec whose points changed, and
``retry_errors`` reruns only the points whose rows say ``error``, replacing those rows. One
process at a time writes a table: it holds ``fcntl.flock`` on ``results.csv.lock`` (which
records its PID) while it runs, and a second one is refused; the file goes when the sweep ends.
"""

from __future__ import annotations

import csv
import fcntl
import logging
import math
import os
import re
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from testbed.errors import UsageError
from testbed.figures.sweep_plots import plot_summary
from testbed.run.batch import batched_runs
from testbed.run.recorder import atomic_directory, atomic_file, follow_umask, open_directory
from testbed.run.rundir import execute, simulate, summarize, write_run
from testbed.run.world import build_world
from testbed.scoring.verdict import outcome
from testbed.studies.sweep_spec import (
    SweepPoint,
    SweepSpec,
    load_spec,
    shipped_sweeps,
    spec_hash,
    validate_point,
)

__all__ = ["SweepPoint", "SweepSpec", "SweepResult", "ResultsTable", "shipped_sweeps",
           "load_spec", "run_point", "run_points", "counts", "batches", "run_sweep",
           "plot_summary", "interrupt_first"]

LEADING = ("point_id", "block")
TRAILING = ("seed", "verdict", "held", "status", "error", "wall_seconds")
"""The table's first and last fixed columns; the swept parameters go between, the metrics after.
``verdict`` and ``held`` are the run's verdict (``testbed.scoring.verdict``), its label and
whether it held the structure; empty in an error row, and in the rows of a table written before
they were columns."""

ERROR = "error"
"""The status of a point that did not run to an end (a bad point, or a task that failed)."""

LOCK = "results.csv.lock"
HASH = "spec.sha256"


@dataclass(frozen=True)
class SweepResult:
    """What ``run_sweep`` did: points in the spec, skipped as already done, run now, the
    verdicts in a word and the statuses of the rows run now, rows of the
    whole table with status ``error``, wall time, and the files written."""

    total: int
    skipped: int
    ran: int
    verdicts: dict[str, int]
    statuses: dict[str, int]
    errored: int
    wall_seconds: float
    table: Path
    figures: tuple[Path, ...]


def run_point(point: SweepPoint, runs_dir: str | None = None) -> dict[str, Any]:
    """Run one point alone and return its table row; never raises for a bad point.

    With ``runs_dir`` the run directory is written there under the point's ``run_name`` (its
    id by default).
    """
    started = time.perf_counter()
    try:
        scn = validate_point(point)
        if runs_dir:
            summary = execute(scn, _run_dir(point, runs_dir), force=True, figures=False)
        else:
            with build_world(scn) as world:
                _, summary = simulate(world)
    except Exception as err:  # a failing point is recorded and the sweep goes on
        return _row(point, None, err, time.perf_counter() - started)
    return _row(point, scn, summary, time.perf_counter() - started)


def run_points(points: list[SweepPoint], runs_dir: str | None = None) -> list[dict[str, Any]]:
    """Run ``points`` (one task on a worker) on the batch engine (``testbed.run.batch``) and
    return their rows in order; never raises for a bad point. A point that does not validate is
    an error row; if building or running the others together fails, each runs alone
    (``run_point``), so that only the points that fail are error rows. A row's wall time is its
    share of the batch's."""
    started = time.perf_counter()
    rows: dict[int, dict[str, Any]] = {}
    scns = {}
    for i, point in enumerate(points):
        try:
            scns[i] = validate_point(point)
        except Exception as err:
            rows[i] = _row(point, None, err, 0.0)
    order = sorted(scns)
    if len(order) > 1:
        try:
            summaries = {}
            for chunk, worlds, records in batched_runs([scns[i] for i in order]):
                for k, world, record in zip(chunk, worlds, records, strict=True):
                    i = order[k]
                    summaries[i] = summarize(world, record)
                    if runs_dir:
                        with atomic_directory(_run_dir(points[i], runs_dir), force=True) as tmp:
                            write_run(tmp, world, record, summaries[i], figures=False)
        except Exception:  # run each alone below
            summaries = {}
        share = (time.perf_counter() - started) / len(order)
        rows.update({i: _row(points[i], scns[i], summary, share)
                     for i, summary in summaries.items()})
    for i in order:
        if i not in rows:
            rows[i] = run_point(points[i], runs_dir)
    return [rows[i] for i in range(len(points))]


def _run_dir(point: SweepPoint, runs_dir: str) -> Path:
    return Path(runs_dir) / (point.run_name or point.point_id)


def _row(point: SweepPoint, scn, outcome: dict | BaseException,
         wall: float | None) -> dict[str, Any]:
    """The table row of ``point``: its id, block, swept values and seed, then the verdict
    (label, held), status, error, scheduled and simulated seconds, wall time and metrics of its
    run's summary, or status ``error`` and ``outcome``, the exception that stopped it."""
    row: dict[str, Any] = {"point_id": point.point_id, "block": point.block, **dict(point.params),
                           "seed": point.seed}
    if isinstance(outcome, BaseException):
        row.update(status=ERROR, error=f"{type(outcome).__name__}: {outcome}", wall_seconds=wall)
        return row
    found = outcome["verdict"]
    row.update(verdict=found["label"], held=found["held"], status=outcome["status"], error="",
               simulated_seconds=outcome["simulated_seconds"],
               scheduled_seconds=scn.duration, wall_seconds=wall)
    row.update(outcome["metrics"])
    return row


def counts(rows: list[dict[str, Any]]) -> tuple[dict[str, int], dict[str, int]]:
    """The verdicts in a word (``testbed.scoring.verdict.outcome``: "held", "lost",
    "diverged") and the statuses of ``rows`` made by ``_row``, each with its number of rows;
    an error row has a status and no verdict."""
    verdicts = Counter(outcome(row["held"], row["status"]) for row in rows
                       if row["status"] != ERROR)
    return dict(verdicts), dict(Counter(row["status"] for row in rows))


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


class ResultsTable:
    """The sweep's tidy CSV, one row per finished point, in the order they finished.

    ``append`` adds a line and fsyncs it; a row with a column the header lacks
    rewrites the file with the wider header (to a temporary file, renamed into
    place). Reading an existing table drops a torn last line, so an
    interrupted sweep resumes from every complete row.
    """

    def __init__(self, path: Path, columns: list[str]) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        self.rows: list[dict[str, str]] = []
        if self.path.exists():
            with open(self.path, newline="") as fh:
                reader = csv.reader(fh)
                header = next(reader, [])
                lines = list(reader)
            complete = [r for r in lines if len(r) == len(header) and r[header.index("status")]] \
                if "status" in header else []
            self.rows = [dict(zip(header, r, strict=True)) for r in complete]
            self.columns = _widened(header, self.columns)
            if len(complete) != len(lines) or self.columns != header:
                self._rewrite()
        self.done = {r["point_id"] for r in self.rows}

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
            writer.writerow(self.columns)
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


SCHEDULER_ADDRESS = re.compile(r"(?:(?:tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.-]+):(\d{1,5})")
"""A ``--scheduler`` address: [tcp:// or tls://]HOST:PORT, HOST a name, IPv4 or [IPv6]."""
WORKER_TIMEOUT = 30.0
"""Seconds a ``--scheduler`` has to offer its first worker before the sweep gives up."""


def _client(scheduler: str | None, workers: int | None):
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
    from dask.distributed import Client, LocalCluster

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
        tqdm.write(f"Dask dashboard: {client.dashboard_link}", file=sys.stderr)
        return client, None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0")
    client = Client(cluster)
    from testbed.studies.quiet_workers import QuietWorkers

    client.register_plugin(QuietWorkers())
    tqdm.write(f"Dask dashboard: {client.dashboard_link}", file=sys.stderr)
    return client, cluster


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
            raise UsageError(f"{out / 'results.csv'} is in use (by PID {holder}): wait for "
                             "that process to end, or use another --out") from None
        if _names(path, fd):
            return fd
        os.close(fd)


@contextmanager
def _table_lock(out: Path) -> Iterator[None]:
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


def _claim(out: Path, spec: SweepSpec) -> None:
    """Record what the sweep in ``out`` runs (``spec.toml``, then ``spec.sha256``), or, when a
    hash is recorded there already, refuse a spec whose points differ from it."""
    digest, recorded = spec_hash(spec), out / HASH
    if recorded.is_file():
        if recorded.read_text().strip() != digest:
            raise UsageError(f"--resume: the spec's points differ from those of the sweep in "
                             f"{out} ({out / 'spec.toml'}): use another --out")
        return
    if (out / "results.csv").exists():
        raise UsageError(f"--resume: {out} records no {HASH}, so its table cannot be checked "
                         "against this spec: use another --out")
    (out / "spec.toml").write_text(spec.text)
    with atomic_file(recorded) as tmp:
        tmp.write_text(digest + "\n")


def run_sweep(spec: SweepSpec, out: Path, *, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, retry_errors: bool = False,
              progress: bool = True, figures: bool = True,
              on_row: Callable[[dict], None] | None = None) -> SweepResult:
    """Run every point of ``spec`` not yet in ``out/results.csv`` on Dask.

    ``scheduler``: the address of an existing Dask scheduler (tcp://HOST:PORT);
    otherwise an embedded LocalCluster of ``workers`` processes (default: one
    per CPU). ``resume`` finishes the sweep of the same spec in ``out``;
    ``retry_errors`` does too, and first drops its rows with status ``error`` to run
    those points again. ``on_row`` is called with each new row as it is written.
    """
    out = Path(out)
    created = open_directory(out, resume or retry_errors)
    table_path = out / "results.csv"
    try:
        with _table_lock(out):
            _claim(out, spec)
            table = ResultsTable(table_path, [*LEADING, *spec.parameters, *TRAILING])
            if retry_errors:
                table.forget({r["point_id"] for r in table.rows if r["status"] == ERROR})
            todo = [p for p in spec.points if p.point_id not in table.done]
            new: list[dict[str, Any]] = []
            started = time.perf_counter()
            if todo:
                runs_dir = str((out / "runs").resolve()) if spec.save_runs else None
                with tqdm(total=len(todo), desc=spec.name, unit="run",
                          disable=not progress) as bar:
                    for row in _rows(todo, runs_dir, scheduler, workers):
                        if table.append(row):
                            new.append(row)
                            bar.update()
                            if on_row is not None:
                                on_row(row)
    except BaseException:
        if created and not table_path.exists():  # nothing finished: leave nothing behind
            shutil.rmtree(out)
        raise
    wall = time.perf_counter() - started
    paths = tuple(plot_summary(spec, table.rows, out)) if figures else ()
    errored = sum(r["status"] == ERROR for r in table.rows)
    return SweepResult(len(spec.points), len(spec.points) - len(todo), len(todo), *counts(new),
                       errored, wall, table_path, paths)


BATCH = 16
"""The most points one task runs together on the batch engine."""
BALANCE = 4
"""The fewest tasks per worker that keep every worker busy to the end (``batches``)."""


def batches(todo: list[SweepPoint], workers: int) -> list[list[SweepPoint]]:
    """``todo`` as tasks for the batch engine, the costliest first (``SweepPoint.cost``): the
    points of one block and scenario (the seeds and trackers of a case, which share its flow
    and truth) in as few batches of at most ``BATCH`` as hold them. Where that makes fewer
    than ``BALANCE`` tasks per worker, too few to keep every worker busy to the end and the
    rows coming, each block is split evenly into ``BALANCE`` batches per worker instead (one
    per point, if it has fewer): a worker builds a shared truth once for all its tasks."""
    groups: dict[tuple[str, str], list[SweepPoint]] = {}
    for point in todo:
        groups.setdefault((point.block, point.scenario), []).append(point)
    counts = [math.ceil(len(group) / BATCH) for group in groups.values()]
    if sum(counts) < BALANCE * workers:
        counts = [min(len(group), BALANCE * workers) for group in groups.values()]
    tasks = []
    for group, count in zip(groups.values(), counts, strict=True):
        size, more = divmod(len(group), count)  # sizes differ by at most one
        start = 0
        for k in range(count):
            tasks.append(group[start:start + size + (k < more)])
            start += size + (k < more)
    return sorted(tasks, key=lambda task: -sum(p.cost for p in task))


def _rows(todo: list[SweepPoint], runs_dir: str | None, scheduler: str | None,
          workers: int | None) -> Iterator[dict[str, Any]]:
    """The rows of ``todo`` as their batches (``batches``) finish: in this process for one local
    worker, else on Dask, in the order of ``batches`` (the costliest first)."""
    if scheduler is None and workers == 1:
        for task in batches(todo, 1):
            yield from run_points(task, runs_dir)
        return
    from dask.distributed import as_completed

    with nullcontext() if scheduler else _deaf_workers():
        client, cluster = _client(scheduler, workers)
    try:
        tasks = batches(todo, max(1, sum(client.nthreads().values())))
        futures = {client.submit(run_points, task, runs_dir, pure=False,
                                 key=f"sweep-{task[0].point_id}-{len(task)}",
                                 priority=len(tasks) - k): task
                   for k, task in enumerate(tasks)}
        for future, result in as_completed(futures, with_results=True, raise_errors=False):
            if future.status == "finished":
                yield from result
            else:
                # the task itself failed (its worker died too often, say)
                yield from (_row(point, None, result, None) for point in futures[future])
    except BaseException:  # an interrupt, or the consumer stopped: close, then re-raise
        _close(client, cluster, quiet=True)
        with interrupt_first():
            raise
    _close(client, cluster)


@contextmanager
def interrupt_first() -> Iterator[None]:
    """Re-raise an interrupt that a library turned into another error on its way out (a Dask
    lock it broke, matplotlib's "Invalid bounding box"), so that the interrupt is reported."""
    try:
        yield
    except Exception as err:
        if isinstance(err.__context__, KeyboardInterrupt):
            raise err.__context__ from None
        raise


@contextmanager
def _deaf_workers() -> Iterator[None]:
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


_SHUTDOWN_LOGGERS = ("distributed", "tornado")
"""The loggers that report, with tracebacks, the connections a close after an interrupt breaks
(an ``as_completed`` task still waiting on the scheduler)."""


def _shutdown_loggers() -> list[logging.Logger]:
    """Dask's and tornado's loggers in this process, each by name (Dask's logging set-up gives
    some of their children levels of their own)."""
    return [logging.getLogger(name) for name in [*_SHUTDOWN_LOGGERS,
                                                 *logging.root.manager.loggerDict]
            if name.split(".")[0] in _SHUTDOWN_LOGGERS]


def _close(client, cluster, quiet: bool = False) -> None:
    """Close the client, then the cluster; ``quiet`` (while an error unwinds) lets no failure
    of either, nor a second interrupt, replace the error that is reported, and silences Dask's
    and tornado's loggers first, so that the one-line report is all the command prints."""
    if quiet:  # Dask's logging set-up gives some of their children levels of their own
        for logger in _shutdown_loggers():
            logger.disabled = True
    for part in (client, cluster):
        try:
            if part is not None:
                part.close()
        except BaseException:
            if not quiet:
                raise
