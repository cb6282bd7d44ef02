"""A scored comparison of trackers on a suite of scenarios over seeds (docs/trackers.md).

A comparison is a sweep (``testbed.studies.sweep``) whose points are every tracker on every case
of a suite for every seed: it runs on the same batch engine (Dask, or this process), streams the
same results table (``results.csv``, resumable) and keeps each run's directory
(``runs/TRACKER/CASE-seedK``, no figures). The rows are aggregated per (tracker, case) into
``table.md`` and ``table.csv``, and seed 0 of every run is drawn in one grid of trajectory figures
(``trajectories.png``, cases by rows, trackers by columns) over the truth each run recorded. A run
that fails is recorded with its error; the others go on.

With ``--backend pybullet`` a case runs only when it makes sense in the arena (``arena_misfit``):
its flow's domain, transform included, lies on the arena floor ``testbed.flows.saddle.ARENA``,
and it has no environmental noise (the arena's robots emulate the flow and have none). The
others are decided before any run and marked "not applicable" in the tables.

A case "holds" when every seed kept the straddle over its whole duration, and is "accurate" when
in addition the mean C error, averaged over the seeds, is at most ``GOAL_ERROR`` d_min. A run that
ended early counts the time it did not run as not held, unless it ended because its structure did:
status ``reached_edge``, the team straddling at its last sample and leaving the domain where the
truth meets the domain's edge (``testbed.scoring.verdict.exit_status``), is scored over the time
the structure it followed was in the domain (docs/trackers.md "Scores").
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from robots.team.contract import TeamObservation
from robots.trackers import make_team
from testbed.figures.quantities import common_units, csv_heading, read_rows
from testbed.figures.studies import compare_grid
from testbed.figures.style import Units, figure_paths, plt
from testbed.flows.saddle import ARENA
from testbed.run.recorder import atomic_file, follow_umask
from testbed.scoring.verdict import FOLLOWED_OUT, WENT_ON
from testbed.settings.scenario import build_flow, load_scenario, toml_literal
from testbed.sim.backends import BACKENDS
from testbed.studies.case_generator import SPLITS, Case, Suite, load_suite
from testbed.studies.interrupts import interrupt_first
from testbed.studies.intervals import CONFIDENCE, half_width, interval_cell
from testbed.studies.sweep import block_units, run_sweep
from testbed.studies.sweep_spec import SweepPoint, SweepSpec, checked, point_id

__all__ = ["Case", "Suite", "SUITES", "SUITE_NAMES", "find_suite", "Row", "GOAL_ERROR",
           "NOISE_SIGMA", "arena_misfit", "not_applicable", "compare_spec", "aggregate",
           "write_tables", "means_grid", "plot_grid", "compare"]

METRES = Units("m", "s")
"""The units of a table whose cases' units are not given."""
GOAL_ERROR = 0.1
"""The mean C error to reach, in d_min (docs/trackers.md "The comparison")."""

