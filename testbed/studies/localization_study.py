"""The localization-noise study (docs/cameras.md "The localization study").

One scenario (``arena-star`` by default) is run once per case: each localizer
mode at its scenario defaults, the analytic mode over a range of corner pixel
noise, and over a range of latencies. For each run the study records the
localizer's position and heading error (what the robots were told against
where they were at that moment, so latency counts as error) and the tracking
scores (C error, straddle fraction). It writes ``study.csv``, ``study.md``
(the table) and ``study.png``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from testbed.cameras.localizer_modes import LOCALIZERS
from testbed.figures.studies import localization_figure
from testbed.figures.style import plt, save_figure
from testbed.run.recorder import atomic_directory
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.scoring.metrics import compute_metrics, error_series
from testbed.sensors.localizer import Localizer, LocalizerReading
from testbed.settings.scenario import load_scenario

__all__ = ["StudyCase", "default_cases", "run_study", "COLUMNS"]

PIXEL_NOISES = (0.0, 0.1, 0.5, 1.0, 2.0, 4.0)
LATENCIES = (0.1, 0.2, 0.5)
BASE_NOISE = 0.1
"""Corner noise (px) of the latency sweep: the rendered frames' equivalent (their 0.29 mm
mean position error is that of 0.09 px per corner; benchmarks/localizer.py)."""
COLUMNS = ("case", "mode", "sweep", "pixel_noise", "latency", "position_error_mean",
           "position_error_p95", "heading_error_mean_deg", "heading_error_p95_deg",
           "fresh_fraction", "c_error_mean", "c_error_p95", "straddle_fraction",
           "realtime_factor")


@dataclass(frozen=True)
class StudyCase:
    """One run: localizer ``mode``, corner ``pixel_noise`` (px, analytic mode) and
    ``latency`` (s); None keeps the scenario's value; ``extra`` overrides (``--set``)."""

    label: str
    mode: str
    pixel_noise: float | None = None
    latency: float | None = None
    sweep: str = "mode"
    extra: tuple[str, ...] = ()

    def overrides(self) -> list[str]:
        out = [f'localizer.mode="{self.mode}"', *self.extra]
        if self.pixel_noise is not None:
            out.append(f"cameras.pixel_noise={self.pixel_noise}")
        if self.latency is not None:
            out.append(f"localizer.latency={self.latency}")
        return out


def default_cases(modes=("truth", "analytic", "planar", "pybullet")) -> list[StudyCase]:
    """Each mode at the scenario's settings, but a camera mode that renders no frames (analytic,
    cheap) over ``PIXEL_NOISES`` (no latency) and over ``LATENCIES`` (at ``BASE_NOISE``)."""
    swept = [m for m in modes if LOCALIZERS.get(m).cameras and LOCALIZERS.get(m).renderer is None]
    cases = [StudyCase(mode, mode) for mode in modes if mode not in swept]
    for mode in swept:
        cases += [StudyCase(f"{mode}, {s:g} px", mode, s, 0.0, "noise") for s in PIXEL_NOISES]
        cases += [StudyCase(f"{mode}, {BASE_NOISE:g} px, {d:g} s late", mode, BASE_NOISE, d,
                            "latency") for d in LATENCIES]
    return cases


class _Recording(Localizer):
    """Passes readings through and keeps (pose, true pose, fresh) of each."""

    def __init__(self, inner: Localizer):
        self.inner, self.told, self.true, self.fresh = inner, [], [], []

    def close(self) -> None:
        self.inner.close()

    def observe(self, t: float, true_poses: np.ndarray) -> LocalizerReading:
        reading = self.inner.observe(t, true_poses)
        self.told.append(reading.pose.copy())
        self.true.append(np.array(true_poses, dtype=float))
        self.fresh.append(reading.fresh.copy())
        return reading


def run_case(scenario: str, case: StudyCase, duration: float | None = None) -> dict:
    """Run one case and return its row (keys ``COLUMNS``)."""
    overrides = case.overrides() + ([f"duration={duration}"] if duration else [])
    with build_world(load_scenario(scenario, overrides)) as world:
        recording = _Recording(world.localizer)
        world.localizer = recording
        record = run_world(world)
    told, true = np.array(recording.told), np.array(recording.true)
    position = np.linalg.norm(told[..., :2] - true[..., :2], axis=-1)
    heading = np.degrees(np.abs((told[..., 2] - true[..., 2] + np.pi) % (2 * np.pi) - np.pi))
    series = record.series | error_series(record.series, world.truth, world.triples,
                                          world.teams)
    spec = world.scenario
    metrics = compute_metrics(series, world.truth, spec.strategy.team.d_min, world.triples)
    simulated = len(record.series["t"]) * spec.control_period
    return {
        "case": case.label, "mode": case.mode, "sweep": case.sweep,
        "pixel_noise": spec.cameras.pixel_noise if case.pixel_noise is not None else math.nan,
        "latency": spec.localizer.latency,
        "position_error_mean": float(position.mean()),
        "position_error_p95": float(np.percentile(position, 95)),
        "heading_error_mean_deg": float(heading.mean()),
        "heading_error_p95_deg": float(np.percentile(heading, 95)),
        "fresh_fraction": float(np.mean(recording.fresh)),
        "c_error_mean": metrics["c_error_mean"], "c_error_p95": metrics["c_error_p95"],
        "straddle_fraction": metrics["straddle_fraction"],
        "realtime_factor": simulated / record.wall_seconds,
    }


def _table(rows: list[dict]) -> str:
    head = ("| case | position error mean / p95 (mm) | heading error mean / p95 (deg) | "
            "fresh (%) | C error mean / p95 (mm) | straddle (%) | speed (x real time) |")
    lines = [head, "|" + "---|" * 7]
    for r in rows:
        lines.append(
            f"| {r['case']} | {1e3 * r['position_error_mean']:.2f} / "
            f"{1e3 * r['position_error_p95']:.2f} | {r['heading_error_mean_deg']:.2f} / "
            f"{r['heading_error_p95_deg']:.2f} | {100 * r['fresh_fraction']:.0f} | "
            f"{1e3 * r['c_error_mean']:.2f} / {1e3 * r['c_error_p95']:.2f} | "
            f"{100 * r['straddle_fraction']:.1f} | {r['realtime_factor']:.1f} |")
    return "\n".join(lines) + "\n"


def _plot(path: Path, rows: list[dict]) -> None:
    fig = localization_figure(rows, BASE_NOISE)
    save_figure(fig, path)
    plt.close(fig)


def run_study(out: Path, scenario: str = "arena-star", cases: list[StudyCase] | None = None,
              duration: float | None = None, progress: bool = False,
              force: bool = False) -> list[dict]:
    """Run every case of ``scenario`` (``duration`` overrides its length) and write the
    table and plots into ``out`` (``testbed.run.recorder.atomic_directory``); returns the
    rows."""
    cases = default_cases() if cases is None else cases
    rows = []
    with atomic_directory(Path(out), force=force) as tmp:
        for case in tqdm(cases, desc="localization study", unit="run", disable=not progress):
            rows.append(run_case(scenario, case, duration))
        with open(tmp / "study.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
        (tmp / "study.md").write_text(f"# Localization study: {scenario}\n\n" + _table(rows))
        _plot(tmp / "study.png", rows)
    return rows
