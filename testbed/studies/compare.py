"""A scored comparison of team strategies on a suite of scenarios over seeds (issue 6).

Every strategy runs on every case of a suite for seeds 0 ... N - 1, in
parallel over local processes; each run writes its own run directory
(``DIR/runs/STRATEGY/CASE-seedK``, no figures) and one summary. The results
are aggregated per (strategy, case) into ``table.md`` and ``table.csv``, and
seed 0 of every run is drawn in one grid of trajectory figures
(``trajectories.png``, cases by rows, strategies by columns). A run that
raises is recorded as failed with its error; the others go on.

The goal of issue 6, sec. 3, is scored per case: "holds" when every seed kept
the straddle the whole time it ran, "accurate" when in addition the mean C
error, averaged over the seeds, is at most ``GOAL_ERROR`` d_min.
"""

from __future__ import annotations

import csv
import math
import os
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from testbed.errors import UsageError
from testbed.figures.plots import draw_tracks
from testbed.figures.style import plt
from testbed.run.rundir import execute
from testbed.run.world import build_flow
from testbed.scoring.truth import build_truth
from testbed.settings.scenario import load_scenario

__all__ = ["Case", "Suite", "SUITES", "RunSpec", "RunResult", "Row", "GOAL_ERROR",
           "NOISE_SIGMA", "run_one", "run_suite", "aggregate", "write_tables", "plot_grid",
           "compare"]

GOAL_ERROR = 0.1
"""Issue 6, sec. 3: the mean C error to reach, in d_min."""

NOISE_SIGMA = 0.005
"""Intensity (m / sqrt(s)) of the measurement and environmental noise of the noisy cases."""


@dataclass(frozen=True)
class Case:
    """One scenario of a suite: a shipped name (or TOML path) and ``--set`` overrides."""

    label: str
    scenario: str
    overrides: tuple[str, ...] = ()


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    cases: tuple[Case, ...]


def _noisy(case: Case, sigma: float = NOISE_SIGMA, tag: str = "noise") -> Case:
    """The case with measurement and environmental noise of intensity ``sigma`` (P9)."""
    return Case(f"{case.label}+{tag}", case.scenario,
                (*case.overrides, f"noise.environmental={sigma}", f"noise.measurement={sigma}"))


_ANALYTIC = (
    Case("saddle", "saddle"),
    Case("sine", "sine"),
    Case("sine-strong", "sine-strong"),
    Case("star", "star"),
    Case("star-strong", "star-strong"),
    Case("star-sharp", "star-sharp"),
)
_GYRES = (Case("double-gyre-static", "double-gyre-static"), Case("double-gyre", "double-gyre"))
_SHARP_STRONG = Case("star-sharp-strong", "star-sharp", ("flow.a=0.1",))

SUITES: dict[str, Suite] = {
    "default": Suite(
        "default",
        "issue 6 sec. 1: the analytic cases and the two gyres, then the analytic cases "
        f"with measurement and environmental noise of {NOISE_SIGMA} m/sqrt(s)",
        _ANALYTIC + _GYRES + tuple(_noisy(c) for c in _ANALYTIC),
    ),
    "full": Suite(
        "full",
        "the default suite plus the sharp star at a = 0.1 and every analytic case at "
        "noise 0.02 m/sqrt(s) (the 23 cases of PAPER-NOTES)",
        _ANALYTIC + (_SHARP_STRONG,) + _GYRES
        + tuple(_noisy(c) for c in (*_ANALYTIC, _SHARP_STRONG))
        + tuple(_noisy(c, 0.02, "noise0.02") for c in (*_ANALYTIC, _SHARP_STRONG)),
    ),
    "quick": Suite(
        "quick",
        "a fast subset for tests: the saddle, the strong star and the noisy weak star, "
        "shortened to 40 s",
        (Case("saddle", "saddle"),
         Case("star-strong-40s", "star-strong", ("duration=40.0",)),
         Case("star+noise-40s", "star", ("duration=40.0", f"noise.environmental={NOISE_SIGMA}",
                                          f"noise.measurement={NOISE_SIGMA}"))),
    ),
}
"""Suites by the name ``testbed compare --suite`` uses."""