NOISE_SIGMA = 0.005
"""Intensity (m / sqrt(s)) of the measurement and environmental noise of the noisy cases."""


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
        "the analytic cases and the two gyres, then the analytic cases "
        f"with measurement and environmental noise of {NOISE_SIGMA} m/sqrt(s)",
        _ANALYTIC + _GYRES + tuple(_noisy(c) for c in _ANALYTIC),
    ),
    "full": Suite(
        "full",
        "the default suite plus the sharp star at a = 0.1 and every analytic case at "
        "noise 0.02 m/sqrt(s) (the 23 cases of docs/paper-readings.md)",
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
"""The fixed suites by the name ``testbed compare --suite`` uses."""

SUITE_NAMES = (*SUITES, *SPLITS)
"""Every suite ``--suite`` takes: the fixed ones and the generated splits (``tuning``,
``heldout``, committed in ``testbed/suites/``)."""


def find_suite(name: str) -> Suite:
    """The suite called ``name`` (one of SUITE_NAMES); a generated split is read from its
    committed file (``testbed.studies.case_generator.load_suite``). KeyError for another name."""
    if name in SUITES:
        return SUITES[name]
    if name in SPLITS:
        return load_suite(name)
    raise KeyError(name)


def arena_misfit(case: Case) -> str:
    """Why ``case`` cannot run in the arena ("" when it can): its flow's domain (with its
    transform) leaves the arena floor, or it has environmental noise."""
    scn = load_scenario(case.scenario, list(case.overrides))
    box = build_flow(scn).domain
    if not (box.xmin >= ARENA.xmin and box.xmax <= ARENA.xmax and box.ymin >= ARENA.ymin
            and box.ymax <= ARENA.ymax):
        return (f"its domain [{box.xmin:g}, {box.xmax:g}] x [{box.ymin:g}, {box.ymax:g}] is not "
                f"on the {ARENA.width:g} x {ARENA.height:g} m arena floor")
    if scn.noise.environmental > 0:
        return "it has environmental noise, which the arena's robots do not emulate"
    return ""


def not_applicable(suite: Suite, backend: str | None) -> dict[str, str]:
    """The cases of ``suite`` that do not run on ``backend``, by label, with the reason."""
    if backend is None or not BACKENDS.get(backend).bodies:
        return {}
    reasons = {case.label: arena_misfit(case) for case in suite.cases}
    return {label: reason for label, reason in reasons.items() if reason}


def compare_spec(trackers: Sequence[str], suite: Suite, seeds: Sequence[int],
                 backend: str | None = None) -> SweepSpec:
    """The sweep of every tracker on every case of ``suite`` that applies to ``backend``
    (``not_applicable``) for ``seeds``; every point's scenario is validated here, before any
    run starts."""
    points = []
    skipped = not_applicable(suite, backend)
    for case in suite.cases:
        if case.label in skipped:
            continue
        for tracker in trackers:
            overrides = (*case.overrides, f"strategy.name={toml_literal(tracker)}",
                         *([f"backend={toml_literal(backend)}"] if backend else []))
            for seed in seeds:
                point = SweepPoint(point_id(case.scenario, list(overrides), {}, seed), case.label,
                                   case.scenario, overrides, (("strategy.name", tracker),), seed,
                                   run_name=f"{tracker}/{case.label}-seed{seed}",
                                   label=f"compare suite {suite.name!r} case {case.label!r}:")
                points.append(checked(point))
    text = tomli_w.dumps({"suite": suite.name, "trackers": list(trackers),
                          "seeds": list(seeds), "backend": backend or "each case's own",
                          "not_applicable": skipped})
    return SweepSpec(f"compare-{suite.name}", suite.description, "", ("strategy.name",),
                     ("straddle_fraction", "c_error_mean_dmin"), tuple(points), save_runs=True,
                     text=text)


@dataclass
class Row:
    """The scores of one strategy on one case over its seeds (NaN where no run succeeded);
    ``not_applicable`` says why the case was not run on the backend, if it was not."""

    strategy: str
    case: str
    runs: int
    failed: int
    errors: list[str] = field(default_factory=list)
    not_applicable: str = ""
    ended_early: int = 0
    earliest_end: float | None = None
    followed_out: int = 0
    earliest_out: float | None = None
    straddle_mean: float = math.nan
    straddle_min: float = math.nan
    error_mean: float = math.nan
    error_p95: float = math.nan
    error_mean_dmin: float = math.nan
    error_p95_dmin: float = math.nan
    first_loss: float | None = None
    lost_runs: int = 0
    arc_speed: float = math.nan
    straddle_ci: float = math.nan
    error_dmin_ci: float = math.nan
    step_us: float = math.nan

    @property
    def holds(self) -> bool:
        """Every seed kept the straddle all its duration, or until its structure left the
        domain (``_ran``)."""
        return self.failed == 0 and self.straddle_min == 1.0

    @property
    def accurate(self) -> bool:
        """``holds`` and a mean C error of at most GOAL_ERROR d_min."""
        return self.holds and self.error_mean_dmin <= GOAL_ERROR


_EARLY = 0.99
"""A run that simulated less than this fraction of its duration ended early."""


def _number(row: Mapping[str, str], key: str) -> float | None:
    text = row.get(key, "")
    return None if text in ("", None) else float(text)


STEP_COST = "step_cost.json"
"""The file in a run directory that keeps its measured cost per step, so that a resumed
comparison writes the same table."""


def step_cost(run: Path, repeats: int = 3) -> float:
    """Microseconds per control period of a run's team strategy alone: a fresh team built from
    the run's ``scenario.toml`` is fed the observations the run recorded (``measured_xy``,
    ``measured_uv`` at each ``t``), the best of ``repeats`` replays (NaN for a run with no
    sample). A cost of the onboard software, apart from the simulator and the scoring. Measured
    once and kept in the run's ``STEP_COST`` file."""
    kept = run / STEP_COST
    if kept.is_file():
        return float(json.loads(kept.read_text())["us_per_step"])
    scn = load_scenario(str(run / "scenario.toml"))
    with np.load(run / "run.npz") as data:
        t, xy, uv = data["t"], data["measured_xy"], data["measured_uv"]
    if not len(t):
        return math.nan
    best = math.inf
    for _ in range(repeats):
        team = make_team(scn.strategy.name, scn.strategy.team, scn.strategy.tracker)
        n = team.size
        started = time.perf_counter()
        for k in range(len(t)):
            team.step(TeamObservation(float(t[k]), xy[k, :n], uv[k, :n], np.full(n, t[k])))
        best = min(best, time.perf_counter() - started)
    cost = 1e6 * best / len(t)
    with atomic_file(kept) as tmp:
        tmp.write_text(json.dumps({"us_per_step": cost, "steps": len(t), "repeats": repeats}))
    return cost


def _followed_out(row: Mapping[str, str]) -> bool:
    """The run ended early because the structure it straddled left the domain there."""
    return row["status"] == FOLLOWED_OUT and _number(row, "simulated_seconds") < \
        _EARLY * _number(row, "scheduled_seconds")


def _ran(row: Mapping[str, str]) -> float:
    """The share of the time to score that a run simulated: 1 for a run that ran (``_EARLY``)
    to its end or to where its structure left the domain (``_followed_out``: the time the
    structure was in the domain); else the share of its duration, never 1 for a run that left
    the domain off its structure (a status not in ``WENT_ON``)."""
    if _followed_out(row):
        return 1.0
    ran = _number(row, "simulated_seconds") / _number(row, "scheduled_seconds")
    return ran if ran < _EARLY or row["status"] not in WENT_ON else 1.0


def aggregate(rows: Sequence[Mapping[str, str]]) -> list[Row]:
    """Rows per (tracker, case) of a comparison's results table, in the order they first
    appear; a run counts as failed when its status is ``error`` or it has no metrics. A run
    that ended early off its structure counts the time it did not run as not held: its straddle
    fraction is the share of the whole duration it held (its run's fraction times ``_ran``), so
    it never holds; one that followed its structure out of the domain (``_followed_out``) is
    scored over the time it ran. The C error is over the time run (docs/trackers.md "Scores")."""
    groups: dict[tuple[str, str], list[Mapping[str, str]]] = {}
    for row in rows:
        groups.setdefault((row["strategy.name"], row["block"]), []).append(row)
    out = []
    for (tracker, case), group in groups.items():
        done = [r for r in group if r["status"] != "error" and r.get("straddle_fraction")]
        row = Row(tracker, case, len(group), len(group) - len(done),
                  [r["error"] or "no metrics" for r in group if r not in done])
        if done:
            early = [_number(r, "simulated_seconds") for r in done if _ran(r) < 1.0]
            out_at = [_number(r, "simulated_seconds") for r in done if _followed_out(r)]
            row.followed_out, row.earliest_out = len(out_at), min(out_at) if out_at else None
            losses = [_number(r, "first_straddle_loss_t") for r in done
                      if _number(r, "first_straddle_loss_t") is not None]
            row.ended_early, row.earliest_end = len(early), min(early) if early else None
            straddle = [_number(r, "straddle_fraction") * _ran(r) for r in done]
            row.straddle_mean, row.straddle_min = float(np.mean(straddle)), float(min(straddle))
            row.straddle_ci = half_width(straddle)
            row.error_dmin_ci = half_width([_number(r, "c_error_mean_dmin") for r in done])
            for key, name in (("c_error_mean", "error_mean"), ("c_error_p95", "error_p95"),
                              ("c_error_mean_dmin", "error_mean_dmin"),
                              ("c_error_p95_dmin", "error_p95_dmin"),
                              ("arc_speed", "arc_speed")):
                setattr(row, name, float(np.mean([_number(r, key) for r in done])))
            row.lost_runs = len(losses)
            row.first_loss = min(losses) if losses else None
        out.append(row)
    return out


def _cell(value: float, digits: int = 3) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:.{digits}g}"


