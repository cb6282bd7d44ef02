"""Whether one compiled period for a whole batch could keep every recorded run bit for bit
(docs/performance.md "Where the batch and arena goals stand").

The batch engine's goal needs the period of all its runs as one computation, compiled; the
runs' hashes hold only if that code computes what today's Python computes, to the last bit.
Four pieces of a run decide that, each checked here against what the run uses now:

- each run's noise: numba drawing from the run's own ``numpy.random.Generator``;
- ``math.hypot`` (CPython's, correctly rounded, in the straddlers' switching and the paper
  tracker's look-ahead and normal): its algorithm (a scaled sum of squares, each square exact by
  Dekker's product, one Newton correction), compiled, against ``math.hypot``; numpy's and libm's
  ``hypot`` beside it, which round differently;
- the IDW product ``weight @ flow`` (``robots.estimators.idw``): numba's ``@`` against numpy's,
  and a plain loop beside it;
- the IDW weight sums over the 3 h samples of a triple: numba's ``sum`` against numpy's
  (pairwise, 8 partial sums from 8 terms on), and numpy's order written out;
- ``cos``, ``sin``, ``atan2``, ``expm1`` compiled against ``math``'s, and numpy's ``cos``, ``sin``,
  ``arctan2`` against ``math``'s (equal only where numpy does not use its AVX-512 routines).

    .venv/bin/python benchmarks/compiled_equivalence.py
"""

from __future__ import annotations

import math
import os

import numba
import numpy as np

from testbed.flows.exact_math import cpython_hypot, pairwise_sum


@numba.njit
def _hypots(xs, ys):
    out = np.empty(xs.size)
    for i in range(xs.size):
        out[i] = cpython_hypot(xs[i], ys[i])
    return out


@numba.njit
def _draws(rng, n):
    out = np.empty(n)
    for i in range(n):
        out[i] = rng.standard_normal()
    return out


@numba.njit
def _libm(x, y):
    out = np.empty((4, x.size))
    for i in range(x.size):
        out[0, i], out[1, i] = math.cos(x[i]), math.sin(x[i])
        out[2, i], out[3, i] = math.atan2(y[i], x[i]), math.expm1(-abs(x[i]))
    return out


@numba.njit
def _matmul(a, b):
    return a @ b


@numba.njit
def _loop_matmul(a, b):
    out = np.zeros((a.shape[0], b.shape[1]))
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            for k in range(a.shape[1]):
                out[i, j] += a[i, k] * b[k, j]
    return out


@numba.njit
def _numba_sums(w):
    return w.sum(axis=-1)


@numba.njit
def _numpy_order_sums(w):
    out = np.empty(w.shape[0])
    for i in range(w.shape[0]):
        out[i] = pairwise_sum(w[i])
    return out


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f}; numba {numba.__version__}, "
          f"numpy {np.__version__}")
    rng = np.random.default_rng(0)

    a, b = np.random.default_rng(7), np.random.default_rng(7)
    same = np.array_equal(_draws(a, 100_000), b.standard_normal(100_000))
    print(f"noise: 100,000 standard normals drawn by numba from a run's Generator "
          f"{'equal' if same else 'DIFFER'}; the stream then continues in numpy "
          f"{'equal' if a.standard_normal() == b.standard_normal() else 'DIFFERENT'}")

    n = 1_000_000
    cases = {"uniform on [-5, 5]": (rng.uniform(-5, 5, n), rng.uniform(-5, 5, n)),
             "over 60 decades": (rng.standard_normal(n) * 10.0 ** rng.uniform(-30, 30, n),
                                 rng.standard_normal(n) * 10.0 ** rng.uniform(-30, 30, n)),
             "one side 1e-8 of the other": (rng.uniform(0.1, 0.2, n), rng.uniform(1e-9, 1e-8, n))}
    for label, (xs, ys) in cases.items():
        want = np.array([math.hypot(x, y) for x, y in zip(xs.tolist(), ys.tolist(), strict=True)])
        print(f"hypot, {label}: compiled CPython algorithm differs on "
              f"{int((_hypots(xs, ys) != want).sum())}, numpy's hypot on "
              f"{int((np.hypot(xs, ys) != want).sum())} of {n:,} pairs")

    xs, ys = rng.uniform(-10, 10, 200_000), rng.uniform(-10, 10, 200_000)
    pairs = list(zip(xs.tolist(), ys.tolist(), strict=True))
    python = np.array([[math.cos(x) for x, _ in pairs], [math.sin(x) for x, _ in pairs],
                       [math.atan2(y, x) for x, y in pairs],
                       [math.expm1(-abs(x)) for x, _ in pairs]])
    compiled = _libm(xs, ys)
    numpy_ = [np.cos(xs), np.sin(xs), np.arctan2(ys, xs)]
    print("of 200,000 arguments, compiled against math: " + ", ".join(
        f"{name} {int((compiled[k] != python[k]).sum())}"
        for k, name in enumerate(("cos", "sin", "atan2", "expm1"))) + "; numpy against math: " +
        ", ".join(f"{name} {int((numpy_[k] != python[k]).sum())}"
                  for k, name in enumerate(("cos", "sin", "arctan2"))))

    trials = bad = bad_loop = 0
    for samples in (3, 9, 15, 30):
        for _ in range(1000):
            weight, flow = rng.uniform(0, 10, (41, samples)), rng.standard_normal((samples, 2))
            want = weight @ flow
            trials += 1
            bad += not np.array_equal(_matmul(weight, flow), want)
            bad_loop += not np.array_equal(_loop_matmul(weight, flow), want)
    print(f"IDW product (41 x S) @ (S x 2), S = 3 ... 30: numba's @ differs on {bad}, a plain loop "
          f"on {bad_loop} of {trials:,}")

    for samples in (3, 6, 9, 15, 24, 30):
        weight = rng.uniform(0, 1e3, (2000, samples)) ** 2
        want = weight.sum(axis=-1)
        print(f"IDW weight sums of {samples:>2} terms: numba's sum differs on "
              f"{int((_numba_sums(weight) != want).sum()):>4}, numpy's order written out on "
              f"{int((_numpy_order_sums(weight) != want).sum())} of 2,000")


if __name__ == "__main__":
    main()
