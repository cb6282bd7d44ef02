"""The errors of bad input, each raised where it happens and worded once (docs/design.md
"Errors").

A component raises its typed error with the plain reason and the user-facing ``key`` to blame
(``truth.path``), or the ``table`` where no one key is (``truth``); it does not say where that
value came from. The layer that
knows (the settings, the run's assembly, the CLI) places the error (``placed``,
``InputError.at``) and ``worded`` makes it the one line the CLI prints with exit code 2.
"""

from __future__ import annotations

import contextlib
import copy
from collections.abc import Callable, Iterator


class InputError(ValueError):
    """Bad input from the user: the ``reason``, the dotted ``key`` or the ``table`` that gave it
    (or neither) and ``where`` it came from (a file or ``--set`` argument, None until placed)."""

    def __init__(self, reason: str, *, key: str | None = None, table: str | None = None,
                 where: str | None = None) -> None:
        super().__init__(reason)
        self.reason, self.key, self.table, self.where = reason, key, table, where

    def at(self, origin_of: Callable[[str], str]) -> InputError:
        """This error placed where its key or table came from (``origin_of``, as
        ``Origins.of``); an error that is placed already, or names neither, as it is."""
        blamed = self.key or self.table
        if self.where is not None or blamed is None:
            return self
        placed = copy.copy(self)
        placed.where = origin_of(blamed)
        return placed

    def __str__(self) -> str:
        return worded(self)


@contextlib.contextmanager
def placed(origin_of: Callable[[str], str]) -> Iterator[None]:
    """Within it, an ``InputError`` is placed where its key came from (``InputError.at``)."""
    try:
        yield
    except InputError as err:
        raise err.at(origin_of) from None


def worded(err: InputError) -> str:
    """The one line of ``err``: where, the key or table, the reason (``lab.toml: key
    'truth.path': ...``, ``lab.toml: [truth]: ...``)."""
    blamed = f"key '{err.key}'" if err.key else err.table and f"[{err.table}]"
    head = [part for part in (err.where, blamed) if part]
    return ": ".join([*head, err.reason])


UsageError = InputError
"""The name the settings and the commands raise it by, with the whole line: they know where
each value came from."""


class OutputError(InputError):
    """An output directory that cannot be written, replaced or resumed (docs/design.md "The run
    directory")."""


class StartError(InputError):
    """A start formation that cannot be placed or that no run could score (docs/design.md
    "Settings")."""


class DataFileError(InputError):
    """A data file that does not hold what its key asks for: a missing array, the wrong shape
    (docs/design.md "Ground truth and scores")."""
