"""Many teams stepped, or many trackers commanded, at once (docs/trackers.md "Batches"): the
items that can share one array computation are gathered by a key, each group is answered by one
call, and the answers come back in the items' order."""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from typing import TypeVar

__all__ = ["in_groups"]

Item = TypeVar("Item")
Answer = TypeVar("Answer")


def in_groups(items: Sequence[Item], key: Callable[[Item], Hashable],
              answer: Callable[[list[Item]], list[Answer]]) -> list[Answer]:
    """``answer(group)`` for the items of each ``key``, groups in the order they first appear;
    the answers in the order of ``items``."""
    groups: dict[Hashable, list[int]] = {}
    for i, item in enumerate(items):
        groups.setdefault(key(item), []).append(i)
    answers: list[Answer | None] = [None] * len(items)
    for members in groups.values():
        for i, one in zip(members, answer([items[i] for i in members]), strict=True):
            answers[i] = one
    return answers
