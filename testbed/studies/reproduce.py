"""``testbed reproduce``: every figure of the paper the testbed can make, and a report.

Figs. 1a/1b (sine, star), Fig. 4 (phase portrait of the steady gyre), Fig. 5
(the noisy periodic gyre over FTLE panels), plus the other shipped kinematic
scenarios, and ``report.md`` with two metrics rows per scenario: the paper read two ways
(``READINGS``, docs/paper-readings.md "Readings that change the reproduction"), each row stating
its segment J_t, its switching reading and the straddlers' mode in the first period.

The figures are single-seed illustrations: seed 0 as shipped. The table's rows are over seeds
(``TABLE_SEEDS``), each seed's start moved by a draw far below anything physical
(``START_JITTER``), so that a case whose numbers round-off can move (one that has left its
boundary) is reported as a mean with its interval, which any machine reproduces, instead of one
machine's run (docs/paper-readings.md "The reproduction over seeds").

``report.md`` ends with the held-out table (``heldout_section``): the comparison of
``HELDOUT_TRACKERS`` on the held-out split over ``HELDOUT_SEEDS`` seeds, each mean with its
interval over the seeds (docs/trackers.md "The held-out protocol").
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robots.trackers import resolve
from testbed.figures.plots import plot_gyre_panels, plot_paper_trajectories, plot_phase_portrait
from testbed.figures.style import flow_settings_units
from testbed.groundtruth.ftle import Grid, ftle_series
from testbed.groundtruth.truth import TruthRecord
from testbed.run.batch import batched_runs
from testbed.run.recorder import atomic_directory
from testbed.run.rundir import summarize, write_run
from testbed.run.world import build_flow
from testbed.scoring.verdict import outcome
from testbed.settings.scenario import load_scenario, override_list
from testbed.studies.compare import GOAL_ERROR, Row, compare, find_suite, means_grid
from testbed.studies.intervals import CONFIDENCE, counted, mean_cell

__all__ = ["reproduce", "PAPER_SCENARIOS", "FIG5_TIMES", "Reading", "READINGS", "ReadingRuns",
           "TABLE_SEEDS", "START_JITTER", "start_jitter", "run_readings", "report",
           "HELDOUT_TRACKERS", "HELDOUT_SEEDS", "heldout_section"]

PAPER_SCENARIOS = ("sine", "star", "star-strong", "saddle", "saddle-unstable",
                   "double-gyre-static", "double-gyre")


@dataclass(frozen=True)
class Reading:
    """One reading of the paper's strategy: how J_t is laid (the paper tracker's
    ``segment_path``) and the straddlers' switching (P2), with the name its row carries."""

    name: str
    segment_path: str
    switching: str

    @property
    def overrides(self) -> tuple[str, ...]:
        return (f'strategy.segment_path="{self.segment_path}"',
                f'strategy.switching="{self.switching}"')

    @property
    def slug(self) -> str:
        return self.name.replace(" ", "-")


READINGS = (
    Reading("through C", "through_tracker", "hysteresis"),
    Reading("literal chord", "straddlers", "memoryless"),
)
"""The testbed's default reading (J_t from L through C to R, the text's switching automaton;
its runs are the figures') and the literal one (the straight chord x_L = q_1 < ... < q_M = x_R
and the switching equation as printed)."""

TABLE_SEEDS = 10
"""Seeds of each row of the table (seeds 0 ... TABLE_SEEDS - 1)."""

START_JITTER = 1e-9
"""Standard deviation of the normal draw that moves each start point of a table run, in the
scenario's length unit (a nanometre in the arena's metres): far below any physical effect, and of
the size of what another machine's rounding does to a run."""

_JITTER_STREAM = 2012
"""Names the start's draw apart from every stream a run's seed feeds (docs/design.md "Seeds")."""

FIG5_TIMES = (0.8, 1.4, 1.8, 2.6, 3.0, 3.2, 3.6, 4.0)
FIG5_FTLE_T = 10.0
"""Forward FTLE integration time for the Fig. 5 panels, in paper time units (two
periods of the gyre's oscillation, about three turnovers)."""


def _phase_portrait(path: Path) -> None:
    """Fig. 4: streamlines of the steady wind-driven gyre (A = 10, mu = 0.005, s = 50)."""
    scn = load_scenario("double-gyre-static")
    plot_phase_portrait(path, build_flow(scn),
                        "Fig. 4: steady wind-driven double gyre\n(A = 10, mu = 0.005, eps = 0, "
                        "s = 50)", flow_settings_units(scn.flow))


def _fig1(path: Path, run_dir: Path, letter: str) -> None:
    """A panel of Fig. 1 from the run directory of its scenario (seed 0, the first reading)."""
    with np.load(run_dir / "run.npz") as npz:
        series = {key: npz[key] for key in ("t", "true_xy", "estimate_xy")}
    units = flow_settings_units(load_scenario(str(run_dir / "scenario.toml")).flow)
    plot_paper_trajectories(path, series, TruthRecord.load(run_dir / "truth.npz"), letter, units)


