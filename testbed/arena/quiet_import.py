"""PyBullet imported without its banner: the one place the testbed imports ``pybullet``.

PyBullet's C extension prints ``pybullet build time: ...`` on stdout when it is imported, which
would come before a command's one-line error, even with ``--quiet`` (docs/design.md
"Settings"). ``import_without_banner`` points file descriptors 1 and 2 at files
while the module loads, flushes C's stdio buffers into them, and writes back to the same stream
everything else the import printed: a warning or an error message is never hidden.
"""

from __future__ import annotations

import ctypes
import importlib
import os
import sys
import tempfile
from contextlib import ExitStack
from types import ModuleType

__all__ = ["BANNER", "import_without_banner", "pybullet"]

BANNER = "pybullet build time:"
"""How the line PyBullet prints at import begins."""


def _flush_c_stdio() -> None:
    """Flush C's ``stdout`` and ``stderr`` buffers (``fflush(NULL)``) into their descriptors."""
    if os.name == "posix":
        ctypes.CDLL(None).fflush(None)


def import_without_banner(name: str, banner: str) -> ModuleType:
    """Import module ``name``; of what the import prints on fds 1 and 2, drop the lines that
    begin with ``banner`` and write the others back to the stream they were printed on."""
    streams = (sys.stdout, sys.stderr)
    for stream in streams:
        stream.flush()
    with ExitStack() as stack:
        captures = [stack.enter_context(tempfile.TemporaryFile()) for _ in streams]
        saved = [os.dup(fd) for fd in (1, 2)]
        try:
            for fd, capture in zip((1, 2), captures, strict=True):
                os.dup2(capture.fileno(), fd)
            return importlib.import_module(name)
        finally:
            _flush_c_stdio()
            for fd, copy in zip((1, 2), saved, strict=True):
                os.dup2(copy, fd)
                os.close(copy)
            for stream, capture in zip(streams, captures, strict=True):
                capture.seek(0)
                lines = capture.read().decode(errors="replace").splitlines(keepends=True)
                stream.write("".join(line for line in lines if not line.startswith(banner)))
                stream.flush()


pybullet = import_without_banner("pybullet", BANNER)
