"""Execute a scenario and write its run directory (see ``testbed.run.recorder``).

The run's world is built once and closed once (``World`` is a context manager); its truth is
written beside the series (``truth.npz``, ``testbed.groundtruth.truth.TruthRecord``) so that figures
and videos drawn from the directory later reuse it.
"""

from __future__ import annotations

import subprocess
import time
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from robots.team.search import SearchingTeam
from testbed.errors import placed
from testbed.figures.plots import plot_trajectories
from testbed.figures.style import flow_settings_units
from testbed.groundtruth.truth import TruthRecord
from testbed.run.recorder import atomic_directory, write_csv, write_json, write_series, write_toml
from testbed.run.robot_loss import scored_triples
from testbed.run.runner import RunRecord, control_periods, run_world
from testbed.run.world import World, build_world
from testbed.scoring.map_metrics import map_metrics
from testbed.scoring.metrics import compute_metrics, error_series, valid_samples
from testbed.scoring.verdict import verdict
from testbed.sensors.radio import radio_metrics
from testbed.settings.scenario import PACKAGES, Scenario, build_flow, resolved_table

__all__ = ["execute", "simulate", "summarize", "write_run", "write_run_video", "default_out",
           "provenance"]

GIT_TIMEOUT = 5.0
"""Seconds a git query may take before the checkout is left unrecorded."""


def _git(root: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                              timeout=GIT_TIMEOUT, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def _checkout() -> dict[str, str | bool]:
    """``git_commit`` and ``git_dirty`` (tracked files differ from the commit) of the git
    checkout the package runs from; empty when the package is not the top of a checkout or git
    is missing or too slow."""
    root = Path(__file__).resolve().parents[2]
    top = _git(root, "rev-parse", "--show-toplevel")
    if top is None or Path(top).resolve() != root:
        return {}
    commit = _git(root, "rev-parse", "HEAD")
    status = _git(root, "status", "--porcelain", "--untracked-files=no")
    if commit is None or status is None:
        return {}
    return {"git_commit": commit, "git_dirty": bool(status)}


def provenance() -> dict[str, str | bool]:
    """Versions of the packages a run's numbers depend on, and the checkout it ran from."""
    found: dict[str, str | bool] = {}
    for name in PACKAGES:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = "not installed"
    found.update(_checkout())
    return found


def default_out(scn: Scenario) -> Path:
    return Path("runs") / f"{scn.name}-seed{scn.seed}-{time.strftime('%Y%m%d-%H%M%S')}"


def search_outcome(world: World) -> dict | None:
    """For a search start (``start.kind = "search"``, ``robots.team.search``): when the team
    handed over to its tracker (``found_at``, None if it never did) and whether it gave up;
    None for a team that started on the structure."""
    team = world.strategies[0]
    if not isinstance(team, SearchingTeam):
        return None
    return {"found_at": team.found_at, "gave_up": team.gave_up}


def summarize(world: World, record: RunRecord) -> dict:
    """``summary.json``: first the verdict (``testbed.scoring.verdict.verdict``), then the
    status, the metrics of the valid samples with their ``valid_fraction``
    (``testbed.scoring.metrics``) and the team's shape, so that a figure drawn from the run
    directory later needs no guess. The metrics are computed from the
    run's error series (``testbed.scoring.metrics.error_series``), which this adds to
    ``record.series`` for ``run.npz``."""
    scn = world.scenario
    d_min = scn.strategy.team.d_min
    triples = scored_triples(world.strategies, world.teams, record.series["t"])
    record.series.update(error_series(record.series, world.truth, triples, world.teams))
    valid = valid_samples(record.series, world.flow.domain, world.disabled_at)
    search = search_outcome(world)
    if search is not None:  # scored from the hand-over on, as any run
        found = search["found_at"]
        valid &= record.series["t"] >= (np.inf if found is None else found)
    series = {key: value[valid] for key, value in record.series.items()}
    metrics = compute_metrics(series, world.truth, d_min, triples[valid],
                              planned=control_periods(scn))
    if valid.any():
        metrics.update(map_metrics(series, world.truth, d_min, world.trackers))
        metrics.update(radio_metrics(world.radios))
    simulated = len(record.series["t"]) * scn.control_period
    summary = {
        "scenario": scn.name,
        "seed": scn.seed,
        "backend": scn.backend,
        "strategy": scn.strategy.name,
        "team": {"size": world.strategies[0].size, "roles": list(world.roles)},
        "start": [move.as_dict(d_min) for move in world.start_moves],
        **({"search": search} if search is not None else {}),
        "status": record.status,
        "faults": [f.as_dict() for f in record.faults],
        "metrics": metrics,
        "simulated_seconds": simulated,
        "wall_seconds": record.wall_seconds,
        "realtime_factor": simulated / record.wall_seconds if record.wall_seconds else None,
    }
    return {"verdict": verdict(summary), **summary}


def simulate(world: World, progress: bool = False) -> tuple[RunRecord, dict]:
    """Run ``world`` to its end and score it (the caller owns and closes the world)."""
    record = run_world(world, progress=progress)
    return record, summarize(world, record)


def execute(scn: Scenario, out: Path, *, progress: bool = False, force: bool = False,
            figures: bool = True, video: bool = False) -> dict:
    """Run ``scn`` and write ``out`` atomically; returns the summary. ``video`` adds
    ``video.mp4`` (``testbed.figures.video``)."""
    with build_world(scn) as world, atomic_directory(out, force=force) as tmp:
        record, summary = simulate(world, progress)
        write_run(tmp, world, record, summary, progress=progress, figures=figures, video=video)
    return summary


def write_run(tmp: Path, world: World, record: RunRecord, summary: dict, *,
              progress: bool = False, figures: bool = True, video: bool = False) -> None:
    """The files of a run directory, into ``tmp`` (the caller's ``atomic_directory``)."""
    scn = world.scenario
    write_toml(tmp / "scenario.toml", resolved_table(scn, provenance()))
    write_series(tmp / "run.npz", record.series)
    write_csv(tmp / "run.csv", record.series, world.teams, world.roles)
    write_json(tmp / "summary.json", summary)
    truth = world.truth.record()
    truth.save(tmp / "truth.npz")
    if figures:
        plot_trajectories(tmp / "trajectories.png", record.series, world.truth,
                          f"{scn.name} ({scn.strategy.name}, seed {scn.seed})", world.roles,
                          flow_settings_units(scn.flow), scn.strategy.team.d_min)
    if video and len(record.series["t"]):
        write_run_video(tmp / "video.mp4", scn, record.series, world.roles, truth,
                        progress=progress)


def write_run_video(path: Path, scn: Scenario, series: dict, roles: Sequence[str],
                    truth: TruthRecord, view: str = "auto", progress: bool = False) -> Path:
    """``testbed.figures.video.write_video`` of a run of ``scn``: its flow, units, control
    period, cameras and seed (docs/cameras.md "Frames and video"), its errors placed where
    their keys came from (docs/design.md "Errors")."""
    from testbed.figures.video import write_video  # cv2 only when asked for

    with placed(scn.origin):
        return write_video(path, series, roles, truth, flow=build_flow(scn),
                           units=flow_settings_units(scn.flow),
                           control_period=scn.control_period, cameras=scn.cameras,
                           seed=scn.seed, view=view, progress=progress)
