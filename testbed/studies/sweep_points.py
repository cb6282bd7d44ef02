"""Running sweep points on the batch engine: a point's table row, a task of points run
together, and a sweep's points as tasks, the costliest first (docs/design.md "Studies: many
runs")."""

from __future__ import annotations

import math
import time
from collections import Counter
from pathlib import Path
from typing import Any

from testbed.run.batch import batched_runs
from testbed.run.recorder import atomic_directory
from testbed.run.rundir import execute, simulate, summarize, write_run
from testbed.run.world import build_world
from testbed.scoring.verdict import outcome
from testbed.studies.sweep_spec import SweepPoint, validate_point

__all__ = ["ERROR", "BATCH", "BALANCE", "run_point", "run_points", "point_row", "counts",
           "batches"]

ERROR = "error"
"""The status of a point that did not run to an end (a bad point, or a task that failed)."""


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
        return point_row(point, None, err, time.perf_counter() - started)
    return point_row(point, scn, summary, time.perf_counter() - started)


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
            rows[i] = point_row(point, None, err, 0.0)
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
        rows.update({i: point_row(points[i], scns[i], summary, share)
                     for i, summary in summaries.items()})
    for i in order:
        if i not in rows:
            rows[i] = run_point(points[i], runs_dir)
    return [rows[i] for i in range(len(points))]


def _run_dir(point: SweepPoint, runs_dir: str) -> Path:
    return Path(runs_dir) / (point.run_name or point.point_id)


def point_row(point: SweepPoint, scn, outcome: dict | BaseException,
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
    "diverged") and the statuses of ``rows`` made by ``point_row``, each with its number of rows;
    an error row has a status and no verdict."""
    verdicts = Counter(outcome(row["held"], row["status"]) for row in rows
                       if row["status"] != ERROR)
    return dict(verdicts), dict(Counter(row["status"] for row in rows))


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
