"""Output directories and files: written under a temporary name, then renamed into place.

The rule for every output (docs/design.md "The run directory"): a directory the testbed writes
carries the marker file ``.lcs-testbed`` (what wrote it and when); ``--force`` replaces only a
directory that carries it, never the current directory, the home directory or a parent of
either; without ``--force`` an existing path is refused. Every refusal is a ``UsageError``
raised before anything is written. Folders and files follow the user's umask.

Layout of a run directory (docs/design.md "The run directory"):
- ``scenario.toml``  the resolved scenario with its seed and package versions;
- ``run.npz``        time series, (T, N, ...) arrays keyed as in ``RunRecord``;
- ``run.csv``        the same, tidy: one row per (time, robot);
- ``summary.json``   status, faults, metrics, timing;
- figures (PNG) drawn by the caller into the temporary directory.
"""

from __future__ import annotations

import csv
import itertools
import json
import os
import shlex
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import tomli_w

from testbed import __version__
from testbed.errors import UsageError
from testbed.signals import held

__all__ = ["MARKER", "atomic_directory", "atomic_file", "unique_directory", "open_directory",
           "follow_umask", "write_series", "write_csv", "write_json", "write_toml"]

MARKER = ".lcs-testbed"
"""The file that marks a directory the testbed wrote: ``--force`` replaces only such a one."""

_RESERVED: set[str] = set()
"""Absolute paths that ``unique_directory`` created empty in this process, for the
``atomic_directory`` inside its block to fill."""


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def follow_umask(path: Path) -> None:
    """Give ``path`` the mode a new folder or file gets from the user's umask (``tempfile``
    makes them 0700 and 0600, which labmates and web servers cannot read)."""
    os.chmod(path, (0o777 if Path(path).is_dir() else 0o666) & ~_umask())


def _mark(directory: Path) -> None:
    command = shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else ""
    (directory / MARKER).write_text(tomli_w.dumps({
        "written_by": f"lcs-testbed {__version__}",
        "command": command,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }))


