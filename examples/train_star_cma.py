"""Train a linear policy for the team on ``star`` with CMA-ES, and print how much it improved
(docs/envs.md "A training example").

The policy: each robot asks for a through-water velocity ``top_speed * tanh(W f)`` from the flow
``f`` it measured, over the flow's bound (``env.unwrapped.episode.bounds.speed``); the action is
that velocity's (V, theta), V capped at the top speed. One 2 x 2 ``W`` for every robot: 4
parameters; all zero is the team that drifts with the current (V = 0). Richer policies did
worse in the same budget, measured on a loaded machine: with a bias (6 parameters) or also the
robot's position relative to the team's centroid (10), 80 episodes of CMA-ES found nothing
better than drifting, since almost every step away from zero breaks the formation and the first
loss of a straddle ends the episode.

CMA-ES (the ``cma`` package, Hansen's reference implementation: pure Python on numpy, one
``pip install cma``) minimises minus the episode's return (``lcs_testbed/Team-v0``'s reward:
1 per period while every straddle holds, minus the tracker's distance to the boundary over
d_min; the episode ends on the first loss of a straddle). A gradient method with a neural
policy (stable-baselines3) would need torch, far heavier than the task; 30 parameters are what
an evolution strategy handles in a hundred episodes.

    python examples/train_star_cma.py                  # 24 generations of 8, a few minutes
    python examples/train_star_cma.py --generations 1 --popsize 4 --duration 60

It prints the return, the periods the straddle held and the share of the episode that is, for
the policy it starts from (all zeros: drifting) and the best CMA-ES found, on
star (noise-free, so one episode is all of it) and on a held-out test it never trained on,
star with environmental and measurement noise at seeds 100-102.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import cma
import gymnasium as gym
import numpy as np

import testbed.envs  # noqa: F401 - registers lcs_testbed/Team-v0

PARAMETERS = 4


@dataclass(frozen=True)
class Score:
    """The mean ``episode_return``, periods held and ``held_share`` (periods held over the
    scenario's periods) over some seeds."""

    episode_return: float
    periods_held: float
    held_share: float


def act(theta: np.ndarray, obs: dict, speed_bound: float, top_speed: float) -> np.ndarray:
    """(N, 2) (V, theta) of the linear policy ``theta`` (PARAMETERS,) (module docstring)."""
    velocity = top_speed * np.tanh(obs["flow"] / speed_bound @ theta.reshape(2, 2).T)
    speed = np.minimum(np.hypot(velocity[:, 0], velocity[:, 1]), top_speed)
    return np.column_stack([speed, np.arctan2(velocity[:, 1], velocity[:, 0])])


NOISY = ("noise.environmental=0.005", "noise.measurement=0.01")
"""The held-out test: star with noise, which the policy never trained on (star itself has
none, so every seed of it is the same episode)."""


def episode(theta: np.ndarray, seed: int, duration: float, overrides=()
            ) -> tuple[float, int, int]:
    """The return, the periods held and the scenario's periods of one episode of star at
    ``seed`` with ``overrides``."""
    env = gym.make("lcs_testbed/Team-v0", scenario="star",
                   overrides=[f"duration={duration}", *overrides])
    run = env.unwrapped.episode
    obs, _ = env.reset(seed=seed)
    total, held, done = 0.0, 0, False
    while not done:
        action = act(theta, obs, run.bounds.speed, run.top_speed)
        obs, reward, terminated, truncated, info = env.step(action)
        total, held = total + reward, held + int(info["straddle"])
        done = terminated or truncated
    periods = env.unwrapped.max_episode_steps
    env.close()
    return total, held, periods


def score(theta: np.ndarray, seeds, duration: float, overrides=()) -> Score:
    """The mean Score of ``theta`` over ``seeds``."""
    runs = np.array([episode(theta, seed, duration, overrides) for seed in seeds], dtype=float)
    return Score(float(runs[:, 0].mean()), float(runs[:, 1].mean()),
                 float((runs[:, 1] / runs[:, 2]).mean()))


@dataclass(frozen=True)
class Training:
    """The Scores of the policy CMA-ES started from (``before``) and of the best it found
    (``after``: star is noise-free, so one episode scores a policy exactly) on star and on the
    noisy held-out test, the best ``parameters`` and the ``episodes`` trained on."""

    before: Score
    after: Score
    held_out_before: Score
    held_out_after: Score
    parameters: np.ndarray
    episodes: int


def train(generations: int = 24, popsize: int = 8, duration: float = 120.0, seed: int = 0,
          sigma: float = 0.5, test_seeds=(100, 101, 102)) -> Training:
    """CMA-ES on star from the all-zero policy (module docstring)."""
    start = np.zeros(PARAMETERS)
    options = {"popsize": popsize, "seed": seed + 1, "maxiter": generations, "verbose": -9}
    strategy = cma.CMAEvolutionStrategy(start, sigma, options)
    episodes = 0
    while not strategy.stop():
        candidates = strategy.ask()
        strategy.tell(candidates, [-score(np.asarray(c), (0,), duration).episode_return
                                   for c in candidates])
        episodes += len(candidates)
    final = np.asarray(strategy.result.xbest)
    return Training(score(start, (0,), duration), score(final, (0,), duration),
                    score(start, test_seeds, duration, NOISY),
                    score(final, test_seeds, duration, NOISY), final, episodes)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--generations", type=int, default=24, help="CMA-ES generations")
    parser.add_argument("--popsize", type=int, default=8, help="candidates per generation")
    parser.add_argument("--duration", type=float, default=120.0,
                        help="episode length (s); star's own is 120")
    parser.add_argument("--seed", type=int, default=0, help="CMA-ES's seed")
    args = parser.parse_args(argv)
    result = train(args.generations, args.popsize, args.duration, args.seed)
    print(f"CMA-ES on star: {args.generations} generations of {args.popsize}, "
          f"{result.episodes} episodes of {args.duration:g} s")
    for label, before, after in (
            ("star", result.before, result.after),
            (f"held out: {', '.join(NOISY)}, seeds 100-102", result.held_out_before,
             result.held_out_after)):
        print(f"{label}:")
        for name, s in (("before (drifting)", before), ("after", after)):
            print(f"  {name:18s} return {s.episode_return:8.1f}, straddle held "
                  f"{s.periods_held:6.1f} periods ({100 * s.held_share:.1f}% of the episode)")
        print(f"  improvement: return {after.episode_return - before.episode_return:+.1f}")
    print(f"best W: {np.array2string(result.parameters.reshape(2, 2), precision=3)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
