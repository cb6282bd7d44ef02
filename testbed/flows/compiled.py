"""Compiled loops over a flow's kernel, cached on disk across processes.

A loop that calls a flow's kernel (the kinematic integrator, the probe's sampler) is built per
kernel as a closure over it, so that numba does not type a function argument at every call.
numba keys a closure's on-disk cache by the pickle of its cells, which holds each dispatcher's
per-process id, so such a cache is written and never read: every run paid seconds of compiling
at its start (docs/performance.md "What the compiled cache saves"); and it keys a function by
its own bytecode only, so a change in a function it calls goes unseen. ``cached_jit`` keys the
cache by what the machine code depends on instead.

numba also names a function's machine code by its qualified name and a counter of the process
that compiled it. Two closures of one factory over different kernels (the boundary flows'
kernels, the loops built per kernel) share the qualified name, so two processes can give them
one symbol. A process that compiles one and loads the other from the cache then runs one body
for both: a star run loaded its sampler beside a sine one compiled in the same process and
sampled the sine flow (docs/changes.md "A compiled loop loaded from the cache ran another flow's
kernel"). ``njit_by_content`` and ``cached_jit`` therefore name a closure by what its machine
code depends on: closures that differ in content differ in name.

numba keeps the entries of one name in numbered files listed in an index that each saving
process reads, changes and writes back; two processes saving at once can take one number, and
the index then gives one entry's key the other's machine code. ``cached_jit`` stores each entry
in a file of its own, named by the digest of its whole key and holding the key, which a load
checks (docs/design.md "The compiled cache").
"""

from __future__ import annotations

import functools
import hashlib
import pickle
import sys
import types
from collections.abc import Callable

import numba
import numpy as np
from numba.core.caching import FunctionCache, IndexDataCacheFile
from numba.core.registry import CPUDispatcher

__all__ = ["cached_jit", "njit_by_content"]


def _source(path: str, hasher) -> None:
    with open(path, "rb") as source:
        hasher.update(hashlib.sha256(source.read()).digest())


def _fingerprint(fn: Callable, hasher, seen: set) -> None:
    """Feed ``hasher`` what ``fn``'s compiled code depends on: its module, name, bytecode and
    constants, its source file's bytes, and the same of every compiled function it reaches
    through its closure cells and globals (with their numba options); the cell and global
    values numba freezes as constants by pickle, others by type; modules by name and kind (the
    ground truth's lock-step numpy is not numpy, and its class's source counts)."""
    if fn in seen:
        return
    seen.add(fn)
    code = fn.__code__
    hasher.update(f"{fn.__module__}.{fn.__qualname__}".encode())
    hasher.update(code.co_code)
    hasher.update(repr([c for c in code.co_consts if not isinstance(c, types.CodeType)]).encode())
    _source(code.co_filename, hasher)
    cells = [cell.cell_contents for cell in fn.__closure__ or ()]
    names = [fn.__globals__[name] for name in code.co_names if name in fn.__globals__]
    for value in cells + names:
        if isinstance(value, CPUDispatcher):
            hasher.update(repr(sorted(value.targetoptions.items())).encode())
            _fingerprint(value.py_func, hasher, seen)
        elif isinstance(value, types.FunctionType):
            _fingerprint(value, hasher, seen)
        elif isinstance(value, types.ModuleType):
            hasher.update(f"{type(value).__qualname__}:{value.__name__}".encode())
            if type(value) is not types.ModuleType:  # a stand-in: its class's own source
                _source(sys.modules[type(value).__module__].__file__, hasher)
        elif isinstance(value, (bool, int, float, complex, str, bytes, tuple, np.ndarray)):
            hasher.update(pickle.dumps(value))  # numba freezes these into the code
        else:
            hasher.update(type(value).__qualname__.encode())


class _EntryFile(IndexDataCacheFile):
    """numba's cache file without its index (module docstring): an entry is a file of its own,
    named by the digest of its key and holding the key, which a load checks (another key there
    compiles anew); numba writes it to a temporary file and renames it into place."""

    def save(self, key, data):
        self._save_data(self._entry_name(key), (key, data))

    def load(self, key):
        try:
            stored, data = self._load_data(self._entry_name(key))
        except FileNotFoundError:
            return None
        return data if stored == key else None

    def _entry_name(self, key) -> str:
        sig, magic, content = key
        digest = hashlib.sha256(repr((str(sig), magic, content)).encode()).hexdigest()
        return self._data_name_pattern.replace("{number:d}", digest[:32])


class _Cache(FunctionCache):
    """numba's on-disk cache, keyed by ``_fingerprint``, the numba options and numba's version
    instead of numba's key, each entry in its own file (``_EntryFile``)."""

    def __init__(self, py_func: Callable, options: dict):
        super().__init__(py_func)
        self._cache_file = _EntryFile(self._cache_path, self._impl.filename_base, None)
        self._options = options

    @functools.cached_property
    def _content(self) -> str:
        """Computed once, so that every entry of this function in this process has one key."""
        hasher = hashlib.sha256(f"{numba.__version__}{sorted(self._options.items())}".encode())
        _fingerprint(self._py_func, hasher, set())
        return hasher.hexdigest()

    def _index_key(self, sig, codegen):
        return sig, codegen.magic_tuple(), self._content


def _named_by_content(fn: Callable, options: dict) -> Callable:
    """``fn``, renamed (once) when a factory made it (its qualified name has ``<locals>``): the
    name gets the digest of ``_fingerprint`` and of the numba ``options`` it is compiled with,
    so that a loop built both serial and parallel is two names and two cache entries (module
    docstring)."""
    if "<locals>" in fn.__qualname__ and not getattr(fn, "_named_by_content", False):
        hasher = hashlib.sha256(repr(sorted(options.items())).encode())
        _fingerprint(fn, hasher, set())
        fn.__qualname__ = f"{fn.__qualname__}_{hasher.hexdigest()[:16]}"
        fn._named_by_content = True
    return fn


def njit_by_content(fn: Callable | None = None, **options) -> Callable:
    """``numba.njit(**options)(fn)`` for a function a factory makes, named by its content
    (module docstring); usable as ``@njit_by_content`` and ``@njit_by_content(**options)``."""
    if fn is None:
        return lambda fn: njit_by_content(fn, **options)
    return numba.njit(**options)(_named_by_content(fn, options))


def cached_jit(fn: Callable, **options) -> Callable:
    """``numba.njit(**options)(fn)`` cached on disk: a later process loads the machine code
    instead of compiling it again, also for a closure over compiled kernels, and a change in a
    function it calls compiles it anew (numba's own key misses both); a closure is named by its
    content (module docstring). Where the package folder is not writable numba caches in
    NUMBA_CACHE_DIR or the user's cache folder; where nothing is, each process compiles, as
    without a cache."""
    dispatcher = njit_by_content(fn, **options)
    try:
        dispatcher._cache = _Cache(dispatcher.py_func, options)
    except RuntimeError:  # numba: "no locator available" (no writable cache folder)
        pass
    return dispatcher
