"""The errors of bad input, each raised where it happens and worded once (docs/design.md
"Errors").

A component raises its typed error with the plain reason and, where one value is to blame, the
user-facing ``key`` (``truth.path``); it does not say where that value came from. The layer that
knows (the settings, the run's assembly, the CLI) places the error with ``InputError.at`` and
``worded`` makes it the one line the CLI prints with exit code 2.
"""

from __future__ import annotations

import copy
from collections.abc import Callable


class InputError(ValueError):
    """Bad input from the user: the ``reason``, the dotted ``key`` that gave it (or None) and
    ``where`` that value came from (a file or ``--set`` argument, None until placed)."""

    def __init__(self, reason: str, *, key: str | None = None, where: str | None = None) -> None:
        super().__init__(reason)
        self.reason, self.key, self.where = reason, key, where

    def at(self, origin_of: Callable[[str], str]) -> InputError:
        """This error placed where its key came from (``origin_of(key)``, as ``Origins.of``);
        an error that is placed already, or names no key, as it is."""
        if self.where is not None or self.key is None:
            return self
        placed = copy.copy(self)
        placed.where = origin_of(self.key)
        return placed

    def __str__(self) -> str:
        return worded(self)


def worded(err: InputError) -> str:
    """The one line of ``err``: where, the key, the reason (``lab.toml: key 'truth.path': ...``)."""
    head = [part for part in (err.where, err.key and f"key '{err.key}'") if part]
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
