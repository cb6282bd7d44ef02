"""The paper's strategy driven through the Gymnasium environment (docs/envs.md, "The paper
through the environment").

The policy is the scenario's own onboard software (``robots.trackers.make_team``), fed only
what the environment observes; the environment steps the run's own control loop. With the
environment's early endings off (``end_on=()``) the episode is the run: its arrays equal those
of ``testbed run SCENARIO --seed SEED`` bit for bit (``tests/testbed/envs/test_envs.py``).

    python examples/paper_through_env.py --scenario star --seed 0 --out env.npz
    python examples/paper_through_env.py --compare runs/star-seed0-TIME/run.npz

Only teams whose radio is perfect are reproduced exactly; behind a radio the policy reads the
environment's ``heard_*`` views, in which a teammate not yet heard is zeros with the stamp
``bounds.not_heard`` (the run's channel holds NaN and -inf there).
"""

from __future__ import annotations

import argparse
import sys

import gymnasium as gym
import numpy as np

import testbed.envs  # noqa: F401 - registers lcs_testbed/Team-v0
from robots.team import TeamObservation
from robots.team.decentralized import DecentralizedTeam, StaleHandling
from robots.trackers import make_team

KEYS = ("t", "true_xy", "true_heading", "measured_xy", "measured_uv", "command", "mode",
        "saturated", "estimate_xy")
"""The ``run.npz`` arrays the loop below rebuilds from what the environment gives."""


def paper_through_env(scenario: str = "star", seed: int = 0, overrides=()) -> dict:
    """Run ``scenario`` at ``seed`` through ``lcs_testbed/Team-v0`` with its own strategy;
    the episode's arrays keyed as in ``run.npz``."""
    env = gym.make("lcs_testbed/Team-v0", scenario=scenario, overrides=list(overrides),
                   end_on=())
    episode = env.unwrapped.episode
    scn = episode.scenario
    settings = scn.strategy

    def team():
        return make_team(settings.name, settings.team, settings.tracker)

    teams = [team() if scn.radio.perfect else
             DecentralizedTeam(team, StaleHandling(scn.radio.coping, scn.radio.hold_after))
             for _ in episode.teams]
    obs, info = env.reset(seed=seed)
    pose = info["true_pose"]
    rows = {key: [] for key in KEYS}
    done = False
    while not done:
        t = float(obs["t"][0])
        action = np.zeros((episode.n, 2))
        mode, saturated = np.zeros(episode.n, dtype=np.int8), np.zeros(episode.n, dtype=bool)
        estimate = np.zeros((len(teams), 2))
        for k, (rows_of, strategy) in enumerate(zip(episode.teams, teams, strict=True)):
            if scn.radio.perfect:
                cmd = strategy.step(TeamObservation(t, obs["pose"][rows_of, :2],
                                                    obs["flow"][rows_of], obs["stamp"][rows_of]))
            else:  # the env's stamp of a sample not heard yet is the run's -inf
                stamp = obs["heard_stamp"][rows_of]
                stamp = np.where(stamp == episode.bounds.not_heard, -np.inf, stamp)
                cmd = strategy.step_views(t, obs["heard_position"][rows_of],
                                          obs["heard_flow"][rows_of], stamp)
            action[rows_of, 0], action[rows_of, 1] = cmd.speed, cmd.heading
            mode[rows_of], saturated[rows_of] = cmd.mode, cmd.saturated
            estimate[k] = strategy.estimate
        for key, value in (("t", t), ("true_xy", pose[:, :2]), ("true_heading", pose[:, 2]),
                           ("measured_xy", obs["pose"][:, :2]), ("measured_uv", obs["flow"]),
                           ("command", action), ("mode", mode), ("saturated", saturated),
                           ("estimate_xy", estimate)):
            rows[key].append(value)
        obs, _, terminated, truncated, info = env.step(action)
        pose, done = info["true_pose"], terminated or truncated
    env.close()
    return {key: np.array(value) for key, value in rows.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="star")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], dest="overrides",
                        help="KEY=VALUE, as testbed run --set")
    parser.add_argument("--out", help="write the arrays here (.npz)")
    parser.add_argument("--compare", help="a run.npz to compare the arrays with, bit for bit")
    args = parser.parse_args(argv)
    series = paper_through_env(args.scenario, args.seed, args.overrides)
    print(f"{args.scenario} seed {args.seed}: {len(series['t'])} periods through the env")
    if args.out:
        np.savez(args.out, **series)
    if args.compare:
        with np.load(args.compare) as run:
            differ = [key for key in KEYS if not np.array_equal(run[key], series[key])]
        print("identical to " + args.compare if not differ else f"differ: {', '.join(differ)}")
        return 1 if differ else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
