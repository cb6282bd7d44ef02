"""SIGINT and SIGTERM: one clean way out of every command (docs/design.md "The run directory").

``interruptible`` (installed once by the CLI) turns both signals into ``Interrupted``, a
``KeyboardInterrupt`` that carries the signal, so that every ``finally`` and context manager on
the way out removes what it started and the command exits 128 + the signal's number with one
line. ``held`` delays both across a step that must not stop halfway: a call of a compiled loop
(numba calls back into Python, where an exception crashes the process) or putting an output in
place. Handlers can be set and run only in the main thread; elsewhere both are no-ops.

A signal that lands while numba compiles a function on first call is delivered again a moment
later: the compiler runs Python inside ctypes callbacks (llvmlite's object cache), where a raised
exception is printed and dropped, and the command would go on as if never interrupted.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["SIGNALS", "Interrupted", "held", "interruptible"]

SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""The signals that stop a command cleanly."""

REDELIVERY_DELAY = 0.05
"""Seconds after which a signal that landed inside the JIT compiler is sent again."""

_COMPILER_MODULES = ("llvmlite.",)

_holding = 0
"""How many ``held`` blocks are open under ``interruptible``'s handler (main thread only)."""
_held_back: list[int] = []
"""The signals that handler held back, to raise when the last of those blocks ends."""
_handling = False
"""Whether ``interruptible``'s handler is the one installed."""


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived; ``exit_code`` is the shell's 128 + signal number."""

    def __init__(self, signum: int):
        self.signum = signal.Signals(signum)
        super().__init__(self.signum.name)

    @property
    def exit_code(self) -> int:
        return 128 + int(self.signum)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _in_compiler(frame) -> bool:
    """Whether ``frame`` or a caller of it is llvmlite's code, where ctypes calls back."""
    while frame is not None:
        if frame.f_globals.get("__name__", "").startswith(_COMPILER_MODULES):
            return True
        frame = frame.f_back
    return False


def _redeliver(signum: int) -> None:
    """Send ``signum`` to this process again after ``REDELIVERY_DELAY``."""
    timer = threading.Timer(REDELIVERY_DELAY, os.kill, (os.getpid(), signum))
    timer.daemon = True
    timer.start()


def _restore(handlers: dict) -> None:
    for sig, old in handlers.items():
        signal.signal(sig, signal.SIG_DFL if old is None else old)  # None: set outside Python


@contextmanager
def interruptible() -> Iterator[None]:
    """Within the block, the first SIGINT or SIGTERM raises ``Interrupted``; later ones are
    ignored while the way out cleans up. A signal ignored when the block starts (SIGINT of a
    background job, ``nohup``) stays ignored; one that lands in the JIT compiler comes again
    (module docstring). The previous handlers come back at the end."""
    if not _main_thread():
        yield
        return
    global _handling
    fired: list[int] = []

    def handler(signum, frame):
        if fired:
            return
        if _holding:
            _held_back.append(signum)
            return
        if _in_compiler(frame):
            _redeliver(signum)
            return
        fired.append(signum)
        raise Interrupted(signum)

    before = {sig: signal.getsignal(sig) for sig in SIGNALS}
    outer = _handling
    try:
        for sig, old in before.items():
            if old is not signal.SIG_IGN:
                signal.signal(sig, handler)
        _handling = True
        yield
    finally:
        _restore(before)
        _handling = outer


@contextmanager
def held() -> Iterator[None]:
    """Run the block with SIGINT and SIGTERM held back, then deliver the ones that arrived to
    the handlers that were in place before (``signal.raise_signal``). Nests. Under
    ``interruptible`` its handler holds them back itself, which costs a counter (swapping the
    handlers cost 50 us a block: a fifth of a PIM truth's time, whose compiled loops it holds)."""
    global _holding
    if not _main_thread():
        yield
        return
    if _handling:
        _holding += 1
        try:
            yield
        finally:
            _holding -= 1
            if not _holding and _held_back:
                sig = _held_back[0]
                _held_back.clear()
                signal.raise_signal(sig)
        return
    caught: list[int] = []
    before = {sig: signal.signal(sig, lambda signum, frame: caught.append(signum))
              for sig in SIGNALS}
    try:
        yield
    finally:
        _restore(before)
        for sig in dict.fromkeys(caught):
            signal.raise_signal(sig)
