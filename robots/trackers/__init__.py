"""Trackers by name, and the team built around one (docs/trackers.md).

A tracker is one module that defines its settings dataclass, its ``Tracker`` and a
``SPEC = TrackerSpec(...)``, plus one line in ``TRACKERS`` below; it then runs in chains of
any odd N. A tracker from another package registers the same ``TrackerSpec`` under the entry
point group ``lcs_testbed.trackers`` (``name = "package.module:SPEC"``): ``tracker`` imports it
when a scenario names it, and no plug-in a scenario does not name; ``available_trackers``, for
the commands that list every tracker, imports them all.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from importlib.metadata import EntryPoint, entry_points
from types import MappingProxyType
from typing import Any

from robots.team.contract import TeamStrategy
from robots.team.engine import StraddleChain
from robots.team.settings import TeamSettings
from robots.team.tracker import TrackerSpec
from robots.trackers import (
    affine,
    combined,
    drifter,
    hybrid,
    local_pim,
    normal,
    paper,
    psi_kalman,
    psi_odometry,
)

__all__ = ["ENTRY_POINTS", "PluginError", "TrackerSpec", "TRACKERS", "available_trackers",
           "make_team", "registered_plugins", "tracker", "tracker_names"]

ENTRY_POINTS = "lcs_testbed.trackers"
"""The entry point group of trackers that other packages provide."""


class PluginError(ValueError):
    """A tracker registered under ``ENTRY_POINTS`` that cannot be used: its module does not
    load, its object is not a ``TrackerSpec``, or its name is taken."""

TRACKERS: dict[str, TrackerSpec] = {
    "paper": paper.SPEC,
    "drifter": drifter.SPEC,
    "normal": normal.SPEC,
    "affine": affine.SPEC,
    "local-pim": local_pim.SPEC,
    "hybrid": hybrid.SPEC,
    "psi-odometry": psi_odometry.SPEC,
    "psi-kalman": psi_kalman.SPEC,
    "combined": combined.SPEC,
}
"""The built-in trackers, by the name a scenario's ``strategy.name`` uses."""

RECOMMENDED = "psi-odometry"
"""The tracker the README recommends: the one place to change what ``recommended`` means."""

ALIASES: Mapping[str, str] = MappingProxyType({"recommended": RECOMMENDED})
"""Names that stand for a tracker (``strategy.name = "recommended"``); a run records the
tracker, never the alias (``resolve``)."""


def resolve(name: str) -> str:
    """The tracker's own name for ``name``: an alias's target, else ``name`` itself."""
    return ALIASES.get(name, name)


@functools.cache
def registered_plugins() -> Mapping[str, tuple[EntryPoint, ...]]:
    """The entry points under ``ENTRY_POINTS`` by tracker name, read from the installed
    packages' metadata (no plug-in is imported) once per process; ``cache_clear()`` reads
    them again."""
    found: dict[str, tuple[EntryPoint, ...]] = {}
    for entry in entry_points(group=ENTRY_POINTS):
        found[entry.name] = (*found.get(entry.name, ()), entry)
    return MappingProxyType(found)


def tracker_names() -> tuple[str, ...]:
    """The built-in trackers' names, then the plug-ins', none of them imported."""
    return tuple(dict.fromkeys([*TRACKERS, *registered_plugins()]))


@functools.cache
def _load(entry: EntryPoint) -> TrackerSpec:
    try:
        spec = entry.load()
    except Exception as err:  # whatever the plug-in's own import raises
        raise PluginError(f"entry point {entry.value!r} of tracker {entry.name!r} (group "
                          f"{ENTRY_POINTS!r}) does not load: {type(err).__name__}: "
                          f"{err}") from err
    if not isinstance(spec, TrackerSpec):
        raise PluginError(f"entry point {entry.value!r} of tracker {entry.name!r} is not a "
                          f"TrackerSpec (got {type(spec).__name__})")
    return spec


def tracker(name: str) -> TrackerSpec:
    """The spec of tracker ``name``: a built-in, or the plug-in registered under that name,
    imported now and no other. ValueError for an unknown name; ``PluginError`` when a plug-in
    takes the name of a tracker registered already, or does not load as a ``TrackerSpec``."""
    entries = registered_plugins().get(name, ())
    if entries and (name in TRACKERS or len(entries) > 1):
        entry = entries[0] if name in TRACKERS else entries[1]
        raise PluginError(f"tracker {name!r} of entry point {entry.value!r} clashes "
                          f"with a tracker of that name already registered")
    if name in TRACKERS:
        return TRACKERS[name]
    if not entries:
        raise ValueError(f"unknown tracker {name!r}; allowed: "
                         f"{', '.join([*tracker_names(), *ALIASES])}")
    return _load(entries[0])


def available_trackers() -> Mapping[str, TrackerSpec]:
    """Every tracker, built-ins first, each plug-in imported (``tracker``): for the commands
    that list them all; a scenario names one and loads that one (``tracker``)."""
    return MappingProxyType({name: tracker(name) for name in tracker_names()})


def make_team(name: str, team: TeamSettings | None = None,
              tracker_settings: Any | None = None) -> TeamStrategy:
    """A fresh chain of ``team.robots`` robots around tracker ``name``.

    ``team`` defaults to ``TeamSettings`` with the tracker's ``team_defaults``,
    ``tracker_settings`` to the tracker's default settings. ValueError for an unknown name or
    settings whose fields break a relation (their ``violations()``).
    """
    name = resolve(name)
    spec = tracker(name)
    team = TeamSettings(**spec.team_defaults) if team is None else team
    tracker_settings = spec.settings() if tracker_settings is None else tracker_settings
    if not isinstance(tracker_settings, spec.settings):
        raise TypeError(f"tracker {name!r} takes {spec.settings.__name__} "
                        f"(got {type(tracker_settings).__name__})")
    broken = [f"{field} {message}" for settings in (team, tracker_settings)
              for field, message in getattr(settings, "violations", list)()]
    if broken:
        raise ValueError(f"tracker {name!r}: " + "; ".join(broken))
    return StraddleChain(team, tracker_settings, spec.build)
