"""Execute a scenario and write its run directory (see ``testbed.run.recorder``).

The run's world is built once and closed once (``World`` is a context manager); its truth is
written beside the series (``truth.npz``, ``testbed.groundtruth.truth.TruthRecord``) so that figures
and videos drawn from the directory later reuse it.
"""

from __future__ import annotations

import json
import logging
import subprocess
import time
import tomllib
from collections.abc import Sequence
from contextlib import contextmanager, nullcontext
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from robots.team.search import SearchingTeam
from testbed.errors import UsageError, placed
from testbed.figures.plots import plot_trajectories
from testbed.figures.style import flow_settings_units
from testbed.groundtruth.truth import TruthRecord
from testbed.run.netcdf_series import write_netcdf
from testbed.run.recorder import (
    atomic_directory,
    atomic_file,
    command_line,
    write_csv,
    write_json,
    write_series,
    write_toml,
)
from testbed.run.robot_loss import scored_triples
from testbed.run.runner import RunRecord, control_periods, run_world
from testbed.run.world import World, build_world
from testbed.scoring.map_metrics import map_metrics
from testbed.scoring.metrics import compute_metrics, error_series, valid_samples
from testbed.scoring.verdict import verdict
from testbed.sensors.radio import radio_metrics
from testbed.settings.scenario import (
    PACKAGES,
    Scenario,
    build_flow,
    parse_scenario,
    resolved_table,
)

__all__ = ["MAP", "default_out", "draw_run_map", "execute", "netcdf_attributes", "provenance",
           "read_run_roles", "read_run_scenario", "simulate", "summarize", "write_run",
           "write_run_video"]

log = logging.getLogger(__name__)

