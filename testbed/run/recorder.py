"""Output directories and files: written under a temporary name, then renamed into place.

The rule for every output (docs/design.md "The run directory"): a directory the testbed writes
carries the marker file ``.lcs-testbed`` (what wrote it and when, and once it is complete the
``files`` it holds, to which a file the testbed writes into it later is added); ``--force``
replaces only a directory that carries it and holds nothing else, never the current directory,
the home directory or a parent of either; without ``--force`` an existing path is refused. Every
refusal is an ``OutputError`` raised before anything is written. A directory being written is a
hidden sibling whose marker names the process writing it (``pid``, ``host``): one whose process
is gone (killed) is removed by the next output written beside it. Folders and files follow the
user's umask.

Layout of a run directory (docs/design.md "The run directory"):
- ``scenario.toml``  the resolved scenario with its seed and package versions;
- ``run.npz``        time series, (T, N, ...) arrays keyed as in ``RunRecord``;
- ``run.csv``        the same, tidy: one row per (time, robot);
- ``run.nc``         the same as CF NetCDF trajectories (``testbed.run.netcdf_series``);
- ``summary.json``   status, faults, metrics, timing;
- figures (PNG) drawn by the caller into the temporary directory.
"""

from __future__ import annotations

import csv
import fcntl
import io
import itertools
import json
import os
import platform
import shlex
import shutil
import socket
import sys
import tempfile
import tomllib
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import tomli_w

from testbed import __version__
from testbed.errors import OutputError
from testbed.os_signals import held

__all__ = ["MARKER", "atomic_directory", "atomic_file", "command_line", "cpu_model",
           "follow_umask", "machine", "open_directory", "read_marker", "record_command",
           "unique_directory", "write_csv", "write_json", "write_series", "write_toml"]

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


_COMMAND: list[str] = []
"""The arguments of the ``testbed`` command this process runs (``record_command``)."""


def record_command(arguments: Sequence[str]) -> None:
    """Name the ``testbed`` command (its ``arguments``) that the markers of this process's
    outputs record, in place of the process's own command line."""
    _COMMAND[:] = [str(a) for a in arguments]


def command_line() -> str:
    """The command this process runs, as a shell would take it: ``testbed ARGS`` as given to
    the ``testbed`` command (``record_command``), else this process's own ("" when
    embedded)."""
    if _COMMAND:
        return shlex.join(["testbed", *_COMMAND])
    return shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else ""


