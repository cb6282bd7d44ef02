"""The batch engine: many independent runs (seeds, sweep points, suite cases) advanced together
(docs/design.md "What is compiled, what is batched").

Runs whose simulators share a ``batch_key`` (kinematic, one compiled flow kernel, one period
and RK4 step) go in lockstep. Each period the teams of all of them decide together on what their
robots sensed (``runner.decide_all``): the ``robots/`` strategies themselves, one object per team
as in a run alone, stepped by class (``robots.team.step_teams``), so that trackers that can share
array work do (docs/trackers.md "Batches": the paper tracker's segments, IDW and q_B for every
chain of the batch at once). Then one compiled call integrates the robots of all of them
(``advance_together``), and each run's ``Stepper`` records its period and senses the next. A run
that ends leaves the batch; the others go on. A run no batch can take (the arena, a flow without
a kernel), or that has no partner, runs alone through ``run_world``. Every run draws from its own
random streams in its own order, so each record is bit for bit the record of the run done alone.

What lockstep buys is bounded: each chain's own bookkeeping (its samples, its straddlers'
switching) and each run's stepper stay Python per run (``benchmarks/batch_engine.py``); the
shared work is the physics, the batchable trackers' arrays and, when the runs are built, a
traced truth (``testbed.groundtruth.truths.build_truth``). So the runs of a batch in the
compiled case (kinematic, one team, the paper tracker on a chain without losses, a perfect
radio, the truth localizer without latency or dropout: ``testbed.run.compiled_batch``) skip
the lockstep: their periods are compiled kernels over the batch axis, each record again bit for
bit the run's alone. A run outside that case, alone, or one that leaves it mid-way (run again
here in lockstep) says why in its record's ``engine``, which ``results.csv`` keeps. Sweeps,
comparisons and reproductions run on the engine (``batched_runs``; docs/design.md "Studies:
many runs").
"""

from __future__ import annotations

import csv
import time
from collections.abc import Iterator, Sequence
from contextlib import ExitStack
from functools import partial
from pathlib import Path

from tqdm import tqdm

from testbed.figures.quantities import common_units, csv_heading
from testbed.figures.style import Units, flow_settings_units
from testbed.run.compiled_batch import compiled_key, not_compiled_because, run_compiled
from testbed.run.pool import forked_map
from testbed.run.recorder import atomic_directory
from testbed.run.rundir import provenance, summarize, write_run
from testbed.run.runner import RunRecord, Stepper, decide_all, run_world
from testbed.run.world import SeedFreeWorlds, World, build_world
from testbed.settings.scenario import Scenario
from testbed.sim.backends import BACKENDS
from testbed.sim.kinematic import advance_together, batch_key

__all__ = ["RESULTS_COLUMNS", "batched_runs", "execute_batch", "run_batch"]

RESULTS_COLUMNS = ("run", "scenario", "seed", "verdict", "held", "status", "faults",
                   "simulated_seconds", "wall_seconds", "engine")
"""The first columns of a batch's ``results.csv``, the verdict (``summary.json``'s,
``testbed.scoring.verdict``: its label and whether the run held) before the status, and what
ran it (``RunRecord.engine``); every scalar metric of ``summary.json`` follows, in its order."""


def run_batch(worlds: Sequence[World], progress: bool = False) -> list[RunRecord]:
    """Run every world to its end, those that can in lockstep (module docstring); the records
    in the order of ``worlds``. Each record's ``wall_seconds`` is its share of the wall time of
    its group (the group's time over its runs)."""
    records: list[RunRecord | None] = [None] * len(worlds)
    groups: dict[tuple, list[int]] = {}
    for i, world in enumerate(worlds):
        key = batch_key(world.simulator)
        groups.setdefault(("alone", i) if key is None else key, []).append(i)
    with tqdm(total=len(worlds), desc="batch", unit="run", leave=False,
              disable=not progress) as bar:
        for key, members in groups.items():
            if key[0] == "alone" or len(members) == 1:
                record = records[members[0]] = run_world(worlds[members[0]])
                record.engine = "stepper: " + (not_compiled_because(worlds[members[0]])
                                               or "a batch of one")
            else:
                for i, record in _lockstep_or_compiled(worlds, members):
                    records[i] = record
            bar.update(len(members))
    return records


def _lockstep_or_compiled(worlds: Sequence[World], members: list[int]
                          ) -> list[tuple[int, RunRecord]]:
    """The runs ``members`` of one batch key: those in the compiled case on the compiled
    engine, by ``compiled_key``; the others, and those it gives back, in lockstep."""
    done: list[tuple[int, RunRecord]] = []
    why = {i: not_compiled_because(worlds[i]) for i in members}
    compiled: dict[tuple, list[int]] = {}
    for i in members:
        if why[i] is None:
            compiled.setdefault(compiled_key(worlds[i]), []).append(i)
    for group in compiled.values():
        records, reasons = run_compiled([worlds[i] for i in group])
        for i, record, reason in zip(group, records, reasons, strict=True):
            if record is None:
                why[i] = reason
            else:
                done.append((i, record))
    rest = [i for i in members if why[i] is not None]
    if rest:
        for i, record in zip(rest, _lockstep([worlds[i] for i in rest]), strict=True):
            record.engine = why[i] if why[i].startswith("stepper") else "stepper: " + why[i]
            done.append((i, record))
    return done


