"""``testbed calibrate``: the cameras of a scenario calibrated from board views (docs/cameras.md
"Calibration"); ``testbed localize``: recorded footage localized through a calibration
(docs/cameras.md "Footage"); ``testbed calibration-study`` (docs/cameras.md "The calibration
study")."""

from __future__ import annotations

import csv
import os
import time
from pathlib import Path

import numpy as np

from testbed.commands import FORCE_HELP, out_path, print_study
from testbed.commands.ros2 import DOMAIN_HELP
from testbed.errors import UsageError, placed
from testbed.run.recorder import atomic_directory, write_json
from testbed.settings.scenario import load_scenario
from testbed.transport.settings import CLOCKS

DEFAULT_VIEWS = 30


def _calibrate(args) -> int:
    if args.views < 1:
        raise UsageError(f"--views {args.views}: must be >= 1")
    images = Path(args.images) if args.images else None
    if images is not None and not images.is_dir():
        raise UsageError(f"--images {images}: not a folder")
    scn = load_scenario(args.scenario, list(args.set or []))
    from testbed.cameras import CameraSettings, camera_setup
    from testbed.cameras.calibrate import calibrate_setup

    with placed(scn.origin):
        setup = camera_setup(scn.cameras if scn.cameras is not None else CameraSettings())
    out = Path(args.out)
    with atomic_directory(out, force=args.force) as tmp:
        calibration, summary = calibrate_setup(setup, args.views, scn.seed, images)
        write_json(tmp / "calibration.json", calibration)
        write_json(tmp / "summary.json", {"scenario": scn.name, **summary})
    lines = [f"calibration {out / 'calibration.json'}: {summary['cameras']} cameras, "
             f"reprojection RMS <= {summary['reprojection_rms_px']:.3f} px"]
    if "focal_error_rel" in summary:
        lines.append(f"against the true cameras: focal <= {100 * summary['focal_error_rel']:.2f}%, "
                     f"position <= {1e3 * summary['position_error_m']:.1f} mm, rotation <= "
                     f"{summary['rotation_error_deg']:.3f} deg")
    print("\n".join(lines))
    return 0


def _cpu_seconds() -> float:
    """CPU time of this process and of its finished children (the ffmpeg that decodes)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


CSV_HEADER = ("t_s", "robot", "x_m", "y_m", "heading_rad", "fresh", "views")


def _localize(args) -> int:
    from testbed.cameras.calibration_file import read_calibration
    from testbed.cameras.footage import read_footage
    from testbed.cameras.model import CameraError
    from testbed.transport.transports import domain_id

    if not args.publish and (args.clock or args.domain is not None):
        raise UsageError("--clock and --domain are options of --publish (the poses on the "
                         "ROS 2 bus)")
    if not args.publish and args.out is None:
        raise UsageError("localize needs --out DIR, or --publish (or both)")
    domain = domain_id(args.domain) if args.publish else None
    start, cpu_start = time.perf_counter(), _cpu_seconds()
    footage = read_footage(args.frames)
    try:
        cameras = read_calibration(args.calibration)
    except CameraError as err:
        raise UsageError(f"--calibration: {err.reason}") from None
    have = {c.name: c for c in cameras}
    missing = [name for name in footage.names if name not in have]
    wrong = [name for name, size in zip(footage.names, footage.sizes, strict=True)
             if name in have and (have[name].width, have[name].height) != size]
    if missing or wrong:
        calibrated = ", ".join(f"{c.name} ({c.width} x {c.height})" for c in cameras)
        filmed = ", ".join(f"{n} ({w} x {h})" for n, (w, h) in zip(footage.names, footage.sizes,
                                                                    strict=True))
        raise UsageError(f"--calibration {args.calibration}: calibrates cameras {calibrated}, "
                         f"but the footage has {filmed}")
    ordered = tuple(have[name] for name in footage.names)
    if args.out is None:
        _publish(args, domain, footage, ordered, [])
        return 0
    out = Path(args.out)
    with atomic_directory(out, force=args.force) as tmp:
        if args.publish:
            from testbed.cameras.replay import LocalizedFootage

            frames: list = []
            published = _publish(args, domain, footage, ordered, frames)
            result = LocalizedFootage.of(frames)
        else:
            from testbed.cameras.replay import localize_footage

            published = None
            result = localize_footage(footage, ordered, progress=not args.quiet)
        summary = _write_poses(tmp, args, footage, result, time.perf_counter() - start,
                               _cpu_seconds() - cpu_start, published)
    paced = f", published at the {published} clock's pace" if published else ""
    print(f"poses {out / 'poses.csv'} and poses.npz: {len(result.t)} frames, "
          f"{footage.robots} robots, {100 * summary['fresh_fraction']:.1f}% seen, "
          f"{summary['realtime_factor']:.1f}x real time ({summary['cpu_realtime_factor']:.1f}x "
          f"per CPU second{paced})")
    return 0


def _publish(args, domain: int, footage, cameras, frames: list) -> str:
    """The footage's fixes on the ROS 2 bus (docs/hardware.md "The camera network from
    footage"), each frame appended to ``frames`` once published; the clock it kept."""
    from testbed.cameras.replay import localized_frames
    from testbed.transport.camera_node import publish_frames
    from testbed.transport.settings import Ros2Settings

    clock = args.clock or "realtime"
    stats = publish_frames(localized_frames(footage, cameras, progress=not args.quiet),
                           footage.robots, domain, clock, Ros2Settings.startup_timeout,
                           frames.append)
    late = np.array(stats.lateness)
    print(f"published {stats.poses} poses of {stats.frames} frames on /robot_<i>/pose "
          f"(domain {domain}, clock {clock}): {stats.frames / max(stats.wall_seconds, 1e-9):.1f} "
          f"frames/s, {stats.cpu_seconds:.2f} s CPU"
          + (f", late p99 {1e3 * np.percentile(late, 99):.2f} ms, max "
             f"{1e3 * late.max():.2f} ms" if clock == "realtime" and late.size else ""))
    return clock