def cpu_model() -> str:
    """The processor's model name (``/proc/cpuinfo``), else what ``platform`` knows of it."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            return next((line.split(":", 1)[1].strip() for line in fh
                         if line.startswith("model name")), model)
    except OSError:
        return model


def machine() -> str:
    """The machine a directory was written on: its system, processor and number of cores."""
    return f"{platform.system()} {platform.release()}, {cpu_model()}, {os.cpu_count()} cores"


def _mark(directory: Path, **writing) -> None:
    """The marker of ``directory``: what wrote it, the command, when, the Python and the machine;
    ``writing`` (``pid``, ``host``) while it is being written."""
    (directory / MARKER).write_text(tomli_w.dumps({
        "written_by": f"lcs-testbed {__version__}",
        "command": command_line(),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "python": f"{platform.python_implementation()} {platform.python_version()}",
        "machine": machine(),
        **writing,
    }))


def read_marker(directory: Path) -> dict | None:
    """The marker of ``directory`` as a table, or None if it has none that the testbed wrote."""
    try:
        found = tomllib.loads((directory / MARKER).read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None
    return found if isinstance(found, dict) else None


def _entries(directory: Path) -> list[str]:
    """Every file, folder and link under ``directory`` but its marker, relative, sorted."""
    found = []
    for root, dirs, files in os.walk(directory):
        rel = Path(root).relative_to(directory)
        found += [(rel / name).as_posix() for name in [*dirs, *files]]
    return sorted(f for f in found if f != MARKER)


def _complete(tmp: Path) -> None:
    """Mark ``tmp`` complete: the files it holds instead of the process writing it."""
    marker = {k: v for k, v in (read_marker(tmp) or {}).items() if k not in ("pid", "host")}
    (tmp / MARKER).write_text(tomli_w.dumps({**marker, "files": _entries(tmp)}))


def _record(out: Path) -> None:
    """Add the file ``out`` to the files of the complete testbed directory holding it, if any
    (the nearest folder above it with a marker)."""
    path = Path(os.path.abspath(out))
    parent = next((p for p in path.parents if (p / MARKER).is_file()), None)
    if parent is None:
        return
    with _locked(parent):  # the processes of a pool add their files one at a time
        marker = read_marker(parent)
        if marker is None or not isinstance(marker.get("files"), list):
            return  # not in a complete testbed directory, or in one filled as it goes (a sweep's)
        marker["files"] = sorted({*marker["files"], path.relative_to(parent).as_posix()})
        fd, tmp = tempfile.mkstemp(prefix=f"{MARKER}.", dir=parent)
        with os.fdopen(fd, "w") as fh:
            fh.write(tomli_w.dumps(marker))
        follow_umask(Path(tmp))
        os.replace(tmp, parent / MARKER)


@contextmanager
def _locked(directory: Path) -> Iterator[None]:
    """An exclusive lock on ``directory`` (``flock``), across processes, while the block runs."""
    fd = os.open(directory, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def _gone(marker: dict) -> bool:
    """Whether the process a marker says is writing its directory has ended, on this host."""
    pid = marker.get("pid")
    if not isinstance(pid, int) or marker.get("host") != socket.gethostname():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except OSError:  # alive, another user's
        return False
    return False


def _recover(parent: Path) -> None:
    """Remove the hidden folders in ``parent`` that a killed output left: each carries a marker
    naming a process of this host that has ended."""
    try:
        entries = [e for e in os.scandir(parent) if e.name.startswith(".")]
    except OSError:
        return
    for entry in entries:
        if entry.is_dir(follow_symlinks=False):
            marker = read_marker(Path(entry.path))
            if marker is not None and _gone(marker):
                shutil.rmtree(entry.path, ignore_errors=True)


def _place(out: Path) -> list[Path]:
    """Refuse ``out`` unless its nearest existing ancestor is a directory this process may write
    in; returns the missing ancestors, nearest first (they are created with ``out``)."""
    missing, parent = [], Path(os.path.abspath(out)).parent
    while not os.path.lexists(parent):
        missing.append(parent)
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"cannot write {out}: {parent} is not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write {out}: {parent} is not writable")
    return missing


def _not_a_directory(out: Path) -> None:
    if os.path.lexists(out) and (out.is_symlink() or not out.is_dir()):
        kind = "symbolic link" if out.is_symlink() else "file"
        raise OutputError(f"{out} is an existing {kind}, not a directory the testbed wrote")


def _exists(out: Path) -> OutputError:
    return OutputError(f"{out} already exists (use --force to replace a directory the testbed "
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
        raise OutputError(f"--force: refusing to replace {out}: it is the current directory, the "
                          "home directory or a parent of one")
    if not (out / MARKER).is_file():
        raise OutputError(f"--force: refusing to replace {out}: the testbed did not write it (it "
                          f"has no {MARKER} file)")
    files = (read_marker(out) or {}).get("files")
    if not isinstance(files, list):
        raise OutputError(f"--force: refusing to replace {out}: its {MARKER} lists no files (an "
                          "older testbed's, or one still being written); remove it by hand")
    foreign = next((f for f in _entries(out) if f not in files), None)
    if foreign is not None:
        raise OutputError(f"--force: refusing to replace {out}: the testbed did not write "
                          f"{out / foreign}; move it out first")
    return True


def _mkdir_parents(path: Path) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot create {path.parent}: {err.strerror}") from None


def _mkdir(path: Path) -> None:
    """Create ``path`` exclusively, and its parents as needed (FileExistsError if it exists)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        os.mkdir(path)
    except FileExistsError:
        raise
    except OSError as err:
        raise OutputError(f"cannot create {path}: {err.strerror}") from None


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
    succeeds: a new ``out`` is created only then (a killed run leaves no empty ``out``), an
    existing one is replaced only as the rule allows; a failure leaves nothing. The hidden
    folders a killed output left beside it go first (``_recover``)."""
    out = Path(out)
    reserved = os.path.abspath(out) in _RESERVED
    replace = not reserved and _replaceable(out, force)
    tmp = old = None
    done = False
    try:
        _mkdir_parents(out)  # the parents it creates stay: runs in parallel may write into them
        _recover(out.parent)
        with held():  # no signal between making tmp and knowing its name
            try:
                tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
            except OSError as err:
                raise OutputError(f"cannot write in {out.parent}: {err.strerror}") from None
        follow_umask(tmp)
        _mark(tmp, pid=os.getpid(), host=socket.gethostname())
        yield tmp
        with held():  # in place whole or not at all
            _complete(tmp)
            if replace:
                _replaceable(out, force)  # it may have changed hands while the block ran
                old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
                os.replace(out, old)
            elif not reserved and os.path.lexists(out):
                raise _exists(out)  # it appeared while the block ran
            os.replace(tmp, out)
            done = True
    finally:  # on any exception, KeyboardInterrupt and testbed.os_signals.Interrupted included
        with held():
            if not done and old is not None and not os.path.lexists(out):
                os.replace(old, out)  # put back what was to be replaced
            for path in (tmp, old):
                if path is not None and path.exists():
                    shutil.rmtree(path)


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
            raise OutputError(f"--resume: {out} was not written by the testbed (it has no "
                              f"{MARKER} file)")
        return False
    with held():  # never a directory without its marker
        try:
            _mkdir(out)
        except FileExistsError:
            raise OutputError(f"{out} already exists: use --resume to finish the study it holds, "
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
        raise OutputError(f"{out} already exists (choose another --out)")
    _place(out)
    if not out.parent.is_dir():
        raise OutputError(f"cannot write {out}: {out.parent} does not exist")
    tmp = None
    try:
        with held():  # no signal between making tmp and knowing its name
            try:
                fd, name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=out.suffix,
                                            dir=out.parent)
            except OSError as err:
                raise OutputError(f"cannot write in {out.parent}: {err.strerror}") from None
            os.close(fd)
            tmp = Path(name)
        yield tmp
        follow_umask(tmp)
        if os.path.lexists(out) and not (replace and mine(out)):
            raise OutputError(f"{out} appeared while it was written (choose another --out)")
        with held():
            os.replace(tmp, out)
            _record(out)
    finally:  # on any exception, KeyboardInterrupt and testbed.os_signals.Interrupted included
        with held():
            if tmp is not None and tmp.exists():
                tmp.unlink()


def write_series(path: Path, series: dict[str, np.ndarray]) -> None:
    np.savez_compressed(path, **series)


def write_csv(path: Path, series: dict[str, np.ndarray], teams: Sequence[slice],
              roles: Sequence[str], length: str = "m", time: str = "s") -> None:
    """One row per (time, robot); ``teams`` are each team's rows, ``roles`` every robot's role
    (``TeamStrategy.roles``); the team's estimate is repeated on its robots' rows. Each heading
    carries its unit (``t [s]``, ``true_x [m]``, ``V [m/s]``, ``theta [rad]``), in the
    scenario's ``length`` and ``time`` units ("" for the paper's)."""
    t, n = series["t"], series["true_xy"].shape[1]
    estimate = series["estimate_xy"]
    team_of = np.empty(n, dtype=int)
    for k, rows in enumerate(teams):
        team_of[rows] = k
    length, time = length or "paper units", time or "paper units"
    speed = f"{length}/{time}" if length != "paper units" else length
    columns = [f"t [{time}]", "robot", "team", "role",
               *(f"{name} [{length}]" for name in ("true_x", "true_y", "measured_x",
                                                   "measured_y")),
               *(f"{name} [{speed}]" for name in ("measured_u", "measured_v", "V")),
               "theta [rad]", "mode", "saturated", f"estimate_x [{length}]",
               f"estimate_y [{length}]"]
    # one %-format a row (csv.writer's cells and line ends, 7x faster): the roles quoted once
    quoted = [_csv_cell(role) for role in roles]
    row = "%.6g,%d,%d,%s," + ",".join(["%.9g"] * 8) + ",%d,%d,%.9g,%.9g\r\n"
    true, measured = series["true_xy"].tolist(), series["measured_xy"].tolist()
    flow, command = series["measured_uv"].tolist(), series["command"].tolist()
    mode, saturated = series["mode"].tolist(), series["saturated"].tolist()
    estimate, times, team_of = estimate.tolist(), t.tolist(), team_of.tolist()
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerow(columns)
        fh.writelines(
            row % (times[k], i, team_of[i], quoted[i], *true[k][i], *measured[k][i],
                   *flow[k][i], *command[k][i], int(mode[k][i]), int(saturated[k][i]),
                   *estimate[k][team_of[i]])
            for k in range(len(times)) for i in range(n))


def _csv_cell(text: str) -> str:
    """``text`` as ``csv.writer`` writes it as a cell (quoted where it must be)."""
    out = io.StringIO()
    csv.writer(out, lineterminator="").writerow([text])
    return out.getvalue()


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
