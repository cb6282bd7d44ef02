"""Reading the ``.npz`` files that the file truths name (``kind = "curve"``, ``"levelset"``):
every problem is one line naming the file and the array (docs/design.md "Ground truth and
scores")."""

from __future__ import annotations

import numpy as np

from testbed.errors import UsageError

__all__ = ["open_truth_file", "truth_array"]


def truth_array(data, name: str, path: str, what: str) -> np.ndarray:
    if name not in data.files:
        raise UsageError(f"[truth] {path}: no array '{name}' ({what}); the file holds "
                         f"{', '.join(data.files) or 'nothing'}")
    value = np.asarray(data[name])
    if value.dtype.kind not in "fiub":
        raise UsageError(f"[truth] {path}: array '{name}' must be numeric, got {value.dtype}")
    return value.astype(float) if value.dtype.kind != "b" else value


def open_truth_file(path: str):
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError) as err:
        raise UsageError(f"[truth] {path}: not an .npz archive of named arrays ({err})") from None


