"""A process pool over the machine's cores for the files of many runs, written after their batch
(docs/design.md "What is compiled, what is batched": the figures and pages of a batch).

``forked_map(task, n, workers)`` calls ``task(i)`` for every ``i < n`` in ``workers`` forked
processes and returns the results in order. The workers are forked, so they see what the caller
holds (the worlds and records of a batch, read, never changed back) without pickling it; they
ignore SIGINT and SIGTERM, so that an interrupt reaches the caller alone: it cancels the tasks
not started, waits for those running (each writes its file under a temporary name, then renames
it: ``testbed.run.recorder.atomic_file``) and raises, and the caller's ``atomic_directory``
removes what the batch wrote. A task's exception is raised in the caller the same way. With one
worker, or one task, or where a process may not fork (a daemon process, a Dask worker's), the
tasks run here, one after another.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import TypeVar

from tqdm import tqdm

__all__ = ["cores", "forked_map"]

T = TypeVar("T")


def cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
        os.cpu_count() or 1


_TASK: list[Callable[[int], object]] = []
"""The task of the pool being forked: the workers inherit it, only its index is sent."""


def _deaf() -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def _call(i: int):
    return _TASK[-1](i)


def forked_map(task: Callable[[int], T], n: int, workers: int, progress: str | None = None
               ) -> list[T]:
    """``[task(i) for i in range(n)]``, on up to ``workers`` forked processes (module
    docstring); ``progress``, a progress bar's label, shows the tasks done."""
    workers = min(workers, n)
    with tqdm(total=n, desc=progress, unit="run", leave=False, disable=progress is None) as bar:
        if workers <= 1 or multiprocessing.current_process().daemon:
            return [_done(task(i), bar) for i in range(n)]
        return _pool(task, n, workers, bar)


def _done(result: T, bar: tqdm) -> T:
    bar.update()
    return result


def _pool(task: Callable[[int], T], n: int, workers: int, bar: tqdm) -> list[T]:
    _TASK.append(task)
    try:
        pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                   initializer=_deaf)
        try:
            futures = [pool.submit(_call, i) for i in range(n)]
            results = [_done(future.result(), bar) for future in futures]
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
    finally:
        _TASK.pop()
    return results
