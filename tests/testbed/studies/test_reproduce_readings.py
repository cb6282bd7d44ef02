"""``testbed reproduce`` reads the paper two ways, and the gyre's team starts where it is asked
to (docs/paper-readings.md "Readings that change the reproduction", "The gyre start")."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from testbed.run.world import build_world
from testbed.scoring.verdict import outcome
from testbed.settings.scenario import load_scenario
from testbed.studies.compare import Row
from testbed.studies.intervals import mean_cell
from testbed.studies.reproduce import (
    HELDOUT_TRACKERS,
    READINGS,
    START_JITTER,
    heldout_section,
    report,
    run_readings,
    start_jitter,
)


@pytest.mark.parametrize("name", ["double-gyre-static", "double-gyre"])
def test_the_gyre_start_puts_c_on_the_manifold_at_the_requested_height(name):
    scn = load_scenario(name, ["duration=0.1"])  # the truth at t = 0 is all the start needs
    (x0, y0), = scn.start.points
    with build_world(scn) as world:
        left, c, right = world.initial_poses[:, :2]
        truth = world.truth
        assert c[1] == pytest.approx(y0, abs=1e-9) and y0 == 40.0
        assert truth.distance(np.zeros(1), c[None])[0] < 1e-6
        d_min = scn.strategy.team.d_min
        assert np.linalg.norm(left - c) == pytest.approx(d_min, rel=1e-12)
        np.testing.assert_allclose(left + right, 2 * c, atol=1e-12)
        # along the manifold's normal there: L - C is perpendicular to the segment C is on
        line = truth.polylines(0.0)[0]
        d = line[:, 1] - y0
        k = next(k for k in range(len(line) - 1) if d[k] * d[k + 1] <= 0
                 and min(line[k, 0], line[k + 1, 0]) - 1e-9 <= c[0]
                 <= max(line[k, 0], line[k + 1, 0]) + 1e-9)
        tangent = line[k + 1] - line[k]
        assert abs((left - c) @ tangent) < 1e-9 * d_min * np.linalg.norm(tangent)
        sides = [truth.side(np.zeros(1), p[None])[0] for p in (left, right)]
        assert sides[0] == -sides[1] != 0
        assert abs(c[0] - x0) < 10  # the crossing nearest the requested point


def test_reproduce_runs_both_readings_and_states_them(tmp_path):
    rows = run_readings(tmp_path, ("sine",), ("duration=8.0",), seeds=range(2))
    assert [(runs.name, runs.reading) for runs in rows] == [("sine", r) for r in READINGS]
    literal = tomllib.loads((tmp_path / "sine-literal-chord" / "scenario.toml").read_text())
    assert literal["strategy"]["segment_path"] == "straddlers"
    assert literal["strategy"]["switching"] == "memoryless"
    default = tomllib.loads((tmp_path / "sine" / "scenario.toml").read_text())
    assert (default["strategy"]["segment_path"], default["strategy"]["switching"]) == \
        ("through_tracker", "hysteresis")
    with np.load(tmp_path / "sine" / "run.npz") as a, \
            np.load(tmp_path / "sine-literal-chord" / "run.npz") as b:
        assert not np.array_equal(a["true_xy"], b["true_xy"]), "the readings steer differently"
        # both start passive at exactly d_min, outside the open band: active in period one
        assert (a["mode"][0, [0, 2]] == 1).all() and (b["mode"][0, [0, 2]] == 1).all()
    assert [runs.first_mode for runs in rows] == ["active", "active"]
    text = report(rows)
    assert "| scenario | reading | verdict | J_t | switching |" in text, "the verdict leads"
    assert "| sine | through C | holds | through_tracker | hysteresis | active |" in text
    chord = {outcome(s["verdict"]["held"], s["status"]) for s in rows[1].seeds}
    assert len(chord) == 1, "a clean sine does not depend on a nanometre"
    word = {"held": "holds"}.get(*chord, *chord)
    assert f"| sine | literal chord | {word} | straddlers |" in text
    assert "seeds 0-1" in text


def test_the_table_runs_start_a_jitter_away_and_the_illustration_as_shipped(tmp_path):
    rows = run_readings(tmp_path, ("star",), ("duration=2.0",), seeds=range(3))
    shipped = tomllib.loads((tmp_path / "star" / "scenario.toml").read_text())
    assert shipped["start"]["points"] == [[4.05, 2.7]] and shipped["seed"] == 0
    moved = []
    for seed in range(3):
        run = tomllib.loads((tmp_path / "seeds" / f"star-seed{seed}" / "scenario.toml")
                            .read_text())
        assert run["seed"] == seed
        moved.append(np.array(run["start"]["points"][0]) - [4.05, 2.7])
    assert all(0 < np.abs(m).max() < 10 * START_JITTER for m in moved)
    assert len({tuple(m) for m in moved}) == 3, "each seed its own draw"
    assert start_jitter([[4.05, 2.7]], 1) == start_jitter([[4.05, 2.7]], 1)
    assert len(rows[0].seeds) == 3


@pytest.mark.parametrize(("values", "spec", "cell"), [
    ([0.5, 0.5, 0.5], ".3f", "0.500"),
    ([0.0249, 0.0415, 0.0415, 0.0249, 0.0415], ".3g", "0.0349 ± 0.011"),
    ([1.0, 1.0], ".1f", "1.0"),
    ([0.319160, 0.319161], ".4g", "0.3192"),
    ([0.31916, 0.31917], ".4g", "0.3192 ± 6.4e-05"),
])
def test_a_mean_shows_its_interval_where_it_shows_at_the_printed_digits(values, spec, cell):
    assert mean_cell(values, spec) == cell


def test_the_report_shows_the_held_out_table_with_its_intervals_over_the_seeds():
    rows = [Row("psi-odometry", "star1", 5, 0, straddle_mean=1.0, straddle_min=1.0,
                error_mean_dmin=0.05, straddle_ci=0.0, error_dmin_ci=0.021),
            Row("psi-odometry", "saddle0", 5, 0, straddle_mean=0.6, straddle_min=0.4,
                error_mean_dmin=1.2, straddle_ci=0.089, error_dmin_ci=0.66)]
    text = heldout_section(rows, range(5))
    assert f"--strategies {','.join(HELDOUT_TRACKERS)} --seeds 0:5" in text
    assert "| star1 | 100.0% / 0.05 ± 0.021 |" in text
    assert "| saddle0 | 60.0% ± 8.9% / 1.2 ± 0.66 |" in text
    assert "| **cases** | 1 hold, 1 accurate of 2 |" in text
