"""The provenance block at the top of every report page: the command that wrote the directory,
when, the testbed's version, its git commit, the Python, the key packages and the machine
(docs/design.md "Reports"). Read from what the directory records: its marker
(``testbed.run.recorder``: command, time, Python, machine) and the ``[provenance]`` of its
resolved scenario (``testbed.run.rundir.provenance``: packages, commit), for a set of runs that
of its first run."""

from __future__ import annotations

import tomllib
from html import escape
from pathlib import Path

from testbed.run.recorder import read_marker
from testbed.settings.scenario import PACKAGES

__all__ = ["provenance_block", "recorded_provenance"]


def recorded_provenance(directory: Path, runs: list[Path] = ()) -> list[tuple[str, str]]:
    """(what, value) pairs that ``directory`` (and, for a set, its first of ``runs``) records,
    in the order the block shows them; what none records is left out."""
    marker = read_marker(directory) or {}
    source = directory if (directory / "scenario.toml").is_file() else \
        next(iter(runs), None)
    record: dict = {}
    if source is not None:
        try:
            record = tomllib.loads((source / "scenario.toml").read_text()).get("provenance", {})
        except (OSError, tomllib.TOMLDecodeError):
            record = {}
    found = [("command", marker.get("command")), ("written", marker.get("created")),
             ("testbed", marker.get("written_by") or
              (f"lcs-testbed {record['lcs-testbed']}" if "lcs-testbed" in record else None))]
    commit = record.get("git_commit")
    if commit:
        found.append(("git commit", commit + (" (with local changes)" if record.get("git_dirty")
                                              else "")))
    found.append(("python", marker.get("python")))
    packages = ", ".join(f"{name} {record[name]}" for name in PACKAGES[1:] if name in record)
    found += [("packages", packages), ("machine", marker.get("machine"))]
    return [(what, str(v)) for what, v in found if v]


def provenance_block(directory: Path, runs: list[Path] = ()) -> str:
    """The block of ``recorded_provenance``, a ``<dl id="provenance">``."""
    items = recorded_provenance(directory, runs)
    rows = "".join(f"<dt>{escape(what)}</dt><dd>{escape(text)}</dd>" for what, text in items)
    return f'<dl id="provenance" class="provenance">{rows}</dl>'