def _lockstep(worlds: list[World]) -> list[RunRecord]:
    """The runs of one batch key, period by period."""
    started = time.perf_counter()
    steppers = [Stepper(world) for world in worlds]
    sensing = [stepper.reset() for stepper in steppers]
    running = [i for i, stepper in enumerate(steppers) if not stepper.done]
    while running:
        commands = decide_all([worlds[i] for i in running], [sensing[i] for i in running])
        advance_together([worlds[i].simulator for i in running],
                         [(speed, heading) for speed, heading, *_ in commands])
        for i, command in zip(running, commands, strict=True):
            sensing[i] = steppers[i].step(*command)
        running = [i for i in running if sensing[i] is not None]
    share = (time.perf_counter() - started) / len(worlds)
    return [stepper.record(share) for stepper in steppers]


def batched_runs(scenarios: Sequence[Scenario], progress: bool = False
                 ) -> Iterator[tuple[list[int], list[World], list[RunRecord]]]:
    """Build and run ``scenarios`` on the engine, one chunk at a time: the worlds of a backend
    that batches (the kinematic one) are built together to run in lockstep (``run_batch``), an
    arena world (a physics client each) is built and run alone. Yields each chunk's indices
    into ``scenarios``, its worlds and their records; the chunk's worlds stay open until the
    consumer asks for the next one. The runs of one scenario at many seeds share its seed-free
    world (``testbed.run.world.SeedFreeWorlds``)."""
    together = [i for i, scn in enumerate(scenarios) if BACKENDS.get(scn.backend).batches]
    chunks = [together] * bool(together) + [[i] for i in range(len(scenarios))
                                            if i not in together]
    seed_free = SeedFreeWorlds()  # a scenario's seeds share its flow, truth and start
    for chunk in chunks:
        with ExitStack() as worlds_open:
            worlds = [worlds_open.enter_context(build_world(scenarios[i],
                                                            seed_free.of(scenarios[i])))
                      for i in chunk]
            yield chunk, worlds, run_batch(worlds, progress=progress)


def execute_batch(scenarios: Sequence[Scenario], out: Path, *, progress: bool = False,
                  force: bool = False, figures: bool = True, workers: int = 1) -> list[dict]:
    """Run ``scenarios`` with ``batched_runs`` and write ``out`` atomically: one run directory
    per scenario (``seedN``, or ``NAME-seedN`` when the scenarios differ in name) and
    ``results.csv``, one row per run (``RESULTS_COLUMNS`` and the metrics, each heading with its
    unit, ``figures.quantities.csv_heading``); returns the summaries in order. Each chunk's run
    directories are scored and written after its batch has run, on ``workers`` forked
    processes (``testbed.run.pool``); ``figures`` draws each run's ``trajectories.png``."""
    names = {scn.name for scn in scenarios}
    dirs = [f"seed{scn.seed}" if len(names) == 1 else f"{scn.name}-seed{scn.seed}"
            for scn in scenarios]
    if len(set(dirs)) != len(dirs):
        raise ValueError(f"two runs of the batch would share a directory: {dirs}")
    summaries: list[dict | None] = [None] * len(scenarios)
    engines: dict[str, str] = {}
    found = provenance()
    with atomic_directory(out, force=force) as tmp:
        for chunk, worlds, records in batched_runs(scenarios, progress):
            write = partial(_write_run, [tmp / dirs[i] for i in chunk], worlds, records,
                            found, figures)
            written = forked_map(write, len(chunk), workers, "write" if progress else None)
            for i, record, summary in zip(chunk, records, written, strict=True):
                summaries[i] = summary
                engines[dirs[i]] = record.engine
        _write_results(tmp / "results.csv", dirs, summaries, engines,
                       common_units(flow_settings_units(scn.flow) for scn in scenarios))
    return summaries


def _write_run(paths: list[Path], worlds: list[World], records: list[RunRecord], found: dict,
               figures: bool, k: int) -> dict:
    """Score run ``k`` of a chunk and write its directory ``paths[k]`` (in a forked worker of
    ``execute_batch``); its summary."""
    summary = summarize(worlds[k], records[k])
    paths[k].mkdir()
    write_run(paths[k], worlds[k], records[k], summary, figures=figures, found=found)
    return summary


def _write_results(path: Path, dirs: list[str], summaries: list[dict],
                   engines: dict[str, str], units: Units) -> None:
    metrics = [key for key, value in summaries[0]["metrics"].items()
               if value is None or isinstance(value, int | float | str)]
    with path.open("w", newline="") as f:
        table = csv.writer(f)
        table.writerow([csv_heading(key, units) for key in (*RESULTS_COLUMNS, *metrics)])
        for name, s in zip(dirs, summaries, strict=True):
            cells = [name, s["scenario"], s["seed"], s["verdict"]["label"], s["verdict"]["held"],
                     s["status"], len(s["faults"]),
                     s["simulated_seconds"], s["wall_seconds"], engines[name],
                     *(s["metrics"].get(key) for key in metrics)]
            table.writerow(["" if c is None else repr(c) if isinstance(c, float) else c
                            for c in cells])