def _write_poses(tmp: Path, args, footage, result, seconds: float, cpu_seconds: float,
                 published: str | None) -> dict:
    """poses.npz, poses.csv and summary.json of ``result`` into ``tmp``; the summary. Its speed
    is the command's, reading to writing: with ``published`` (the clock of ``--publish``) it
    includes the wait for readers and, in real time, the footage's own pace."""
    np.savez_compressed(tmp / "poses.npz", t=result.t, xy=result.pose[..., :2],
                        heading=result.pose[..., 2], fresh=result.fresh, views=result.views)
    with open(tmp / "poses.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_HEADER)
        for k, t in enumerate(result.t):
            for i in range(footage.robots):
                if np.isfinite(result.pose[k, i, 0]):
                    writer.writerow([f"{t:.6f}", i, *(f"{v:.6f}" for v in result.pose[k, i]),
                                     int(result.fresh[k, i]), int(result.views[k, i])])
    span = float(result.t[-1] - result.t[0]) + (float(np.median(np.diff(result.t)))
                                                if len(result.t) > 1 else 0.0)
    summary = {"footage": str(args.frames), "calibration": str(args.calibration),
               "frames": len(result.t), "robots": footage.robots,
               "fresh_fraction": float(result.fresh.mean()), "footage_seconds": span,
               "wall_seconds": seconds, "realtime_factor": span / seconds,
               "cpu_seconds": cpu_seconds, "cpu_realtime_factor": span / cpu_seconds,
               "published": published}
    write_json(tmp / "summary.json", summary)
    return summary


def _study(args) -> int:
    from testbed.studies.calibration_study import VIEWS, run_calibration_study

    if args.duration is not None and not args.duration > 0:
        raise UsageError(f"--duration {args.duration}: must be > 0 s")
    try:
        views = tuple(int(v) for v in args.views.split(",")) if args.views else VIEWS
    except ValueError:
        raise UsageError(f"--views {args.views!r}: a comma-separated list of view counts, "
                         "e.g. 8,12,30") from None
    if not views or min(views) < 1:
        raise UsageError(f"--views {args.views!r}: each count must be >= 1")
    out = Path(args.out)
    rows = run_calibration_study(out, args.scenario, args.duration, views,
                                 progress=not args.quiet, force=args.force)
    return print_study(out, len(rows))


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="calibrate a scenario's cameras from ChArUco board views")
    p.add_argument("scenario", help="a shipped scenario name or a TOML file")
    p.add_argument("--out", type=out_path, required=True, help="output directory")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--images", help="a folder of real board images (CAMERA/held/*.png, "
                   "CAMERA/floor/PLACE.png, survey.json) instead of rendered views")
    p.add_argument("--views", type=int, default=DEFAULT_VIEWS,
                   help=f"rendered views of the held board per camera (default {DEFAULT_VIEWS})")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario field by dotted key")
    p.set_defaults(func=_calibrate)

    p = sub.add_parser("localize", help="localize the robots in recorded camera footage")
    p.add_argument("frames", help="a video with its .json sidecar (testbed run --footage) or a "
                   "folder of images with footage.json")
    p.add_argument("--calibration", required=True,
                   help="the cameras' calibration.json (testbed calibrate)")
    p.add_argument("--out", type=out_path,
                   help="output directory (poses.csv, poses.npz, summary.json); needed unless "
                        "--publish")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--publish", action="store_true",
                   help="publish each frame's fixes as /robot_<i>/pose on the ROS 2 bus, the "
                        "camera network's localizer (docs/hardware.md)")
    p.add_argument("--clock", choices=CLOCKS,
                   help="with --publish: realtime, the footage's pace (the default), or "
                        "lockstep, each frame once every reader has acknowledged the last")
    p.add_argument("--domain", metavar="ID", help=DOMAIN_HELP)
    p.set_defaults(func=_localize)

    p = sub.add_parser("calibration-study",
                       help="tracking vs calibration quality (views, lens, mounting)")
    p.add_argument("--scenario", default="arena-star", help="scenario to study")
    p.add_argument("--out", type=out_path, default="runs/calibration-study",
                   help="output directory")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--duration", type=float, help="override each run's duration (s)")
    p.add_argument("--views", help="comma-separated board views per camera of the "
                   "calibrations (default 8,12,20,30)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_study)
