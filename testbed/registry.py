"""One registry per pluggable kind: flows, truths, localizer modes, backends and starts
(docs/design.md "Registries").

A component of a kind is one module that defines its settings class, its builder and a spec
(``Spec``, or the kind's subclass of it with what the kind needs to know, such as a backend's
capabilities), plus one ``register`` of that spec with the kind's ``Registry``. A component
from another package registers the same spec under the kind's entry point group
(``lcs_testbed.<kind>s``, ``name = "package.module:SPEC"``): ``get`` imports it when a scenario
names it, and no plug-in a scenario does not name, as the trackers do (docs/trackers.md).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any, Generic, TypeVar

from testbed.errors import UsageError

__all__ = ["PluginError", "Registry", "Spec"]


@dataclass(frozen=True)
class Spec:
    """A component of a pluggable kind: the ``name`` a scenario chooses it by, the ``settings``
    class of its table and the ``build`` that makes it from those settings."""

    name: str
    settings: type
    build: Callable[..., Any]


class PluginError(UsageError):
    """A component that cannot be registered: its name is taken, or its entry point does not
    load as the kind's spec."""


S = TypeVar("S", bound=Spec)


class Registry(Generic[S]):
    """The components of one ``kind`` by name: the built-ins registered by their modules, then
    the plug-ins of entry point ``group``, each imported only when asked for by name."""

    def __init__(self, kind: str, group: str, spec_type: type[S] = Spec) -> None:
        self.kind, self.group, self.spec_type = kind, group, spec_type
        self._specs: dict[str, S] = {}
        self._plugged: set[str] = set()
        """The names of ``_specs`` that came from an entry point."""

    def register(self, spec: S) -> S:
        """Add ``spec``; PluginError when it is not the kind's spec or its name is taken."""
        if not isinstance(spec, self.spec_type):
            raise PluginError(f"a {self.kind} must be registered as a {self.spec_type.__name__} "
                              f"(got {type(spec).__name__})")
        if spec.name in self._specs:
            raise PluginError(f"{self.kind} {spec.name!r} is registered already")
        self._specs[spec.name] = spec
        return spec

    def plugins(self) -> dict[str, EntryPoint]:
        """The entry points of ``group`` by name, read from the installed packages' metadata
        (none imported); PluginError for a name that two of them, or a built-in, take."""
        found: dict[str, EntryPoint] = {}
        for entry in _entry_points(self.group):
            if entry.name in found or (entry.name in self._specs
                                       and entry.name not in self._plugged):
                raise PluginError(f"{self.kind} {entry.name!r} of entry point {entry.value!r} "
                                  f"(group {self.group!r}) clashes with a {self.kind} of that "
                                  f"name already registered")
            found[entry.name] = entry
        return found

    def names(self) -> tuple[str, ...]:
        """The built-ins' names, then the plug-ins', none of them imported."""
        return (*self._specs, *(n for n in self.plugins() if n not in self._specs))

    def get(self, name: str) -> S:
        """The spec of ``name``: a built-in, or the plug-in registered under that name, imported
        now and no other. UsageError (one line, the allowed names) for an unknown name."""
        if name in self._specs and name not in self._plugged:
            self.plugins()  # a plug-in that takes a built-in's name is refused, not shadowed
        if name in self._specs:
            return self._specs[name]
        entry = self.plugins().get(name) if isinstance(name, str) else None
        if entry is None:
            raise UsageError(f"unknown {self.kind} {name!r}; allowed: {', '.join(self.names())}")
        try:
            spec = entry.load()
        except Exception as err:  # whatever the plug-in's own import raises
            raise PluginError(f"entry point {entry.value!r} of {self.kind} {name!r} (group "
                              f"{self.group!r}) does not load: {type(err).__name__}: "
                              f"{err}") from err
        if getattr(spec, "name", None) != name:
            raise PluginError(f"entry point {entry.value!r} of {self.kind} {name!r} holds a spec "
                              f"named {getattr(spec, 'name', None)!r}")
        self.register(spec)
        self._plugged.add(name)
        return spec

    def loaded(self) -> tuple[S, ...]:
        """The components registered so far: the built-ins and the plug-ins asked for, none
        imported now (for the messages that name who reads a key)."""
        return tuple(self._specs.values())

    def specs(self) -> tuple[S, ...]:
        """Every component, built-ins first, each plug-in imported: for the listings and the
        schema; a scenario names one and loads that one (``get``)."""
        return tuple(self.get(name) for name in self.names())


@functools.cache
def _entry_points(group: str) -> tuple[EntryPoint, ...]:
    """The installed entry points of ``group``, read once per process (``cache_clear`` reads
    them again)."""
    return tuple(entry_points(group=group))
