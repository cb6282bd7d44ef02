"""Means over seeds with their intervals, and numbers printed to hold within them
(docs/paper-readings.md "The reproduction over seeds")."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence

import numpy as np
from scipy.stats import t as student_t

__all__ = ["CONFIDENCE", "counted", "half_width", "interval_cell", "last_digit", "mean_cell"]

CONFIDENCE = 0.95
"""The level of the intervals about the means over seeds."""


def half_width(values: Sequence[float], level: float = CONFIDENCE) -> float:
    """Half-width of the Student t interval about the mean of ``values`` at ``level`` (NaN for
    fewer than two values): t_{(1+level)/2, n-1} s / sqrt(n)."""
    n = len(values)
    if n < 2:
        return math.nan
    return float(student_t.ppf(0.5 + level / 2, n - 1) * np.std(values, ddof=1) / math.sqrt(n))


def last_digit(text: str) -> float:
    """The place value of the last digit of a printed number ("0.0415" -> 1e-4, "38" -> 1,
    "5e-06" -> 1e-6)."""
    mantissa, _, exponent = text.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (int(exponent or 0) - decimals)


def interval_cell(mean: float, half: float, spec: str, scale: float = 1.0, unit: str = "") -> str:
    """``mean`` printed by ``spec`` (times ``scale``, then ``unit``), with the half-width ``half``
    of its interval as "± h" where that is more than half the printed last digit: the interval
    the number holds within."""
    text = f"{scale * mean:{spec}}"
    if math.isfinite(half) and scale * half > last_digit(text) / 2:
        return f"{text}{unit} ± {scale * half:.2g}{unit}"
    return f"{text}{unit}"


def mean_cell(values: Sequence[float], spec: str, scale: float = 1.0, unit: str = "") -> str:
    """The mean of ``values`` with the half-width of its interval (``half_width``), printed by
    ``interval_cell``."""
    return interval_cell(float(np.mean(values)), half_width(values), spec, scale, unit)


def counted(words: Sequence[str]) -> str:
    """What a set of seeds says: "holds" when every seed says so, else each word with its
    count, commonest first ("lost 3, holds 2")."""
    counts = Counter(words).most_common()
    if len(counts) == 1:
        return counts[0][0]
    return ", ".join(f"{word} {n}" for word, n in counts)
