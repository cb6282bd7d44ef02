"""The held-out protocol's generated cases (testbed.studies.case_generator, docs/trackers.md "The
comparison protocol"): deterministic, inside the arena, committed as generated, disjoint splits
that set no strategy parameter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from testbed.run.start import straddle_problem
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario, resolved_table
from testbed.studies.case_generator import (
    SPLITS,
    STRATEGY_KEYS_ALLOWED,
    SUITE_DIR,
    cellular_grid,
    generate,
    load_suite,
    star_fits,
    start_problem,
    suite_text,
)
from testbed.studies.compare import SUITE_NAMES, SUITES, compare_spec, find_suite, not_applicable
from testbed.studies.intervals import half_width


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LCS_TESTBED_CACHE", str(tmp_path / "cache"))


def _content(case) -> str:
    """The resolved scenario of a case, without its name: what the case runs."""
    table = resolved_table(load_scenario(case.scenario, list(case.overrides)), {})
    for key in ("name", "description", "provenance", "dropped"):
        table.pop(key, None)
    return repr(sorted(table.items()))


def test_the_generator_is_deterministic_and_the_splits_differ():
    assert generate(1) == generate(1)
    assert generate(0)[0] != generate(1)[0]
    assert SPLITS == {"tuning": 0, "heldout": 1}


@pytest.mark.parametrize("split", list(SPLITS))
def test_the_committed_split_is_what_the_generator_gives(split):
    assert (SUITE_DIR / f"{split}.toml").read_text() == suite_text(split)


def test_the_splits_share_no_case_with_each_other_or_the_default_suite():
    contents = {name: {_content(c) for c in find_suite(name).cases}
                for name in ("tuning", "heldout", "default")}
    assert len(contents["tuning"]) == len(load_suite("tuning").cases)
    assert len(contents["heldout"]) == len(load_suite("heldout").cases)
    assert not contents["tuning"] & contents["heldout"]
    assert not contents["heldout"] & contents["default"]
    assert not contents["tuning"] & contents["default"]


@pytest.mark.parametrize("split", list(SPLITS))
def test_no_case_sets_a_strategy_parameter(split):
    for case in load_suite(split).cases:
        keys = {o.split("=", 1)[0] for o in case.overrides}
        assert {k for k in keys if k.startswith("strategy.")} <= set(STRATEGY_KEYS_ALLOWED)


@pytest.mark.parametrize("split", list(SPLITS))
def test_every_star_formation_fits_in_the_arena_and_every_case_validates(split):
    suite = load_suite(split)
    reach = 0.6 + 0.08
    stars = 0
    for case in suite.cases:
        scn = load_scenario(case.scenario, list(case.overrides))
        if scn.flow.slug == "star":
            stars += 1
            p = scn.flow.params
            assert 3 <= p.lobes <= 8 and 0 <= p.amplitude <= 0.2 and 0.9 <= p.radius <= 1.8
            assert star_fits(p.radius, p.amplitude, p.lobes, reach)
            assert scn.strategy.team.d_max + 0.08 <= reach + 1e-12
        if scn.flow.slug in ("star", "sine"):
            assert 0.005 <= scn.flow.params.a <= 0.1
            assert max(scn.noise.measurement, scn.noise.environmental) <= 0.01
    assert stars == 5
    spec = compare_spec(["paper"], suite, [0])  # every point validated
    assert len(spec.points) == len(suite.cases) == 15
    # the arena's cases run there (no environmental noise, on the floor)
    arena = [c for c in suite.cases if c.scenario.startswith("arena-")]
    assert len(arena) == 2
    assert all(c.label not in not_applicable(suite, "pybullet") for c in arena)


def test_a_star_too_big_for_the_arena_is_refused():
    assert not star_fits(1.8, 0.2, 5, 0.68)
    assert star_fits(1.5, 0.1, 5, 0.68)  # the shipped star


def test_the_cellular_grid_has_its_separatrix_where_stated():
    speed, width = 0.1, 2.0
    g = cellular_grid(speed, width)
    i = int(np.argmin(abs(g["x"] - width)))
    assert g["x"][i] == pytest.approx(width, abs=1e-12)
    np.testing.assert_allclose(g["u"][0, :, i], 0.0, atol=1e-15)  # no flow across x = width
    np.testing.assert_allclose(g["v"][0, :, i], -speed * np.sin(np.pi * g["y"] / 5.4), atol=1e-15)
    dx, dy = g["x"][1] - g["x"][0], g["y"][1] - g["y"][0]
    div = np.gradient(g["u"][0], dx, axis=1) + np.gradient(g["v"][0], dy, axis=0)
    assert abs(div[1:-1, 1:-1]).max() < 1e-3 * speed  # conservative (second-order differences)


def test_the_confidence_interval_is_the_student_t_one():
    assert half_width([1.0, 2.0, 3.0]) == pytest.approx(4.302652729911275 / math.sqrt(3))
    assert math.isnan(half_width([1.0]))
    assert "tuning" not in SUITES and find_suite("heldout").name == "heldout"


def test_every_gyre_case_starts_on_its_manifold_at_its_height():
    for split in SPLITS:
        for case in load_suite(split).cases:
            if case.scenario != "double-gyre":
                continue
            scn = load_scenario(case.scenario, [*case.overrides, "duration=0.1"])
            with build_world(scn) as world:
                c = world.initial_poses[1, :2]
                assert c[1] == pytest.approx(scn.start.points[0][1], abs=1e-9)
                assert world.truth.distance(np.zeros(1), c[None])[0] < 1e-6


@pytest.mark.parametrize("name", list(SUITE_NAMES))
def test_every_case_of_every_suite_starts_as_a_straddle(name):
    for case in find_suite(name).cases:
        scn = load_scenario(case.scenario, [*case.overrides, "duration=0.1"])
        with build_world(scn) as world:
            xy = world.initial_poses[:, :2]
            assert straddle_problem(world.truth, xy, world.triples,
                                    scn.strategy.team.d_max) is None, case.label


def test_a_chain_whose_shared_straddler_is_across_the_wrong_normal_is_not_a_straddle():
    # heldout star0 at its old spacing (1.0 m): the five sharp lobes turn the normal between
    # the trackers, and a shared straddler ends beyond d_max or across its tracker's normal
    old = [o for o in load_suite("heldout").cases[0].overrides if "spacing" not in o]
    assert "beyond d_max" in start_problem("star", [*old, "start.spacing=1.0"])
    assert start_problem("star", [*old, "start.spacing=0.729"]) is None