MAP = "trajectories.png"
"""A run's map (``testbed.figures.plots.plot_trajectories``)."""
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
    handed over to its tracker (``found_at``, None if it never did), whether it gave up, the
    candidates it checked and, if it never handed over, why (``SearchingTeam.reason``); None for
    a team that started on the structure."""
    team = world.strategies[0]
    if not isinstance(team, SearchingTeam):
        return None
    return {"found_at": team.found_at, "gave_up": team.gave_up, "candidates": team.candidates,
            **({"reason": team.reason} if team.found_at is None else {})}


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
    if scn.cameras is not None:
        # what the camera localizer knew of its cameras (docs/cameras.md "Calibration")
        summary["camera_parameters"] = ("nominal (no calibration)"
                                        if scn.cameras.calibration is None
                                        else f"calibration {scn.cameras.calibration}")
    return {"verdict": verdict(summary), **summary}


def simulate(world: World, progress: bool = False) -> tuple[RunRecord, dict]:
    """Run ``world`` to its end and score it (the caller owns and closes the world)."""
    record = run_world(world, progress=progress)
    return record, summarize(world, record)


def execute(scn: Scenario, out: Path, *, progress: bool = False, force: bool = False,
            figures: bool = True, video: bool = False, footage: bool = False) -> dict:
    """Run ``scn`` and write ``out`` atomically; returns the summary. ``video`` adds
    ``video.mp4`` (``testbed.figures.video``), ``footage`` the frames the camera localizer
    searched, ``footage.mkv`` and its sidecar ``footage.json`` (``testbed.cameras.footage``)."""
    with build_world(scn) as world, atomic_directory(out, force=force) as tmp:
        with recording_footage(world, tmp / "footage.mkv") if footage else nullcontext():
            record, summary = simulate(world, progress)
        write_run(tmp, world, record, summary, progress=progress, figures=figures, video=video)
    return summary


@contextmanager
def recording_footage(world: World, path: Path):
    """``path`` and its sidecar written by a ``FootageWriter`` fed by ``world``'s camera
    localizer with the newest frame of each control period, while the block runs; a UsageError
    if the localizer renders no frames."""
    from testbed.cameras.footage import FootageWriter
    from testbed.cameras.localizer import CameraLocalizer, RenderedSource

    localizer = world.localizer
    if not (isinstance(localizer, CameraLocalizer)
            and isinstance(localizer.source, RenderedSource)):
        raise UsageError(f"--footage records the frames of a rendered localizer mode; "
                         f"localizer.mode is {world.scenario.localizer.mode!r}")
    writer = FootageWriter(path, localizer.setup.cameras, localizer.setup.marker,
                           world.initial_poses, 1.0 / world.scenario.control_period)
    localizer.footage = writer.add
    try:
        yield writer
    finally:
        writer.close()


def write_run(tmp: Path, world: World, record: RunRecord, summary: dict, *,
              progress: bool = False, figures: bool = True, video: bool = False,
              found: dict | None = None) -> None:
    """The files of a run directory, into ``tmp`` (the caller's ``atomic_directory``);
    ``found``, the ``provenance`` of a batch's runs, asked once for all of them."""
    scn = world.scenario
    found = provenance() if found is None else found
    write_toml(tmp / "scenario.toml", resolved_table(scn, found))
    write_series(tmp / "run.npz", record.series)
    units = flow_settings_units(scn.flow)
    write_csv(tmp / "run.csv", record.series, world.teams, world.roles, *units)
    write_netcdf(tmp / "run.nc", record.series, world.roles, world.teams, units,
                 netcdf_attributes(scn, summary, found))
    write_json(tmp / "summary.json", summary)
    truth = world.truth.record()
    truth.save(tmp / "truth.npz")
    if figures:
        _draw_map(tmp / MAP, scn, record.series, world.truth, world.roles, world.flow)
    if video and len(record.series["t"]):
        write_run_video(tmp / "video.mp4", scn, record.series, world.roles, truth,
                        progress=progress)
    log.debug("%s seed %d: %d samples written to %s (%s)", scn.name, scn.seed,
              len(record.series["t"]), tmp, ", ".join(sorted(p.name for p in tmp.iterdir())))


def _draw_map(path: Path, scn: Scenario, series: dict, truth, roles: Sequence[str],
              flow) -> None:
    plot_trajectories(path, series, truth, f"{scn.name} ({scn.strategy.name}, seed {scn.seed})",
                      roles, flow_settings_units(scn.flow), scn.strategy.team.d_min, flow)


def read_run_scenario(run: Path) -> Scenario:
    """The resolved scenario of the run directory ``run`` (its ``scenario.toml``); one that is
    not TOML is a UsageError."""
    path = Path(run) / "scenario.toml"
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise UsageError(f"{path}: not a scenario file the testbed wrote ({err})") from None
    return parse_scenario(data, str(path))


def read_run_roles(run: Path) -> list[str]:
    """Each robot's role in the run directory ``run`` (its ``summary.json``'s ``team.roles``);
    a summary without them is a UsageError."""
    path = Path(run) / "summary.json"
    try:
        return list(json.loads(path.read_text())["team"]["roles"])
    except (ValueError, KeyError, TypeError) as err:
        raise UsageError(f"{path}: not a run summary the testbed wrote (no team.roles: "
                         f"{err})") from None


def draw_run_map(run: Path) -> Path:
    """``MAP`` of the run directory ``run``, drawn from its files (scenario, series, truth and
    roles) as ``write_run`` draws it from the world: for the runs of a batch written without
    their maps (``testbed report DIR --figures``)."""
    run = Path(run)
    scn = read_run_scenario(run)
    with np.load(run / "run.npz") as npz:
        series = {key: npz[key] for key in ("t", "true_xy", "estimate_xy")}
    roles = read_run_roles(run)
    with atomic_file(run / MAP) as tmp:
        _draw_map(tmp, scn, series, TruthRecord.load(run / "truth.npz"), roles, build_flow(scn))
    return run / MAP


def netcdf_attributes(scn: Scenario, summary: dict, found: dict) -> dict:
    """The global attributes of a run's ``run.nc`` (``testbed.run.netcdf_series``): what ran,
    with which seed and testbed, and how it ended."""
    return {
        "title": f"{scn.name} ({scn.strategy.name}, seed {scn.seed}): robot trajectories",
        "source": f"lcs-testbed {found.get('lcs-testbed')}, backend {scn.backend}",
        "history": f"{datetime.now(UTC).isoformat(timespec='seconds')} {command_line()}",
        "references": "M. A. Hsieh, E. Forgoston, T. W. Mather and I. B. Schwartz, Robotic "
                      "Manifold Tracking of Coherent Structures in Flows, ICRA 2012",
        "scenario": scn.name,
        "seed": scn.seed,
        "backend": scn.backend,
        "strategy": scn.strategy.name,
        "control_period": scn.control_period,
        "d_min": scn.strategy.team.d_min,
        "status": summary["status"],
        "held": int(bool(summary["verdict"]["held"])),
        "testbed_version": found.get("lcs-testbed"),
        "git_commit": found.get("git_commit"),
    }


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