def _place(out: Path) -> list[Path]:
    """Refuse ``out`` unless its nearest existing ancestor is a directory this process may write
    in; returns the missing ancestors, nearest first (they are created with ``out``)."""
    missing, parent = [], Path(os.path.abspath(out)).parent
    while not os.path.lexists(parent):
        missing.append(parent)
        parent = parent.parent
    if not parent.is_dir():
        raise UsageError(f"cannot write {out}: {parent} is not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"cannot write {out}: {parent} is not writable")
    return missing


def _not_a_directory(out: Path) -> None:
    if os.path.lexists(out) and (out.is_symlink() or not out.is_dir()):
        kind = "symbolic link" if out.is_symlink() else "file"
        raise UsageError(f"{out} is an existing {kind}, not a directory the testbed wrote")


def _exists(out: Path) -> UsageError:
    return UsageError(f"{out} already exists (use --force to replace a directory the testbed "
                      "wrote)")


def _protected(out: Path) -> bool:
    """The current directory, the home directory, ``/`` and every parent of them."""
    resolved = out.resolve()
    for keep in (Path.cwd().resolve(), Path(os.path.expanduser("~")).resolve()):
        if resolved == keep or resolved in keep.parents:
            return True
    return False


def _replaceable(out: Path, force: bool) -> bool:
    """Apply the rule to an output directory ``out``; True if it exists and may be replaced."""
    _place(out)
    _not_a_directory(out)
    if not os.path.lexists(out):
        return False
    if not force:
        raise _exists(out)
    if _protected(out):
        raise UsageError(f"--force: refusing to replace {out}: it is the current directory, the "
                         "home directory or a parent of one")
    if not (out / MARKER).is_file():
        raise UsageError(f"--force: refusing to replace {out}: the testbed did not write it (it "
                         f"has no {MARKER} file)")
    return True


def _mkdir(path: Path) -> None:
    """Create ``path`` exclusively, and its parents as needed (FileExistsError if it exists)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        os.mkdir(path)
    except FileExistsError:
        raise
    except OSError as err:
        raise UsageError(f"cannot create {path}: {err.strerror}") from None


def _rmdir_empty(paths: Sequence[Path]) -> None:
    """Remove each of ``paths`` (nearest first) that is an empty directory."""
    for path in paths:
        try:
            os.rmdir(path)
        except OSError:
            return


@contextmanager
def atomic_directory(out: Path, force: bool = False) -> Iterator[Path]:
    """Yield a marked temporary sibling of ``out`` that becomes ``out`` only if the block
    succeeds: a new ``out`` is reserved at once (created empty, exclusively), an existing one is
    replaced only as the rule allows; a failure leaves nothing."""
    out = Path(out)
    reserved = os.path.abspath(out) in _RESERVED
    replace = not reserved and _replaceable(out, force)
    made = []  # the parents it creates stay: runs in parallel may be writing into them
    if not reserved and not replace:
        try:
            _mkdir(out)
        except FileExistsError:
            raise _exists(out) from None
        made.append(out)
    tmp = old = None
    done = False
    try:
        with held():  # no signal between making tmp and knowing its name
            try:
                tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
            except OSError as err:
                raise UsageError(f"cannot write in {out.parent}: {err.strerror}") from None
        follow_umask(tmp)
        _mark(tmp)
        yield tmp
        with held():  # in place whole or not at all
            if replace:
                _replaceable(out, force)  # it may have changed hands while the block ran
                old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
                os.replace(out, old)
            os.replace(tmp, out)
            done = True
    finally:  # on any exception, KeyboardInterrupt and testbed.signals.Interrupted included
        with held():
            if not done and old is not None and not os.path.lexists(out):
                os.replace(old, out)  # put back what was to be replaced
            for path in (tmp, old):
                if path is not None and path.exists():
                    shutil.rmtree(path)
            if not done:
                _rmdir_empty(made)


@contextmanager
def unique_directory(base: Path) -> Iterator[Path]:
    """Create ``base``, or ``base-2``, ``base-3``, ... when taken, exclusively and empty, and
    yield it for an ``atomic_directory`` in the block to fill, so that two runs started in the
    same second never share a default name; a reservation the block left empty is removed."""
    base = Path(base)
    made = _place(base)
    key = None
    try:
        with held():  # no signal between reserving a name and knowing it
            for k in itertools.count(1):
                path = base if k == 1 else base.with_name(f"{base.name}-{k}")
                try:
                    _mkdir(path)
                    break
                except FileExistsError:
                    continue
            key = os.path.abspath(path)
            _RESERVED.add(key)
        yield path
    finally:
        _RESERVED.discard(key)
        _rmdir_empty([path, *made] if key else made)


def open_directory(out: Path, resume: bool = False) -> bool:
    """Create the marked directory ``out`` of a study that writes into it as it goes (a sweep's
    table), exclusively; with ``resume``, reopen one the testbed wrote. True if created now."""
    out = Path(out)
    _place(out)
    _not_a_directory(out)
    if resume and os.path.lexists(out):
        if not (out / MARKER).is_file():
            raise UsageError(f"--resume: {out} was not written by the testbed (it has no "
                             f"{MARKER} file)")
        return False
    with held():  # never a directory without its marker
        try:
            _mkdir(out)
        except FileExistsError:
            raise UsageError(f"{out} already exists: use --resume to finish the study it holds, "
                             "or another --out") from None
        _mark(out)
    return True


@contextmanager
def atomic_file(out: Path, mine: Callable[[Path], bool] | None = None) -> Iterator[Path]:
    """Yield a temporary name beside ``out``, with its suffix, that becomes ``out`` only if the
    block succeeds; an existing ``out`` is refused, never overwritten, unless ``mine(out)``
    says the testbed wrote it (a file that carries its own marker, as a report does)."""
    out = Path(out)
    replace = mine is not None and out.is_file() and not out.is_symlink() and mine(out)
    if os.path.lexists(out) and not replace:
        raise UsageError(f"{out} already exists (choose another --out)")
    _place(out)
    if not out.parent.is_dir():
        raise UsageError(f"cannot write {out}: {out.parent} does not exist")
    tmp = None
    try:
        with held():  # no signal between making tmp and knowing its name
            try:
                fd, name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=out.suffix,
                                            dir=out.parent)
            except OSError as err:
                raise UsageError(f"cannot write in {out.parent}: {err.strerror}") from None
            os.close(fd)
            tmp = Path(name)
        yield tmp
        follow_umask(tmp)
        if os.path.lexists(out) and not (replace and mine(out)):
            raise UsageError(f"{out} appeared while it was written (choose another --out)")
        os.replace(tmp, out)
    finally:  # on any exception, KeyboardInterrupt and testbed.signals.Interrupted included
        with held():
            if tmp is not None and tmp.exists():
                tmp.unlink()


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