def _fig5(path: Path, run_dir: Path, roles: list[str]) -> None:
    scn = load_scenario("double-gyre")
    flow = build_flow(scn)
    grid = Grid(flow.domain, 201, 101)
    series = dict(np.load(run_dir / "run.npz"))
    fields = [(t, grid.x, grid.y, field) for t, field
              in zip(FIG5_TIMES, ftle_series(flow, grid, FIG5_TIMES, FIG5_FTLE_T), strict=True)]
    plot_gyre_panels(path, series, fields,
                     "Fig. 5: team tracking the LCS of the noisy periodic double gyre", roles,
                     flow_settings_units(scn.flow), FIG5_FTLE_T)


def first_mode(run: Path, roles: list[str]) -> str:
    """The straddlers' mode in a run's first period: "active", "passive" or each one's."""
    with np.load(run / "run.npz") as data:
        first = data["mode"][0]
    modes = {role: "active" if first[i] == 1 else "passive"
             for i, role in enumerate(roles) if not role.startswith("C")}
    if len(set(modes.values())) == 1:
        return next(iter(modes.values()))
    return ", ".join(f"{role} {mode}" for role, mode in modes.items())


def start_jitter(points: Sequence[Sequence[float]], seed: int) -> str:
    """The ``start.points`` override of a table run at ``seed``: every point moved by a normal
    draw of sigma ``START_JITTER`` from its own stream of the seed."""
    rng = np.random.default_rng([_JITTER_STREAM, seed])
    moved = np.asarray(points, dtype=float) + START_JITTER * rng.standard_normal((len(points), 2))
    return f"start.points={json.dumps(moved.tolist())}"


@dataclass(frozen=True)
class ReadingRuns:
    """One scenario in one reading: its illustration (seed 0 as shipped, ``first_mode`` the
    straddlers' mode in its first period) and its table runs, one summary per seed."""

    name: str
    reading: Reading
    illustration: dict
    first_mode: str
    seeds: tuple[dict, ...]


def run_readings(out: Path, scenarios=PAPER_SCENARIOS, overrides: str | Sequence[str] = (),
                 progress: bool = False, seeds: Sequence[int] = range(TABLE_SEEDS)
                 ) -> list[ReadingRuns]:
    """Run every scenario in every reading (READINGS) into ``out``, together on the batch
    engine (``testbed.run.batch``): the illustration, seed 0 as shipped, as ``out/NAME`` for
    the first reading (with its figure) and ``out/NAME-READING`` for the others; each seed of
    the table, its start moved (``start_jitter``), as ``out/seeds/NAME[-READING]-seedK``."""
    overrides = override_list(overrides)
    plans = []  # (scenario index, reading index, seed or None for the illustration, directory)
    scns = []
    for i, name in enumerate(scenarios):
        points = load_scenario(name, overrides).start.points
        for k, reading in enumerate(READINGS):
            label = name if k == 0 else f"{name}-{reading.slug}"
            shared = [*overrides, *reading.overrides]
            plans.append((i, k, None, out / label))
            scns.append(load_scenario(name, shared))
            for seed in seeds:
                plans.append((i, k, seed, out / "seeds" / f"{label}-seed{seed}"))
                scns.append(load_scenario(name, [*shared, start_jitter(points, seed)], seed))
    summaries: list[dict | None] = [None] * len(plans)
    for chunk, worlds, records in batched_runs(scns, progress):
        for j, world, record in zip(chunk, worlds, records, strict=True):
            _, k, seed, run = plans[j]
            summaries[j] = summarize(world, record)
            with atomic_directory(run) as tmp:  # the first reading's illustration draws
                write_run(tmp, world, record, summaries[j], figures=k == 0 and seed is None)
    rows = []
    for (i, k, seed, run), summary in zip(plans, summaries, strict=True):
        if seed is None:
            rows.append(ReadingRuns(scenarios[i], READINGS[k], summary,
                                    first_mode(run, summary["team"]["roles"]), ()))
        else:
            last = rows[-1]
            rows[-1] = ReadingRuns(last.name, last.reading, last.illustration, last.first_mode,
                                   (*last.seeds, summary))
    return rows


_VERDICT_WORDS = {"held": "holds"}


def _row(runs: ReadingRuns) -> str:
    seeds = runs.seeds
    metric = [s["metrics"] for s in seeds]
    verdicts = [_VERDICT_WORDS.get(w, w) for w in
                (outcome(s["verdict"]["held"], s["status"]) for s in seeds)]
    losses = [m["first_straddle_loss_t"] for m in metric if m["first_straddle_loss_t"] is not None]
    loss = "never" if not losses else mean_cell(losses, ".2f")
    if losses and len(losses) < len(seeds):
        loss += f" ({len(losses)} of {len(seeds)})"
    numbers = [mean_cell([m["straddle_fraction"] for m in metric], ".1f", 100, "%"),
               loss,
               mean_cell([m["c_error_mean"] for m in metric], ".4g"),
               mean_cell([m["c_error_mean_dmin"] for m in metric], ".3f"),
               mean_cell([m["c_error_p95"] for m in metric], ".4g"),
               mean_cell([m["arc_speed"] for m in metric], ".3g")]
    reading = runs.reading
    return (f"| {runs.name} | {reading.name} | {counted(verdicts)} | {reading.segment_path} "
            f"| {reading.switching} | {runs.first_mode} "
            f"| {counted([s['status'] for s in seeds])} | " + " | ".join(numbers) + " |")


