"""The run directory: written into a temporary sibling, then renamed into place.

Layout (docs/design.md "The run directory"):
- ``scenario.toml``  the resolved scenario with its seed and package versions;
- ``run.npz``        time series, (T, N, ...) arrays keyed as in ``RunRecord``;
- ``run.csv``        the same, tidy: one row per (time, robot);
- ``summary.json``   status, faults, metrics, timing;
- figures (PNG) drawn by the caller into the temporary directory.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import tomli_w

from testbed.errors import UsageError

__all__ = ["atomic_directory", "write_series", "write_csv", "write_json", "write_toml"]


@contextmanager
def atomic_directory(out: Path, force: bool = False) -> Iterator[Path]:
    """Yield a temporary directory that becomes ``out`` only if the block succeeds."""
    out = Path(out)
    if out.exists() and not force:
        raise UsageError(f"{out} already exists (use --force to replace it)")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        yield tmp
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


def write_series(path: Path, series: dict[str, np.ndarray]) -> None:
    np.savez_compressed(path, **series)


def write_csv(path: Path, series: dict[str, np.ndarray], teams: Sequence[slice],
              roles: Sequence[str]) -> None:
    """One row per (time, robot); ``teams`` are each team's rows, ``roles`` every robot's role
    (``TeamStrategy.roles``); the team's estimate is repeated on its robots' rows."""
    t, n = series["t"], series["true_xy"].shape[1]
    estimate = series["estimate_xy"]
    team_of = np.empty(n, dtype=int)
    for k, rows in enumerate(teams):
        team_of[rows] = k
    columns = ["t", "robot", "team", "role", "true_x", "true_y", "measured_x", "measured_y",
               "measured_u", "measured_v", "V", "theta", "mode", "saturated",
               "estimate_x", "estimate_y"]
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for k in range(len(t)):
            for i in range(n):
                team = int(team_of[i])
                writer.writerow([
                    f"{t[k]:.6g}", i, team, roles[i],
                    *(f"{v:.9g}" for v in series["true_xy"][k, i]),
                    *(f"{v:.9g}" for v in series["measured_xy"][k, i]),
                    *(f"{v:.9g}" for v in series["measured_uv"][k, i]),
                    *(f"{v:.9g}" for v in series["command"][k, i]),
                    int(series["mode"][k, i]), int(series["saturated"][k, i]),
                    *(f"{v:.9g}" for v in estimate[k, team]),
                ])


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(data, indent=2, default=_jsonable) + "\n")


def write_toml(path: Path, data: dict) -> None:
    path.write_text(tomli_w.dumps(data))
