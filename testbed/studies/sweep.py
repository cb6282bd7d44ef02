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
Dask workers in batches on the batch engine (``testbed.studies.sweep_points``); each
point's row (its id, block, swept values, seed, verdict, status, error, wall
time and every metric) is appended to ``results.csv`` and fsynced as soon as
its batch completes, so a crash loses nothing finished and ``resume`` skips every point
already in the table (``testbed.studies.sweep_table``). A point that fails is
recorded with status ``error`` and the sweep goes on (a run that diverged is a result, with its
own status); a worker that dies has its tasks rescheduled by the Dask scheduler, and the table
takes each point once.

The sweep directory also holds ``spec.toml`` (the spec as written) and ``spec.sha256`` (the hash
of its resolved points, ``spec_hash``): ``resume`` refuses a spec whose points changed, and
``retry_errors`` reruns only the points whose rows say ``error``, replacing those rows. One
process at a time writes a table (``results.csv.lock``).
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable, Iterator
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from testbed.errors import InputError, OutputError
from testbed.figures.quantities import common_units
from testbed.figures.style import Units, flow_settings_units
from testbed.figures.sweep_plots import plot_summary
from testbed.run.recorder import atomic_file, open_directory
from testbed.settings.scenario import load_scenario
from testbed.studies.interrupts import interrupt_first
from testbed.studies.sweep_cluster import (
    close_client,
    deaf_workers,
    import_distributed,
    open_client,
)
from testbed.studies.sweep_points import ERROR, batches, counts, point_row, run_points
from testbed.studies.sweep_spec import SweepPoint, SweepSpec, spec_hash
from testbed.studies.sweep_table import LEADING, TRAILING, ResultsTable, table_lock

__all__ = ["SweepResult", "block_units", "run_sweep"]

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


def _claim(out: Path, spec: SweepSpec) -> None:
    """Record what the sweep in ``out`` runs (``spec.toml``, then ``spec.sha256``), or, when a
    hash is recorded there already, refuse a spec whose points differ from it."""
    digest, recorded = spec_hash(spec), out / HASH
    if recorded.is_file():
        if recorded.read_text().strip() != digest:
            raise OutputError(f"--resume: the spec's points differ from those of the sweep in "
                              f"{out} ({out / 'spec.toml'}): use another --out")
        return
    if (out / "results.csv").exists():
        raise OutputError(f"--resume: {out} records no {HASH}, so its table cannot be checked "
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
        with table_lock(out):
            _claim(out, spec)
            units = block_units(spec)
            table = ResultsTable(table_path, [*LEADING, *spec.parameters, *TRAILING],
                                 common_units(units.values()))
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
    paths = tuple(plot_summary(spec, table.rows, out, units)) if figures else ()
    errored = sum(r["status"] == ERROR for r in table.rows)
    return SweepResult(len(spec.points), len(spec.points) - len(todo), len(todo), *counts(new),
                       errored, wall, table_path, paths)


def _rows(todo: list[SweepPoint], runs_dir: str | None, scheduler: str | None,
          workers: int | None) -> Iterator[dict[str, Any]]:
    """The rows of ``todo`` as their batches (``batches``) finish: in this process for one local
    worker, else on Dask, in the order of ``batches`` (the costliest first)."""
    if scheduler is None and workers == 1:
        for task in batches(todo, 1):
            yield from run_points(task, runs_dir)
        return
    as_completed = import_distributed().as_completed
    with nullcontext() if scheduler else deaf_workers():
        client, cluster = open_client(scheduler, workers)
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
                yield from (point_row(point, None, result, None) for point in futures[future])
    except BaseException:  # an interrupt, or the consumer stopped: close, then re-raise
        close_client(client, cluster, quiet=True)
        with interrupt_first():
            raise
    close_client(client, cluster)


def block_units(spec: SweepSpec) -> dict[str, Units]:
    """Each block's units: those of its first point's scenario (``flow_settings_units``); a
    block whose scenario cannot be read now is left out (its points record the error)."""
    units: dict[str, Units] = {}
    tried: set[str] = set()
    for point in spec.points:
        if point.block not in tried:
            tried.add(point.block)
            try:
                scn = load_scenario(point.scenario, list(point.overrides), point.seed,
                                    point.label)
            except (InputError, OSError):
                continue
            units[point.block] = flow_settings_units(scn.flow)
    return units
