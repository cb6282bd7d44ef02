"""Reading the ``.npz`` files that the file truths name (``kind = "curve"``, ``"levelset"``):
every problem is a ``DataFileError`` of key ``truth.path`` naming the file and the array
(docs/design.md "Ground truth and scores", "Errors")."""

from __future__ import annotations

import numpy as np

from testbed.errors import DataFileError

__all__ = ["TRUTH_PATH", "open_truth_file", "truth_array"]

TRUTH_PATH = "truth.path"
"""The key that names a file truth's file."""


def truth_array(data, name: str, path: str, what: str) -> np.ndarray:
    if name not in data.files:
        raise DataFileError(f"{path}: no array '{name}' ({what}); the file holds "
                            f"{', '.join(data.files) or 'nothing'}", key=TRUTH_PATH)
    value = np.asarray(data[name])
    if value.dtype.kind not in "fiub":
        raise DataFileError(f"{path}: array '{name}' must be numeric, got {value.dtype}",
                            key=TRUTH_PATH)
    return value.astype(float) if value.dtype.kind != "b" else value


def open_truth_file(path: str):
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError) as err:
        raise DataFileError(f"{path}: not an .npz archive of named arrays ({err})",
                            key=TRUTH_PATH) from None


