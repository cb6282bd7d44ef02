"""The learning environment's cost per control period on `star` (docs/envs.md), against the
run's own loop: one 120 s episode of ``lcs_testbed/Team-v0`` driven by the paper's strategy
(``examples/paper_through_env.py``) and one ``run_world`` of the same scenario, both on the one
stepper; the difference is the env's observations, clipping and rewards (the truth's distance
and side each period). Medians of 3 after a warm-up.

Then the vector env (``gym.make_vec``, ``testbed.envs.vector``): ``VECTOR`` sub-envs of `star`
stepped ``VECTOR_STEPS`` periods with random actions, the batch as arrays on its compiled world
side, against Gymnasium's ``SyncVectorEnv`` of as many team envs (the stepper), CPU time per
sub-env period (best of 3); and where a vector step's time goes, by cProfile (``profile``).

Then a reset's CPU per sub-env (``RESETS`` resets at new seeds, best of 3): the team env's, on
its seed-free world (``testbed.run.world.SeedFreeWorld``), against a world built whole at each
seed as resets did before (``build_world`` alone), and the vector env's; and what an episode of
``EPISODE`` periods costs a sub-env of the vector env, its steps plus its reset.

    .venv/bin/python benchmarks/envs_step.py
"""

from __future__ import annotations

import cProfile
import importlib.util
import os
import pstats
import statistics
import time
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np

from testbed.envs import rows
from testbed.envs.team import TeamEnv
from testbed.envs.vector import TeamVectorEnv
from testbed.run.runner import control_periods, run_world
from testbed.run.world import build_world, seed_free_world
from testbed.settings.scenario import load_scenario

VECTOR, VECTOR_STEPS = 32, 100
RESETS, EPISODE = 20, 200
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper_through_env.py"


def _example():
    spec = importlib.util.spec_from_file_location("paper_through_env", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run() -> float:
    with build_world(load_scenario("star", seed=0)) as world:
        return run_world(world).wall_seconds


def _env(example) -> float:
    started = time.perf_counter()
    example.paper_through_env("star", 0)
    return time.perf_counter() - started


def _vector(env) -> float:
    """CPU seconds per sub-env period of ``VECTOR_STEPS`` random steps of ``env``."""
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(VECTOR_STEPS)]
    started = time.process_time()
    for action in actions:
        env.step(action)
    return (time.process_time() - started) / (VECTOR_STEPS * env.num_envs)


def _resets(reset, count: int = RESETS) -> float:
    """CPU seconds per call of ``reset(seed)`` over ``count`` new seeds."""
    started = time.process_time()
    for seed in range(1, count + 1):
        reset(seed)
    return (time.process_time() - started) / count


def _world(scn, shared=None):
    """``build_world`` of ``scn`` at a seed, on ``shared`` or built whole (as resets did before
    the seed-free world)."""
    def build(seed: int) -> None:
        with build_world(replace(scn, seed=seed), shared):
            pass
    return build


def resets(vector: TeamVectorEnv, count: int = RESETS) -> dict[str, float]:
    """CPU seconds per sub-env of a reset over ``count`` seeds (best of 3): the team env's, a
    world built whole (as before), a world on the shared seed-free one and the ``vector``
    env's."""
    team = TeamEnv("star", end_on=())
    team.reset(seed=0)
    scn = load_scenario("star")
    timed = {"team env": lambda seed: team.reset(seed=seed),
             "world built whole": _world(scn),
             "world on the seed-free one": _world(scn, seed_free_world(scn)),
             "vector env": lambda seed: vector.reset(seed=seed * VECTOR)}
    best = {name: min(_resets(reset, count) for _ in range(3)) for name, reset in timed.items()}
    best["vector env"] /= vector.num_envs
    team.close()
    return best


def profile(env: TeamVectorEnv, steps: int) -> dict[str, float]:
    """The shares of ``steps`` random steps of the compiled ``env`` (after a reset) that its
    parts take, by cProfile's cumulative times (its overhead on the Python parts included)."""
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    profiler = cProfile.Profile()
    profiler.enable()
    for action in actions:
        env.step(action)
    profiler.disable()
    stats = pstats.Stats(profiler).stats
    truth = env.episodes[0].world.truth

    def spent(function) -> float:
        code = function.__code__
        key = (code.co_filename, code.co_firstlineno, code.co_name)
        return stats[key][3] if key in stats else 0.0

    total = spent(TeamVectorEnv.step)
    parts = {"the compiled advance": spent(env._advance.py_func),
             "observations (rows.observe)": spent(rows.observe),
             "scores (rows.score)": spent(rows.score),
             "  of which the truth's distances": spent(type(truth).distance),
             "  of which the truth's sides": spent(type(truth).side),
             "infos by columns": spent(TeamVectorEnv._add_rows)}
    return {name: seconds / total for name, seconds in parts.items()}


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared)")
    example = _example()
    _run(), _env(example)  # compile and import once
    periods = control_periods(load_scenario("star"))
    run = statistics.median(_run() for _ in range(3))
    env = statistics.median(_env(example) for _ in range(3))
    print(f"star, {periods} periods: run_world {run * 1e3:.0f} ms ({run / periods * 1e6:.0f} us "
          f"per period); through the env {env * 1e3:.0f} ms ({env / periods * 1e6:.0f} us per "
          f"period, world building included), {env / run:.1f}x the run")
    vector = TeamVectorEnv(VECTOR, "star", end_on=())
    sync = gym.vector.SyncVectorEnv([lambda: TeamEnv("star", end_on=())] * VECTOR)
    _vector(vector)  # compile
    compiled, stepper = (min(_vector(e) for _ in range(3)) for e in (vector, sync))
    print(f"vector env, {VECTOR} star sub-envs, random actions, CPU per sub-env period: "
          f"{compiled * 1e6:.0f} us as arrays ({np.reciprocal(compiled):.3g} periods/s), "
          f"{stepper * 1e6:.0f} us as SyncVectorEnv of team envs ({stepper / compiled:.1f}x)")
    reset = resets(vector)
    print("a reset's CPU per sub-env: " + ", ".join(f"{name} {seconds * 1e3:.2f} ms"
                                                   for name, seconds in reset.items())
          + f"; the whole world was {reset['world built whole'] / reset['team env']:.1f}x "
          f"the team env's reset now")
    episode = EPISODE * compiled + reset["vector env"]
    print(f"an episode of {EPISODE} periods per sub-env of the vector env: "
          f"{episode * 1e3:.2f} ms CPU, its reset {reset['vector env'] / episode:.0%} of it "
          f"(a whole world each reset: "
          f"{(EPISODE * compiled + reset['world built whole']) * 1e3:.2f} ms, "
          f"{reset['world built whole'] / (EPISODE * compiled + reset['world built whole']):.0%})")
    shares = profile(vector, VECTOR_STEPS)
    print("a vector step, by cProfile: " + ", ".join(f"{name.strip()} {share:.0%}"
                                                     for name, share in shares.items()))
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