@dataclass(frozen=True)
class RunSpec:
    """One run: a strategy on a case with a seed, written to ``out``."""

    strategy: str
    case: Case
    seed: int
    out: Path
    backend: str | None = None

    def overrides(self) -> list[str]:
        extra = [f"strategy.name={self.strategy}"]
        if self.backend is not None:
            extra.append(f"backend={self.backend}")
        return [*self.case.overrides, *extra]


@dataclass(frozen=True)
class RunResult:
    """The summary of a run (``testbed.run.rundir.execute``), or the error it raised."""

    spec: RunSpec
    summary: dict | None
    error: str | None = None
    scheduled: float = math.nan


def run_one(spec: RunSpec) -> RunResult:
    """Execute one run; any exception becomes a failed result (module level, for pickling)."""
    scheduled = math.nan
    try:
        scn = load_scenario(spec.case.scenario, spec.overrides(), spec.seed)
        scheduled = scn.duration
        return RunResult(spec, execute(scn, spec.out, figures=False, force=True),
                         scheduled=scheduled)
    except Exception as err:  # noqa: BLE001 - a failing run is a result of the comparison
        last = traceback.extract_tb(err.__traceback__)[-1]
        where = f" ({Path(last.filename).name}:{last.lineno})"
        return RunResult(spec, None, f"{type(err).__name__}: {err}{where}", scheduled)


def run_suite(specs: Sequence[RunSpec], workers: int | None = None,
              progress: Callable[[RunResult], None] | None = None) -> list[RunResult]:
    """Run ``specs`` over ``workers`` processes (default os.cpu_count()); results in order.

    ``workers = 1`` runs in this process (no pool), which is what tests use.
    """
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise UsageError(f"workers = {workers}: must be >= 1")
    results: list[RunResult | None] = [None] * len(specs)
    if workers == 1:
        for k, spec in enumerate(specs):
            results[k] = run_one(spec)
            if progress:
                progress(results[k])
        return list(results)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        pending = {pool.submit(run_one, spec): k for k, spec in enumerate(specs)}
        for future in as_completed(pending):
            results[pending[future]] = result = future.result()
            if progress:
                progress(result)
    return list(results)


@dataclass
class Row:
    """The scores of one strategy on one case over its seeds (NaN where no run succeeded)."""

    strategy: str
    case: str
    runs: int
    failed: int
    errors: list[str] = field(default_factory=list)
    ended_early: int = 0
    earliest_end: float | None = None
    straddle_mean: float = math.nan
    straddle_min: float = math.nan
    error_mean: float = math.nan
    error_p95: float = math.nan
    error_mean_dmin: float = math.nan
    error_p95_dmin: float = math.nan
    first_loss: float | None = None
    lost_runs: int = 0
    arc_speed: float = math.nan

    @property
    def holds(self) -> bool:
        """Every seed ran and kept the straddle the whole time it ran."""
        return self.failed == 0 and self.straddle_min == 1.0

    @property
    def accurate(self) -> bool:
        """``holds`` and a mean C error of at most GOAL_ERROR d_min."""
        return self.holds and self.error_mean_dmin <= GOAL_ERROR


_EARLY = 0.99
"""A run that simulated less than this fraction of its duration ended early."""