def _percent(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{100 * value:.1f}%"


def _plus_minus(value: str, ci: float, scale: float = 1.0, digits: int = 2) -> str:
    """``value`` with its interval half-width (``scale`` times ``ci``), when it has one."""
    if not math.isfinite(ci):
        return value
    return f"{value} ± {100 * ci:.1f}%" if scale == 100 else f"{value} ± {ci:.{digits}g}"


def _status(row: Row) -> str:
    if row.not_applicable:
        return f"not applicable: {row.not_applicable}"
    parts = []
    if row.failed:
        parts.append(f"{row.failed} failed")
    if row.ended_early:
        parts.append(f"{row.ended_early} ended early (t = {row.earliest_end:.3g})")
    if row.followed_out:
        parts.append(f"{row.followed_out} followed the structure out (t = {row.earliest_out:.3g})")
    return ", ".join(parts) or "ok"


CSV_COLUMNS = ("strategy", "case", "runs", "failed", "ended_early", "earliest_end",
               "followed_out", "earliest_out",
               "straddle_mean", "straddle_ci", "straddle_min", "lost_runs", "first_loss",
               "error_mean", "error_p95", "error_mean_dmin", "error_dmin_ci", "error_p95_dmin",
               "arc_speed", "step_us", "holds", "accurate", "status", "errors")


@contextmanager
def _replacing(path: Path) -> Iterator[Path]:
    """A temporary name beside ``path``, with its suffix, that replaces ``path`` when the block
    succeeds: an interrupt leaves the old file or the new one, never a part of one."""
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        follow_umask(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _grid(rows: Sequence[Row], cell: Callable[[Row], str]) -> list[str]:
    """A markdown grid of ``rows``, a line per case and a column per strategy, in the order they
    first appear: each cell ``cell(row)``, "n/a" where the case does not apply to the backend."""
    strategies = list(dict.fromkeys(r.strategy for r in rows))
    by = {(r.strategy, r.case): r for r in rows}
    lines = ["| case | " + " | ".join(strategies) + " |", "|---|" + "---|" * len(strategies)]
    for case in dict.fromkeys(r.case for r in rows):
        cells = [("n/a" if r.not_applicable else cell(r)) if r else ""
                 for r in (by.get((s, case)) for s in strategies)]
        lines.append(f"| {case} | " + " | ".join(cells) + " |")
    return lines


def _minimum_cell(r: Row) -> str:
    """Minimum straddle over the seeds / mean C error in d_min, bold where accurate, ! where a
    run failed or ended early, ^ where one followed its structure out of the domain."""
    text = "failed" if r.failed == r.runs else \
        f"{_percent(r.straddle_min)} / {_cell(r.error_mean_dmin, 2)}"
    text = f"**{text}**" if r.accurate else text
    return text + (" !" if r.failed or r.ended_early else "") + (" ^" if r.followed_out else "")


def _means_cell(r: Row) -> str:
    """Mean straddle / mean C error in d_min over the seeds, each with its interval where it
    shows at the printed digits (``testbed.studies.intervals.interval_cell``): what another
    machine's run of the same seeds lies within, where a minimum over the seeds may not be."""
    if r.failed == r.runs:
        return "failed"
    return (f"{interval_cell(r.straddle_mean, r.straddle_ci, '.1f', 100, '%')} / "
            f"{interval_cell(r.error_mean_dmin, r.error_dmin_ci, '.2g')}")


def _counts(rows: Sequence[Row]) -> str:
    """The grid's last row: per strategy, the cases held and accurate of those that apply."""
    strategies = list(dict.fromkeys(r.strategy for r in rows))
    totals = []
    for s in strategies:
        mine = [r for r in rows if r.strategy == s and not r.not_applicable]
        skipped = sum(r.strategy == s for r in rows) - len(mine)
        totals.append(f"{sum(r.holds for r in mine)} hold, {sum(r.accurate for r in mine)} "
                      f"accurate of {len(mine)}" + (f" ({skipped} n/a)" if skipped else ""))
    return "| **cases** | " + " | ".join(totals) + " |"


def means_grid(rows: Sequence[Row]) -> list[str]:
    """The markdown grid of the means over the seeds with their intervals (``_means_cell``),
    a line per case and a column per strategy, and the counts of cases held and accurate."""
    return [*_grid(rows, _means_cell), _counts(rows)]


def write_tables(rows: Sequence[Row], out: Path, title: str, seeds: int,
                 units: Units = METRES) -> str:
    """Write ``table.csv`` (its headings with their units in ``units``) and ``table.md`` into
    the directory ``out``, each replacing the old one whole; return the markdown."""
    table = io.StringIO(newline="")
    writer = csv.writer(table)
    writer.writerow([csv_heading(c, units) for c in CSV_COLUMNS])
    for r in rows:
        values = {**vars(r), "holds": r.holds, "accurate": r.accurate,
                  "status": _status(r), "errors": " | ".join(r.errors)}
        writer.writerow(["" if values[c] is None else values[c] for c in CSV_COLUMNS])
    with _replacing(out / "table.csv") as tmp:
        tmp.write_text(table.getvalue(), newline="")
    strategies = list(dict.fromkeys(r.strategy for r in rows))
    lines = [f"# {title}", "",
             f"{seeds} seed(s) per case. Cell: minimum straddle fraction over the seeds / mean "
             f"C error in d_min; **bold** where every seed kept the straddle and the error is "
             f"at most {GOAL_ERROR} d_min; ! where a run failed or ended "
             "early (the time it did not run counts as not held); ^ where a run followed its "
             "structure out of the domain (status reached_edge: straddling where the truth "
             "meets the domain's edge, scored over the time the structure was in the domain)"
             + ("; n/a where the case does not apply to the backend"
                if any(r.not_applicable for r in rows) else "") + ".", "",
             *_grid(rows, _minimum_cell)]
    costs = []
    for s in strategies:
        mine = [r.step_us for r in rows if r.strategy == s and math.isfinite(r.step_us)]
        costs.append(f"{np.mean(mine):.0f}" if mine else "n/a")
    lines += [_counts(rows),
              "| **us per step** | " + " | ".join(costs) + " |", "",
              f"Means over the seeds, straddle / C error in d_min, ± the half-width of their "
              f"{100 * CONFIDENCE:.0f}% t-interval where it shows at the printed digits:", "",
              *_grid(rows, _means_cell), "",
              f"Means over the seeds ± the half-width of the {100 * CONFIDENCE:.0f}% Student t "
              "interval (with two seeds or more); us per step: the team strategy alone, "
              "replayed on seed 0's recorded observations (best of 3).", "",
              "Lengths in m and times in s, the double gyres' in the paper's own units.", "",
              "| strategy | case | straddle mean | straddle min | lost (runs) | first loss t (s) "
              "| C err mean (m) | C err p95 (m) | C err mean (d_min) | C err p95 (d_min) "
              "| arc speed (m/s) | us per step | status |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in (r for r in rows if not r.not_applicable):  # listed with the reason below
        loss = "never" if r.first_loss is None else f"{r.first_loss:.3g}"
        lines.append(
            f"| {r.strategy} | {r.case} | "
            f"{_plus_minus(_percent(r.straddle_mean), r.straddle_ci, 100)} | "
            f"{_percent(r.straddle_min)} | {r.lost_runs} | {loss} | {_cell(r.error_mean)} | "
            f"{_cell(r.error_p95)} | {_plus_minus(_cell(r.error_mean_dmin), r.error_dmin_ci)} | "
            f"{_cell(r.error_p95_dmin)} | {_cell(r.arc_speed)} | {_cell(r.step_us)} | "
            f"{_status(r)} |")
    failures = [(r, e) for r in rows for e in r.errors]
    if failures:
        lines += ["", "Failed runs:", ""]
        lines += [f"- {r.strategy} / {r.case}: {e}" for r, e in failures]
    skipped = {r.case: r.not_applicable for r in rows if r.not_applicable}
    if skipped:
        lines += ["", "Not applicable to the backend:", ""]
        lines += [f"- {case}: {reason}" for case, reason in skipped.items()]
    text = "\n".join(lines) + "\n"
    with _replacing(out / "table.md") as tmp:
        tmp.write_text(text)
    return text


def plot_grid(path: Path, rows: Sequence[Mapping[str, str]], runs: Path) -> None:
    """Seed 0 of every (case, tracker) run (``testbed.figures.studies.compare_grid``), with
    its copies in the chosen ``--format``s."""
    fig = compare_grid(rows, runs)
    for target in figure_paths(path):
        with _replacing(target) as tmp:
            fig.savefig(tmp, format=target.suffix.lstrip("."))
    plt.close(fig)


def compare(trackers: Sequence[str], suite: Suite, seeds: Sequence[int], out: Path,
            backend: str | None = None, workers: int | None = None,
            scheduler: str | None = None, resume: bool = False, figures: bool = True,
            progress: bool = False, on_row: Callable[[dict], None] | None = None,
            retry_errors: bool = False) -> tuple[list[Row], str]:
    """Run the comparison into ``out`` on the sweep engine and write its tables (and figure
    grid); ``resume`` finishes a comparison whose table is there already, ``retry_errors``
    also runs its failed points again (``run_sweep``). The rows follow the suite's cases, then
    the trackers; a case that does not apply to ``backend`` has rows marked so."""
    spec = compare_spec(trackers, suite, seeds, backend)
    result = run_sweep(spec, out, scheduler=scheduler, workers=workers, resume=resume,
                       retry_errors=retry_errors, progress=progress, figures=False,
                       on_row=on_row)
    rows = read_rows(result.table) if result.table.exists() else []  # none if no case applies
    order = {p.point_id: k for k, p in enumerate(spec.points)}
    rows.sort(key=lambda r: order.get(r["point_id"], len(order)))
    scored = {(r.strategy, r.case): r for r in aggregate(rows)}
    first = min(seeds)
    for r in scored.values():
        run = out / "runs" / r.strategy / f"{r.case}-seed{first}"
        if (run / "run.npz").is_file():
            r.step_us = step_cost(run)
    skipped = not_applicable(suite, backend)
    table = [Row(tracker, case.label, 0, 0, not_applicable=skipped[case.label])
             if case.label in skipped else scored[(tracker, case.label)]
             for case in suite.cases for tracker in trackers]
    title = f"Tracker comparison: suite '{suite.name}' ({suite.description})"
    text = write_tables(table, out, title, len(seeds), common_units(block_units(spec).values()))
    if figures:
        with interrupt_first():
            plot_grid(out / "trajectories.png", rows, out / "runs")
    return table, text
