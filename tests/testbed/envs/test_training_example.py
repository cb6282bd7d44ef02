"""examples/train_star_cma.py (docs/envs.md "A training example"): its linear policy drives the
team as its docstring says, and the script runs end to end on a tiny budget and prints its
before-and-after lines. The full training is a documented script, not a test (minutes)."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]


def _example():
    spec = importlib.util.spec_from_file_location("train_star_cma",
                                                  ROOT / "examples" / "train_star_cma.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


def test_the_linear_policy_asks_for_the_velocity_its_weights_give():
    example = _example()
    obs = {"flow": np.array([[0.1, 0.0], [0.0, -0.2], [0.03, 0.04]])}
    hold = np.array([-50.0, 0.0, 0.0, -50.0])  # against the flow, each component saturated
    action = example.act(hold, obs, speed_bound=1.0, top_speed=0.3)
    third = -0.3 * np.tanh(50 * obs["flow"][2])  # (-0.2715, -0.2892): 0.397 long, capped
    np.testing.assert_allclose(action, [[0.3 * np.tanh(5.0), np.pi],
                                        [0.3 * np.tanh(10.0), np.pi / 2],
                                        [0.3, np.arctan2(third[1], third[0])]])
    np.testing.assert_array_equal(example.act(np.zeros(4), obs, 1.0, 0.3)[:, 0], 0.0)


def test_holding_station_against_the_flow_beats_drifting_on_star():
    example = _example()
    drift = example.score(np.zeros(example.PARAMETERS), (0,), 60.0)
    hold = example.score(np.array([-2.4, 0.0, 0.0, -2.4]), (0,), 60.0)
    # drifting loses the straddle at t = 58 s; held against the current it holds to the end
    assert drift.periods_held == 580 and hold.periods_held == 600
    assert hold.episode_return > drift.episode_return


def test_the_script_trains_on_a_tiny_budget_and_prints_before_and_after(capsys):
    example = _example()
    assert example.main(["--generations", "1", "--popsize", "3", "--duration", "10"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("CMA-ES on star: 1 generations of 3, 3 episodes of 10 s")
    returns = [float(x) for x in re.findall(r"return\s+(-?[\d.]+),", out)]
    assert len(returns) == 4 and returns[0] == 100.0  # drifting holds all 100 periods of 10 s
    gains = [float(x) for x in re.findall(r"improvement: return ([+-][\d.]+)", out)]
    assert gains == [round(returns[1] - returns[0], 1), round(returns[3] - returns[2], 1)]
