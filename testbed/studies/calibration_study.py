"""The calibration-quality study (docs/cameras.md "The calibration study").

Beside the localization study: one scenario (``arena-star`` by default) with the lab's cameras
(``testbed.cameras.calibration_quality``: a nominal lens and stated tolerances on the default
grid), localized in the analytic mode (marker corners projected through the true cameras with
``BASE_NOISE`` px of noise, no latency) through what the localizer knows of the cameras: the true
parameters, calibrations from ``VIEWS`` rendered board views per camera, the largest of them
with its distortion left uncorrected or its mounting left uncalibrated, and the nominal
parameters. For each run the localizer's error and the team's C error and straddle
(``localization_study.run_case``), with the calibration's own figures; writes ``study.csv``,
``study.md``, ``study.png`` and the calibration files the runs read.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from testbed.cameras.calibrate import calibrate_setup
from testbed.cameras.calibration_file import FORMAT, camera_entry, read_calibration
from testbed.cameras.calibration_quality import lab_overrides, with_pose_of, without_lens
from testbed.cameras.layout import camera_setup
from testbed.figures.style import plt, save_figure
from testbed.run.recorder import atomic_directory
from testbed.settings.scenario import load_scenario
from testbed.studies.localization_study import BASE_NOISE, COLUMNS, StudyCase, run_case

__all__ = ["run_calibration_study", "VIEWS", "CALIBRATION_COLUMNS"]

VIEWS = (8, 12, 20, 30)
CALIBRATION_COLUMNS = ("views", "reprojection_rms_px", "focal_error_rel", "camera_position_error_m")


def _write(path: Path, cameras) -> Path:
    path.write_text(json.dumps({"format": FORMAT,
                                "cameras": [camera_entry(c, 0.0, 0) for c in cameras]}))
    return path


def _parameter_sets(tmp: Path, setup, views: tuple[int, ...], progress: bool):
    """(label, calibration file, calibration figures) of each case."""
    sets = [("true parameters", _write(tmp / "calibration-true.json", setup.true_cameras), {})]
    fitted = None
    for n in tqdm(views, desc="calibrations", unit="fit", disable=not progress, leave=False):
        calibration, summary = calibrate_setup(setup, n, seed=0)
        path = tmp / f"calibration-{n}.json"
        path.write_text(json.dumps(calibration))
        figures = {"views": n, "reprojection_rms_px": summary["reprojection_rms_px"],
                   "focal_error_rel": summary["focal_error_rel"],
                   "camera_position_error_m": summary["position_error_m"]}
        sets.append((f"calibrated, {n} views", path, figures))
        fitted = (n, read_calibration(path), figures)
    n, cameras, figures = fitted
    sets.append((f"{n} views, distortion uncorrected",
                 _write(tmp / f"calibration-{n}-no-lens.json", without_lens(cameras)), figures))
    sets.append((f"{n} views, mounting uncalibrated",
                 _write(tmp / f"calibration-{n}-nominal-pose.json",
                        with_pose_of(cameras, setup.cameras)), figures))
    sets.append(("nominal (no calibration)", None, {}))
    return sets


def _table(rows: list[dict]) -> str:
    lines = ["| parameters | views | RMS (px) | focal error (%) | camera position error (mm) | "
             "marker position error mean / p95 (mm) | heading error mean (deg) | "
             "C error mean / p95 (mm) | straddle (%) |", "|" + "---|" * 9]
    for r in rows:
        cal = ("- | - | - | -" if not r["views"] else
               f"{r['views']} | {r['reprojection_rms_px']:.3f} | {100 * r['focal_error_rel']:.3f}"
               f" | {1e3 * r['camera_position_error_m']:.1f}")
        lines.append(f"| {r['case']} | {cal} | {1e3 * r['position_error_mean']:.2f} / "
                     f"{1e3 * r['position_error_p95']:.2f} | {r['heading_error_mean_deg']:.2f} | "
                     f"{1e3 * r['c_error_mean']:.2f} / {1e3 * r['c_error_p95']:.2f} | "
                     f"{100 * r['straddle_fraction']:.1f} |")
    return "\n".join(lines) + "\n"


def _figure(rows: list[dict]):
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5), layout="constrained")
    y = np.arange(len(rows))
    labels = [r["case"] for r in rows]
    left.barh(y, [1e3 * r["position_error_mean"] for r in rows], color="tab:blue")
    left.set_xscale("log")
    left.set_xlabel("localizer position error, mean (mm, log)")
    right.barh(y - 0.2, [1e3 * r["c_error_mean"] for r in rows], 0.4, label="C error mean (mm)")
    twin = right.twiny()
    twin.barh(y + 0.2, [100 * r["straddle_fraction"] for r in rows], 0.4, color="tab:red",
              label="straddle (%)")
    twin.set_xlim(0, 105)
    twin.set_xlabel("straddle (%)", color="tab:red")
    right.set_xlabel("C error, mean (mm)")
    for ax in (left, right):
        ax.set_yticks(y, labels if ax is left else [""] * len(y), fontsize="small")
        ax.invert_yaxis()
        ax.grid(alpha=0.3, axis="x")
    fig.suptitle("tracking against what the localizer knows of the cameras")
    return fig


def run_calibration_study(out: Path, scenario: str = "arena-star", duration: float | None = None,
                          views: tuple[int, ...] = VIEWS, progress: bool = False,
                          force: bool = False) -> list[dict]:
    """Run every case (module docstring) of ``scenario`` and write ``out``
    (``atomic_directory``); returns the rows (``COLUMNS`` and ``CALIBRATION_COLUMNS``)."""
    lab = lab_overrides()
    scn = load_scenario(scenario, ['localizer.mode="analytic"', *lab])
    setup = camera_setup(scn.cameras)
    rows = []
    with atomic_directory(Path(out), force=force) as tmp:
        sets = _parameter_sets(tmp, setup, views, progress)
        for label, path, figures in tqdm(sets, desc="calibration study", unit="run",
                                         disable=not progress):
            extra = (*lab, f'cameras.calibration="{path.resolve()}"') if path else tuple(lab)
            case = StudyCase(label, "analytic", BASE_NOISE, 0.0, "calibration", extra)
            row = run_case(scenario, case, duration)
            rows.append(row | {key: figures.get(key, 0) for key in CALIBRATION_COLUMNS})
        with open(tmp / "study.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=(*COLUMNS, *CALIBRATION_COLUMNS))
            writer.writeheader()
            writer.writerows(rows)
        (tmp / "study.md").write_text(f"# Calibration study: {scenario}\n\n" + _table(rows))
        fig = _figure(rows)
        save_figure(fig, tmp / "study.png", dpi=110)
        plt.close(fig)
    return rows
