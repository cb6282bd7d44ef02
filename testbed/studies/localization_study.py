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

from testbed.figures.style import plt
from testbed.run.recorder import atomic_directory
from testbed.run.runner import run_world
from testbed.run.world import build_world
from testbed.scoring.metrics import compute_metrics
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
    ``latency`` (s); None keeps the scenario's value."""

    label: str
    mode: str
    pixel_noise: float | None = None
    latency: float | None = None
    sweep: str = "mode"

    def overrides(self) -> list[str]:
        out = [f'localizer.mode="{self.mode}"']
        if self.pixel_noise is not None:
            out.append(f"cameras.pixel_noise={self.pixel_noise}")
        if self.latency is not None:
            out.append(f"localizer.latency={self.latency}")
        return out


def default_cases(modes=("truth", "analytic", "planar", "pybullet")) -> list[StudyCase]:
    """Each mode but analytic at the scenario's settings; analytic over ``PIXEL_NOISES``
    (no latency) and over ``LATENCIES`` (at ``BASE_NOISE``)."""
    cases = [StudyCase(mode, mode) for mode in modes if mode != "analytic"]
    if "analytic" in modes:
        cases += [StudyCase(f"analytic, {s:g} px", "analytic", s, 0.0, "noise")
                  for s in PIXEL_NOISES]
        cases += [StudyCase(f"analytic, {BASE_NOISE:g} px, {d:g} s late", "analytic",
                            BASE_NOISE, d, "latency") for d in LATENCIES]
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
    metrics = compute_metrics(record.series, world.truth, world.d_min, world.triples)
    spec = world.scenario
    simulated = len(record.series["t"]) * spec.control_period
    return {
        "case": case.label, "mode": case.mode, "sweep": case.sweep,
        "pixel_noise": spec.cameras.pixel_noise if case.mode == "analytic" else math.nan,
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
            "fresh | C error mean / p95 (mm) | straddle | real time |")
    lines = [head, "|" + "---|" * 7]
    for r in rows:
        lines.append(
            f"| {r['case']} | {1e3 * r['position_error_mean']:.2f} / "
            f"{1e3 * r['position_error_p95']:.2f} | {r['heading_error_mean_deg']:.2f} / "
            f"{r['heading_error_p95_deg']:.2f} | {100 * r['fresh_fraction']:.0f}% | "
            f"{1e3 * r['c_error_mean']:.2f} / {1e3 * r['c_error_p95']:.2f} | "
            f"{100 * r['straddle_fraction']:.1f}% | {r['realtime_factor']:.1f}x |")
    return "\n".join(lines) + "\n"


def _plot(path: Path, rows: list[dict]) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    noise = [r for r in rows if r["sweep"] == "noise"]
    late = [r for r in rows if r["sweep"] == "latency"]
    late += [r for r in noise if r["pixel_noise"] == BASE_NOISE and r["latency"] == 0]
    sweeps = [("pixel_noise", "corner pixel noise (px)", noise), ("latency", "latency (s)", late)]
    modes = [r for r in rows if r["sweep"] == "mode"]
    for col, (key, label, sweep) in enumerate(sweeps):
        sweep = sorted(sweep, key=lambda r: r[key])
        x = [r[key] for r in sweep]
        ax = axes[0, col]
        ax.plot(x, [1e3 * r["position_error_mean"] for r in sweep], "o-", label="position (mm)")
        ax.plot(x, [r["heading_error_mean_deg"] for r in sweep], "s-", label="heading (deg)")
        ax.set_xlabel(label)
        ax.set_title("localizer error, analytic mode (mean)")
        ax.legend(fontsize=8)
        ax = axes[1, col]
        ax.plot(x, [1e3 * r["c_error_mean"] for r in sweep], "o-", label="C error mean (mm)")
        ax.set_xlabel(label)
        ax.set_ylabel("C error mean (mm)")
        twin = ax.twinx()
        twin.plot(x, [100 * r["straddle_fraction"] for r in sweep], "s--", color="tab:red")
        twin.set_ylabel("straddle (%)", color="tab:red")
        twin.set_ylim(0, 105)
        for r in modes:
            ax.axhline(1e3 * r["c_error_mean"], lw=0.8, ls=":", color="grey")
            ax.text(x[-1] if x else 0, 1e3 * r["c_error_mean"], r["mode"], fontsize=7,
                    va="bottom", ha="right")
        ax.set_title("tracking (dotted: each mode at its defaults)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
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
