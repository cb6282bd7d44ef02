"""``testbed reproduce``: every figure of the paper the testbed can make, and a report.

Figs. 1a/1b (sine, star), Fig. 4 (phase portrait of the steady gyre), Fig. 5
(the noisy periodic gyre over FTLE panels), plus the other shipped kinematic
scenarios, and ``report.md`` with two metrics rows per scenario: the paper read two ways
(``READINGS``, docs/paper-readings.md "Readings that change the reproduction"), each row stating
its segment J_t, its switching reading and the straddlers' mode in the first period.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from testbed.figures.plots import plot_gyre_panels, plot_phase_portrait
from testbed.figures.style import scenario_units
from testbed.groundtruth.ftle import Grid, ftle_series
from testbed.run.batch import batched_runs
from testbed.run.recorder import atomic_directory
from testbed.run.rundir import summarize, write_run
from testbed.run.world import build_flow
from testbed.settings.scenario import load_scenario

__all__ = ["reproduce", "PAPER_SCENARIOS", "FIG5_TIMES", "Reading", "READINGS", "run_readings",
           "report"]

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


READINGS = (
    Reading("through C", "through_tracker", "hysteresis"),
    Reading("literal chord", "straddlers", "memoryless"),
)
"""The testbed's default reading (J_t from L through C to R, the text's switching automaton;
its runs are the figures') and the literal one (the straight chord x_L = q_1 < ... < q_M = x_R
and the switching equation as printed)."""

FIG5_TIMES = (0.8, 1.4, 1.8, 2.6, 3.0, 3.2, 3.6, 4.0)
FIG5_FTLE_T = 10.0
"""Forward FTLE integration time for the Fig. 5 panels, in paper time units (two
periods of the gyre's oscillation, about three turnovers)."""


def _phase_portrait(path: Path) -> None:
    """Fig. 4: streamlines of the steady wind-driven gyre (A = 10, mu = 0.005, s = 50)."""
    scn = load_scenario("double-gyre-static")
    plot_phase_portrait(path, build_flow(scn),
                        "Fig. 4: steady wind-driven double gyre\n(A = 10, mu = 0.005, eps = 0, "
                        "s = 50)", scenario_units(scn))


def _fig5(path: Path, run_dir: Path, roles: list[str]) -> None:
    scn = load_scenario("double-gyre")
    flow = build_flow(scn)
    grid = Grid(flow.domain, 201, 101)
    series = dict(np.load(run_dir / "run.npz"))
    fields = [(t, grid.x, grid.y, field) for t, field
              in zip(FIG5_TIMES, ftle_series(flow, grid, FIG5_TIMES, FIG5_FTLE_T), strict=True)]
    plot_gyre_panels(path, series, fields,
                     "Fig. 5: team tracking the LCS of the noisy periodic double gyre", roles,
                     scenario_units(scn))


def first_mode(run: Path, roles: list[str]) -> str:
    """The straddlers' mode in a run's first period: "active", "passive" or each one's."""
    with np.load(run / "run.npz") as data:
        first = data["mode"][0]
    modes = {role: "active" if first[i] == 1 else "passive"
             for i, role in enumerate(roles) if not role.startswith("C")}
    if len(set(modes.values())) == 1:
        return next(iter(modes.values()))
    return ", ".join(f"{role} {mode}" for role, mode in modes.items())


def run_readings(out: Path, scenarios=PAPER_SCENARIOS, overrides: tuple[str, ...] = (),
                 progress: bool = False) -> list[tuple[str, Reading, dict, str]]:
    """Run every scenario in every reading (READINGS) at seed 0 into ``out``, together on the
    batch engine (``testbed.run.batch``): the first reading's run as ``out/NAME``, the
    others' as ``out/NAME-READING``. Rows of (scenario, reading, summary, first-period mode)."""
    runs = [(name, k, reading, out / (name if k == 0 else
                                      f"{name}-{reading.name.replace(' ', '-')}"))
            for name in scenarios for k, reading in enumerate(READINGS)]
    scns = [load_scenario(name, [*overrides, *reading.overrides]) for name, _, reading, _ in runs]
    summaries: list[dict | None] = [None] * len(runs)
    for chunk, worlds, records in batched_runs(scns, progress):
        for i, world, record in zip(chunk, worlds, records, strict=True):
            _, k, _, run = runs[i]
            summaries[i] = summarize(world, record)
            with atomic_directory(run) as tmp:  # the first reading's run draws its figure
                write_run(tmp, world, record, summaries[i], figures=k == 0)
    return [(name, reading, summary, first_mode(run, summary["team"]["roles"]))
            for (name, _, reading, run), summary in zip(runs, summaries, strict=True)]


def report(rows: list[tuple[str, Reading, dict, str]]) -> str:
    """``report.md``: one row per scenario and reading, the readings of a scenario together."""
    lines = [
        "# Reproduction of Hsieh et al. (ICRA 2012) on the kinematic model",
        "",
        "The paper's strategy (`strategy.name = \"paper\"`, docs/paper-readings.md P1-P7), "
        "seed 0, read two ways (docs/paper-readings.md \"Readings that change the "
        "reproduction\"): J_t from L through C to R or the straight chord from L to R "
        "(`strategy.segment_path`), with the switching automaton of the text or the equation "
        "as printed (`strategy.switching`); first mode: the straddlers' mode in the first "
        "period (they initialize passive at d_min, outside the open band).",
        "Errors are C's distance to the true boundary; d_min is the straddlers' distance.",
        "",
        "| scenario | reading | verdict | J_t | switching | first mode | status | straddle "
        "| first loss t | C error mean | C error mean / d_min | C error p95 | arc speed |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, reading, summary, mode in rows:
        m = summary["metrics"]
        first = m["first_straddle_loss_t"]
        loss = "never" if first is None else f"{first:.2f}"
        lines.append(
            f"| {name} | {reading.name} | {summary['verdict']['label']} | {reading.segment_path} "
            f"| {reading.switching} | {mode} | {summary['status']} "
            f"| {100 * m['straddle_fraction']:.1f}% | {loss} | {m['c_error_mean']:.4g} "
            f"| {m['c_error_mean_dmin']:.3f} | {m['c_error_p95']:.4g} | {m['arc_speed']:.3g} |"
        )
    lines += ["", "Figures: `fig1a-sine.png`, `fig1b-star.png`, `fig4-phase-portrait.png`, "
              "`fig5-double-gyre.png` (the first reading's runs); every run's directory is "
              "beside them.", ""]
    return "\n".join(lines)


def reproduce(out: Path, progress: bool = True, force: bool = False) -> Path:
    """Run the paper scenarios in both readings and write the figures and ``report.md`` into
    ``out``."""
    with atomic_directory(out, force=force) as tmp:
        table = run_readings(tmp, progress=progress)
        rows = [(name, summary) for name, reading, summary, _ in table
                if reading is READINGS[0]]
        (tmp / "fig1a-sine.png").write_bytes((tmp / "sine" / "trajectories.png").read_bytes())
        (tmp / "fig1b-star.png").write_bytes((tmp / "star" / "trajectories.png").read_bytes())
        _phase_portrait(tmp / "fig4-phase-portrait.png")
        _fig5(tmp / "fig5-double-gyre.png", tmp / "double-gyre",
              dict(rows)["double-gyre"]["team"]["roles"])
        (tmp / "report.md").write_text(report(table))
    return out