def aggregate(results: Sequence[RunResult]) -> list[Row]:
    """Rows per (strategy, case), in the order the results first name them."""
    groups: dict[tuple[str, str], list[RunResult]] = {}
    for result in results:
        groups.setdefault((result.spec.strategy, result.spec.case.label), []).append(result)
    rows = []
    for (strategy, case), group in groups.items():
        done = [r for r in group if r.summary is not None and r.summary["metrics"]]
        row = Row(strategy, case, len(group), len(group) - len(done),
                  [r.error or "no metrics" for r in group if r not in done])
        if done:
            m = [r.summary["metrics"] for r in done]
            ends = [(r.summary["simulated_seconds"], r.scheduled) for r in done]
            early = [s for s, total in ends if s < _EARLY * total]
            losses = [x["first_straddle_loss_t"] for x in m if x["first_straddle_loss_t"]
                      is not None]
            row.ended_early, row.earliest_end = len(early), min(early) if early else None
            row.straddle_mean = float(np.mean([x["straddle_fraction"] for x in m]))
            row.straddle_min = float(np.min([x["straddle_fraction"] for x in m]))
            for key, name in (("c_error_mean", "error_mean"), ("c_error_p95", "error_p95"),
                              ("c_error_mean_dmin", "error_mean_dmin"),
                              ("c_error_p95_dmin", "error_p95_dmin"),
                              ("arc_speed", "arc_speed")):
                setattr(row, name, float(np.mean([x[key] for x in m])))
            row.lost_runs = len(losses)
            row.first_loss = min(losses) if losses else None
        rows.append(row)
    return rows


def _cell(value: float, digits: int = 3) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:.{digits}g}"


