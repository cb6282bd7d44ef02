"""An interrupt reported as what it is, through the libraries a study calls (docs/design.md
"Studies: many runs")."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["interrupt_first"]


@contextmanager
def interrupt_first() -> Iterator[None]:
    """Re-raise an interrupt that a library turned into another error on its way out (a Dask
    lock it broke, matplotlib's "Invalid bounding box"), so that the interrupt is reported."""
    try:
        yield
    except Exception as err:
        if isinstance(err.__context__, KeyboardInterrupt):
            raise err.__context__ from None
        raise
