"""Teams stepped and trackers commanded together (docs/trackers.md "Batches"): every command of a
batch is bit for bit the command its team or tracker gives alone, for every built-in tracker,
and the trackers that can share array work are grouped by their batch key."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from robots.estimators.history import SampleHistory
from robots.team import TeamObservation, TeamSettings, step_teams
from robots.team.batching import in_groups
from robots.team.tracker import TripleSamples, TripleView, command_trackers
from robots.trackers import TRACKERS, make_team
from robots.trackers.paper import PaperSettings, PaperTracker

RNG_SEED = 20261218


def _swirl(xy):
    """A steady rotation about (2.4, 2.7) with a weak outward drift: a closed boundary-like
    flow on which every tracker has something to do."""
    dx, dy = xy[..., 0] - 2.4, xy[..., 1] - 2.7
    return np.stack([-0.1 * dy + 0.01 * dx, 0.1 * dx + 0.01 * dy], axis=-1)


def _start(n, radius, d_min=0.3):
    """A chain of ``n`` robots across the circle of ``radius``, d_min apart (Assumption 1)."""
    offsets = d_min * (np.arange(n) - n // 2)
    return np.stack([2.4 + radius + offsets, np.full(n, 2.7)], axis=-1)


def _same_command(a, b):
    for field in ("speed", "heading", "mode", "saturated"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def _drive(build, periods, lose_at=None, dt=0.1, stale=0.25):
    """Step the teams ``build()`` makes together (``step_teams``) and a second set of them each
    alone for ``periods``, moving each team's robots by its commands and the flow; every
    period's commands and estimates are compared. Samples are sometimes held back (a stale
    stamp), and at period ``lose_at`` the first team of five or more robots loses its robot 0."""
    rng = np.random.default_rng(RNG_SEED)
    teams, alone = build(), build()
    xy = [_start(team.size, 1.0 + 0.2 * k) for k, team in enumerate(teams)]
    stamps = [np.zeros(team.size) for team in teams]
    for k in range(periods):
        t = k * dt
        if k == lose_at:
            i = next(i for i, team in enumerate(teams) if team.size >= 5)
            assert teams[i].lose(0) and alone[i].lose(0)
        observations = []
        for x, stamp in zip(xy, stamps, strict=True):
            fresh = rng.random(len(x)) > stale
            stamp[fresh] = t
            observations.append(TeamObservation(t, x.copy(), _swirl(x), stamp.copy()))
        together = step_teams(teams, observations)
        for team, single, obs, command in zip(teams, alone, observations, together, strict=True):
            _same_command(command, single.step(obs))
            np.testing.assert_array_equal(team.estimate, single.estimate)
        for x, command in zip(xy, together, strict=True):
            x += dt * (command.velocity + _swirl(x))


@pytest.mark.parametrize("name", sorted(TRACKERS))
def test_chains_stepped_together_command_bit_for_bit_as_each_alone(name):
    spec = TRACKERS[name]
    _drive(lambda: [make_team(name, TeamSettings(robots=n, **spec.team_defaults))
                    for n in (3, 3, 5, 3)], periods=40, lose_at=25)


def test_paper_chains_of_other_look_aheads_gains_and_depths_step_together_as_alone():
    cases = [(1.0, 1, 0.1, "through_tracker", "cosine"), (0.5, 1, 0.3, "through_tracker", "cosine"),
             (1.0, 3, 0.1, "through_tracker", "cosine"), (1.0, 3, 0.2, "straddlers", "dot"),
             (1.0, 1, 0.0, "straddlers", "cosine")]
    _drive(lambda: [make_team("paper", TeamSettings(gain=gain, history=h),
                              PaperSettings(lookahead=b, segment_path=path, qb_rule=rule))
                    for gain, h, b, path, rule in cases], periods=30)


def _view(rng, still=False, depth=1):
    samples = SampleHistory(3, depth, 0.1)
    for k in range(depth):  # fill some slots, leave the others empty (infinitely far)
        x = rng.uniform(1.0, 4.0, (3, 2))
        samples.update(x, np.zeros((3, 2)) if still else _swirl(x), np.full(3, 0.1 * k))
    return TripleView(TripleSamples(samples, (0, 1, 2)), np.zeros(2))


def test_paper_trackers_share_a_batch_by_their_segment_rule_and_depth_and_answer_as_alone(
        monkeypatch):
    rng = np.random.default_rng(RNG_SEED)
    settings = [(PaperSettings(lookahead=0.1), TeamSettings()),
                (PaperSettings(lookahead=0.4), TeamSettings(gain=2.0)),
                (PaperSettings(segment_points=21), TeamSettings()),
                (PaperSettings(), TeamSettings(history=2)),
                (PaperSettings(), TeamSettings())]
    trackers = [PaperTracker(s, team) for s, team in settings]
    views = [_view(rng), _view(rng), _view(rng), _view(rng, depth=2), _view(rng, still=True)]
    alone = [copy.deepcopy(t).command(v) for t, v in zip(trackers, views, strict=True)]
    groups = []
    batch = PaperTracker.command_batch.__func__

    def spy(cls, group, group_views):
        groups.append([trackers.index(t) for t in group])
        return batch(cls, group, group_views)

    monkeypatch.setattr(PaperTracker, "command_batch", classmethod(spy))
    together = command_trackers(trackers, views)
    assert groups == [[0, 1, 4], [2], [3]]
    for a, b in zip(together, alone, strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)
    # a C that measures no flow holds its position (P6)
    np.testing.assert_array_equal(trackers[4].q_b, views[4].position[1])


def test_in_groups_answers_each_group_with_one_call_in_the_items_order():
    calls = []

    def answer(group):
        calls.append(group)
        return [10 * item for item in group]

    assert in_groups([3, 1, 4, 1, 5, 9, 2, 6], lambda item: item % 2, answer) == \
        [30, 10, 40, 10, 50, 90, 20, 60]
    assert calls == [[3, 1, 1, 5, 9], [4, 2, 6]]
    with pytest.raises(ValueError):  # a group must get one answer per item
        in_groups([1, 2], lambda item: 0, lambda group: group[:1])