def _percent(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{100 * value:.1f}%"


def _status(row: Row) -> str:
    parts = []
    if row.failed:
        parts.append(f"{row.failed} failed")
    if row.ended_early:
        parts.append(f"{row.ended_early} ended early (t = {row.earliest_end:.3g})")
    return ", ".join(parts) or "ok"


CSV_COLUMNS = ("strategy", "case", "runs", "failed", "ended_early", "earliest_end",
               "straddle_mean", "straddle_min", "lost_runs", "first_loss", "error_mean",
               "error_p95", "error_mean_dmin", "error_p95_dmin", "arc_speed", "holds",
               "accurate", "errors")


def write_tables(rows: Sequence[Row], out: Path, title: str, seeds: int) -> str:
    """Write ``table.csv`` and ``table.md`` into ``out``; return the markdown."""
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "table.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)
        for r in rows:
            values = {**vars(r), "holds": r.holds, "accurate": r.accurate,
                      "errors": " | ".join(r.errors)}
            writer.writerow(["" if values[c] is None else values[c] for c in CSV_COLUMNS])
    strategies = list(dict.fromkeys(r.strategy for r in rows))
    cases = list(dict.fromkeys(r.case for r in rows))
    by = {(r.strategy, r.case): r for r in rows}
    lines = [f"# {title}", "",
             f"{seeds} seed(s) per case. Cell: minimum straddle fraction over the seeds / mean "
             f"C error in d_min; **bold** where every seed kept the straddle and the error is "
             f"at most {GOAL_ERROR} d_min (issue 6, sec. 3); ! where a run failed or ended "
             "early.", "",
             "| case | " + " | ".join(strategies) + " |",
             "|---|" + "---|" * len(strategies)]
    for case in cases:
        cells = []
        for s in strategies:
            r = by.get((s, case))
            if r is None:
                cells.append("")
                continue
            text = "failed" if r.failed == r.runs else \
                f"{_percent(r.straddle_min)} / {_cell(r.error_mean_dmin, 2)}"
            text = f"**{text}**" if r.accurate else text
            cells.append(text + (" !" if r.failed or r.ended_early else ""))
        lines.append(f"| {case} | " + " | ".join(cells) + " |")
    totals = []
    for s in strategies:
        mine = [r for r in rows if r.strategy == s]
        totals.append(f"{sum(r.holds for r in mine)} hold, {sum(r.accurate for r in mine)} "
                      f"accurate of {len(mine)}")
    lines += ["| **cases** | " + " | ".join(totals) + " |", "",
              "| strategy | case | straddle mean | straddle min | lost (runs) | first loss t | "
              "C err mean | C err p95 | C err mean / d_min | C err p95 / d_min | arc speed | "
              "status |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        loss = "never" if r.first_loss is None else f"{r.first_loss:.3g}"
        lines.append(
            f"| {r.strategy} | {r.case} | {_percent(r.straddle_mean)} | "
            f"{_percent(r.straddle_min)} | {r.lost_runs} | {loss} | {_cell(r.error_mean)} | "
            f"{_cell(r.error_p95)} | {_cell(r.error_mean_dmin)} | {_cell(r.error_p95_dmin)} | "
            f"{_cell(r.arc_speed)} | {_status(r)} |")
    failures = [(r, e) for r in rows for e in r.errors]
    if failures:
        lines += ["", "Failed runs:", ""]
        lines += [f"- {r.strategy} / {r.case}: {e}" for r, e in failures]
    text = "\n".join(lines) + "\n"
    (out / "table.md").write_text(text)
    return text


def plot_grid(path: Path, results: Sequence[RunResult], panel: float = 2.6) -> None:
    """Seed 0 of every (case, strategy) run: the truth at the run's end and the tracks."""
    first = {}
    for r in results:
        if r.spec.seed == 0:
            first[(r.spec.case.label, r.spec.strategy)] = r
    cases = list(dict.fromkeys(k[0] for k in first))
    strategies = list(dict.fromkeys(k[1] for k in first))
    fig, axes = plt.subplots(len(cases), len(strategies), squeeze=False,
                             figsize=(panel * len(strategies), panel * len(cases)))
    for i, case in enumerate(cases):
        truth = None
        for j, strategy in enumerate(strategies):
            ax, result = axes[i, j], first.get((case, strategy))
            ax.set_xticks([])
            ax.set_yticks([])
            if result is None or result.summary is None:
                ax.set_title(f"{case} / {strategy}: failed", fontsize=7)
                continue
            series = dict(np.load(result.spec.out / "run.npz"))
            if truth is None:
                truth = build_truth(*_scenario_and_flow(result.spec))
            t_end = float(series["t"][-1]) if len(series["t"]) else 0.0
            for line in truth.polylines(t_end):
                ax.plot(line[:, 0], line[:, 1], "k-", lw=1.0)
            draw_tracks(ax, series["true_xy"], result.summary["team"]["roles"])
            box = truth.window
            ax.set_xlim(box.xmin, box.xmax)
            ax.set_ylim(box.ymin, box.ymax)
            ax.set_aspect("equal")
            m = result.summary["metrics"]
            ax.set_title(f"{case} / {strategy}\n{100 * m['straddle_fraction']:.0f}%, "
                         f"{m['c_error_mean_dmin']:.2f} d_min", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _scenario_and_flow(spec: RunSpec):
    scn = load_scenario(spec.case.scenario, spec.overrides(), spec.seed)
    return scn, build_flow(scn)


def compare(strategies: Sequence[str], suite: Suite, seeds: int, out: Path,
            backend: str | None = None, workers: int | None = None, figures: bool = True,
            progress: Callable[[RunResult], None] | None = None) -> tuple[list[Row], str]:
    """Run the comparison into ``out`` and write its tables (and figure grid)."""
    if seeds < 1:
        raise UsageError(f"--seeds {seeds}: must be >= 1")
    specs = [RunSpec(s, case, seed, out / "runs" / s / f"{case.label}-seed{seed}", backend)
             for case in suite.cases for s in strategies for seed in range(seeds)]
    # the gyres (seconds of PIM ground truth each) first, so the pool ends evenly
    order = sorted(range(len(specs)), key=lambda k: "gyre" not in specs[k].case.scenario)
    done = run_suite([specs[k] for k in order], workers, progress)
    results = [None] * len(specs)
    for k, result in zip(order, done, strict=True):
        results[k] = result
    rows = aggregate(results)
    title = f"Strategy comparison: suite '{suite.name}' ({suite.description})"
    text = write_tables(rows, out, title, seeds)
    if figures:
        plot_grid(out / "trajectories.png", results)
    return rows, text