def report(rows: Sequence[ReadingRuns]) -> str:
    """``report.md``: one row per scenario and reading, the readings of a scenario together,
    each a mean over the table's seeds with its interval."""
    n = len(rows[0].seeds)
    lines = [
        "# Reproduction of Hsieh et al. (ICRA 2012) on the kinematic model",
        "",
        "The paper's strategy (`strategy.name = \"paper\"`, docs/paper-readings.md P1-P7), "
        "read two ways (docs/paper-readings.md \"Readings that change the "
        "reproduction\"): J_t from L through C to R or the straight chord from L to R "
        "(`strategy.segment_path`), with the switching automaton of the text or the equation "
        "as printed (`strategy.switching`); first mode: the straddlers' mode in the first "
        "period (they initialize passive at d_min, outside the open band).",
        f"Each row is over seeds 0-{n - 1}, every start moved by a normal draw of sigma "
        f"{START_JITTER:g} (the scenario's length unit): the verdicts and statuses of the "
        "seeds, and each number as the mean with the half-width of its 95% t-interval where "
        "that shows at the printed digits (first loss t: over the seeds that lost).",
        "Errors are C's distance to the true boundary; d_min is the straddlers' distance. "
        "Lengths in m and times in s, the double gyres' in the paper's own units.",
        "",
        "| scenario | reading | verdict | J_t | switching | first mode | status | straddle "
        "| first loss t (s) | C error mean (m) | C error mean (d_min) | C error p95 (m) "
        "| arc speed (m/s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        *(_row(runs) for runs in rows),
        "",
        "Figures: `fig1a-sine.png`, `fig1b-star.png`, `fig4-phase-portrait.png`, "
        "`fig5-double-gyre.png`, single-seed illustrations: seed 0 as shipped, in the first "
        "reading; every run's directory is beside them (the table's under `seeds/`).",
        "",
    ]
    return "\n".join(lines)


HELDOUT_TRACKERS = ("recommended", "paper", "hybrid", "psi-kalman")
"""The trackers of the held-out table (README "On held-out cases")."""

HELDOUT_SEEDS = 5
"""Seeds of the held-out table (docs/trackers.md "Scores": at least 5)."""


def heldout_section(rows: Sequence[Row], seeds: Sequence[int]) -> str:
    """``report.md``'s held-out section: the means over ``seeds`` of every tracker of the
    held-out comparison ``rows``, each with its interval, and the cases held and accurate."""
    lines = [
        "## On held-out cases",
        "",
        f"`testbed compare --suite heldout --strategies {','.join(HELDOUT_TRACKERS)} --seeds "
        f"{min(seeds)}:{max(seeds) + 1}` (`recommended` is `{resolve('recommended')}`), in "
        "`heldout/`: the means over the seeds, straddle / C error in d_min, each with the "
        f"half-width of its {100 * CONFIDENCE:.0f}% t-interval where it shows at the printed "
        "digits; a run that ended early counts the time it did not run as not held, unless "
        "it followed its structure out of the domain (status reached_edge: scored over the "
        "time the structure was in the domain); the last row counts the cases held (every "
        "seed kept the straddle its whole duration, or until its structure left) and "
        f"accurate (also a mean C error of at most {GOAL_ERROR} d_min).",
        "",
        *means_grid(rows),
        "",
    ]
    return "\n".join(lines)


def reproduce(out: Path, progress: bool = True, force: bool = False,
              seeds: Sequence[int] = range(TABLE_SEEDS),
              heldout_seeds: Sequence[int] = range(HELDOUT_SEEDS)) -> Path:
    """Run the paper scenarios in both readings over ``seeds`` and the held-out comparison
    over ``heldout_seeds`` (none: no held-out section), and write the figures and
    ``report.md`` into ``out``."""
    with atomic_directory(out, force=force) as tmp:
        table = run_readings(tmp, progress=progress, seeds=seeds)
        rows = [(runs.name, runs.illustration) for runs in table
                if runs.reading is READINGS[0]]
        _fig1(tmp / "fig1a-sine.png", tmp / "sine", "a")
        _fig1(tmp / "fig1b-star.png", tmp / "star", "b")
        _phase_portrait(tmp / "fig4-phase-portrait.png")
        _fig5(tmp / "fig5-double-gyre.png", tmp / "double-gyre",
              dict(rows)["double-gyre"]["team"]["roles"])
        text = report(table)
        if heldout_seeds:
            held, _ = compare(HELDOUT_TRACKERS, find_suite("heldout"), heldout_seeds,
                              tmp / "heldout", figures=False)
            text += "\n" + heldout_section(held, heldout_seeds)
        (tmp / "report.md").write_text(text)
    return out
