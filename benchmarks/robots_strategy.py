"""Time the paper strategy's ``step`` (robots/paper_strategy.py) on a 120 s run.

A kinematic run calls ``step`` 1200 times (control period 0.1 s); the goal is
the whole run in about 0.12 s, so ``step`` should stay well under 100 us. The
world here is the plainest one possible (an exact linear saddle, Euler
steps) so that the figure is the strategy's own cost.
"""

from __future__ import annotations

import time

import numpy as np

from robots.strategies import make_strategy
from robots.team import TeamObservation

STEPS, PERIOD, LAM = 1200, 0.1, 0.04


def _flow(x: np.ndarray) -> np.ndarray:
    return np.stack([LAM * x[:, 0], -LAM * x[:, 1]], axis=-1)


def run(params: dict) -> tuple[float, float]:
    """(microseconds per step, seconds per run) of one 120 s run."""
    strategy = make_strategy("paper", params)
    d = strategy.params.d_min
    x = np.array([[-d, 7.0], [0.0, 7.0], [d, 7.0]])
    stamps = np.empty(3)
    spent = 0.0
    for k in range(STEPS):
        t = k * PERIOD
        stamps.fill(t)
        u = _flow(x)
        obs = TeamObservation(t, x, u, stamps.copy())
        start = time.perf_counter()
        cmd = strategy.step(obs)
        spent += time.perf_counter() - start
        x = x + PERIOD * (cmd.velocity + u)
    return spent / STEPS * 1e6, spent


def main() -> None:
    cases = [
        ("M=41 h=1 (goal: well under 100 us)", {}),
        ("M=41 h=1 memoryless", {"switching": "memoryless"}),
        ("M=41 h=3", {"history": 3}),
        ("M=81 h=5", {"segment_points": 81, "history": 5}),
    ]
    for name, params in cases:
        best = min(run(params) for _ in range(5))
        print(f"paper strategy step, {name:36s} {best[0]:6.1f} us/step  {best[1]:.3f} s/run")


if __name__ == "__main__":
    main()
