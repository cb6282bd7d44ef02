"""Time the team's ``step`` (robots/team/engine.py) on a 120 s run: the paper tracker in a
chain of 3 (robots/trackers/paper.py), and the hybrid, psi-odometry and psi-kalman trackers
for comparison.

A kinematic run calls ``step`` 1200 times (control period 0.1 s); the goal is
the whole run in about 0.12 s, so ``step`` should stay well under 100 us. The
world here is the plainest one possible (an exact linear saddle, Euler
steps) so that the figure is the strategy's own cost.
"""

from __future__ import annotations

import time

import numpy as np

from robots.team import TeamObservation, TeamSettings
from robots.trackers import TRACKERS, make_team

STEPS, PERIOD, LAM = 1200, 0.1, 0.04


def _flow(x: np.ndarray) -> np.ndarray:
    return np.stack([LAM * x[:, 0], -LAM * x[:, 1]], axis=-1)


def run(tracker: str, team: dict, settings: dict) -> tuple[float, float]:
    """(microseconds per step, seconds per run) of one 120 s run of a chain of 3."""
    spec = TRACKERS[tracker]
    strategy = make_team(tracker, TeamSettings(**{**spec.team_defaults, **team}),
                         spec.settings(**settings))
    d = strategy.settings.d_min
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
        ("paper", "M=41 h=1 (goal: well under 100 us)", {}, {}),
        ("paper", "M=41 h=1 memoryless", {"switching": "memoryless"}, {}),
        ("paper", "M=41 h=3", {"history": 3}, {}),
        ("paper", "M=81 h=5", {"history": 5}, {"segment_points": 81}),
        ("hybrid", "h=8 (its default)", {}, {}),
        ("psi-odometry", "h=8 (its default)", {}, {}),
        ("psi-kalman", "h=8 (its default)", {}, {}),
    ]
    for tracker, name, team, settings in cases:
        best = min(run(tracker, team, settings) for _ in range(5))
        print(f"{tracker} tracker step, {name:36s} {best[0]:6.1f} us/step  {best[1]:.3f} s/run")


if __name__ == "__main__":
    main()
