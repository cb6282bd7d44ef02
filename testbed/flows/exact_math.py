"""Compiled twins of the float functions a run computes in Python or numpy, to the last bit
(docs/performance.md "Where the batch and arena goals stand"): CPython's correctly rounded
``math.hypot`` and numpy's pairwise sum of a row. numba's own ``math.hypot`` is libm's and its
``sum`` adds in order, both a few ulps off; ``benchmarks/compiled_equivalence.py`` checks these
against Python and numpy."""

from __future__ import annotations

import math

import numba

__all__ = ["cpython_hypot", "pairwise_sum"]

DBL_MIN = 2.2250738585072014e-308


@numba.njit(inline="always")
def _split(x):
    t = x * 134217729.0  # 2**27 + 1, Veltkamp's constant
    hi = t - (t - x)
    return hi, x - hi


@numba.njit(inline="always")
def _product(x, y):
    """x y as hi + lo, exactly (Dekker; what CPython gets from fma)."""
    z = x * y
    xh, xl = _split(x)
    yh, yl = _split(y)
    return z, ((xh * yh - z) + xh * yl + xl * yh) + xl * yl


@numba.njit
def _scaled_hypot(a, b, scale):
    """CPython's scaled sum of squares with one Newton correction, for finite a, b >= 0."""
    total, low1, low2 = 1.0, 0.0, 0.0
    for x in (a * scale, b * scale):
        hi, lo = _product(x, x)
        s = total + hi
        low2 += (total - s) + hi
        total, low1 = s, low1 + lo
    h = math.sqrt(total - 1.0 + (low1 + low2))
    hi, lo = _product(-h, h)
    s = total + hi
    low2 += (total - s) + hi
    total, low1 = s, low1 + lo
    h += (total - 1.0 + (low1 + low2)) / (2.0 * h)
    return h / scale


@numba.njit
def cpython_hypot(a, b):
    """CPython 3.11's ``math.hypot(a, b)`` (``vector_norm`` in Modules/mathmodule.c)."""
    a, b = abs(a), abs(b)
    if math.isinf(a) or math.isinf(b):
        return math.inf
    if math.isnan(a) or math.isnan(b):
        return math.nan
    largest = max(a, b)
    if largest == 0.0:
        return 0.0
    exponent = math.frexp(largest)[1]
    if exponent < -1023:  # subnormal: scale up first
        return DBL_MIN * _scaled_hypot(a / DBL_MIN, b / DBL_MIN,
                                       math.ldexp(1.0, -math.frexp(largest / DBL_MIN)[1]))
    return _scaled_hypot(a, b, math.ldexp(1.0, -exponent))


@numba.njit
def pairwise_sum(a):
    """numpy's sum of a contiguous 1-d array of up to 128 terms (its pairwise block size):
    in order below 8 terms, else 8 partial sums combined as a tree, then the rest in order."""
    n = a.size
    if n < 8:
        total = 0.0
        for i in range(n):
            total += a[i]
        return total
    r0, r1, r2, r3 = a[0], a[1], a[2], a[3]
    r4, r5, r6, r7 = a[4], a[5], a[6], a[7]
    i = 8
    while i + 8 <= n:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        total += a[i]
        i += 1
    return total
