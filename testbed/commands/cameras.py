"""``testbed frames``, ``testbed video`` and ``testbed localization-study`` (docs/cameras.md)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from testbed.cameras.localizer_modes import LOCALIZERS
from testbed.commands import FORCE_HELP, out_path, print_study
from testbed.errors import UsageError, placed
from testbed.run.recorder import atomic_directory, atomic_file
from testbed.settings.scenario import load_scenario


def _frames(args) -> int:
    if not (math.isfinite(args.t) and args.t >= 0):
        raise UsageError(f"--t {args.t}: must be a finite time >= 0 s")
    scn = load_scenario(args.scenario, list(args.set or []))
    if args.t > scn.duration:
        raise UsageError(f"--t {args.t:g}: beyond the scenario's duration ({scn.duration:g} s)")
    if args.t > 0:
        scn = dataclasses.replace(scn, duration=args.t)

    import cv2  # the renderers (cv2, pybullet) only once the input is known to be good

    from testbed.cameras import camera_setup, make_renderer, rendered_modes
    from testbed.run.runner import run_world
    from testbed.run.world import build_world

    renderer_mode = args.renderer or (scn.localizer.mode if scn.localizer.mode in
                                      rendered_modes() else "planar")
    with placed(scn.origin):
        setup = camera_setup(scn.cameras)
    out = Path(args.out or f"frames/{scn.name}-t{args.t:g}")
    written = []
    with atomic_directory(out, force=args.force) as tmp:
        with build_world(scn) as world:
            if args.t > 0:
                run_world(world)
                poses, t = world.simulator.poses(), world.simulator.t
            else:
                poses, t = world.initial_poses, 0.0
        renderer = make_renderer(renderer_mode, setup, len(poses),
                                 np.random.default_rng(scn.seed))
        try:
            for k, camera in enumerate(setup.cameras):
                image = renderer.render(k, poses)
                name = f"{camera.name}.png"
                cv2.imwrite(str(tmp / name), image[..., ::-1] if image.ndim == 3 else image)
                written.append(f"{out / name}  ({camera.width} x {camera.height}, "
                               f"{renderer_mode}, t = {t:g} s)")
        finally:
            renderer.close()
    print("\n".join(written))
    return 0


def _video(args) -> int:
    from testbed.groundtruth.truth import TruthRecord
    from testbed.report import refresh_run_page
    from testbed.run.rundir import read_run_roles, read_run_scenario, write_run_video

    run = Path(args.run)
    needed = ("run.npz", "scenario.toml", "summary.json", "truth.npz")
    if not all((run / name).is_file() for name in needed):
        raise UsageError(f"{run}: not a run directory (needs {', '.join(needed)})")
    scn = read_run_scenario(run)
    with np.load(run / "run.npz") as npz:
        series = {key: npz[key] for key in npz.files}
    out = Path(args.out) if args.out else run / "video.mp4"
    roles = read_run_roles(run)
    with atomic_file(out) as tmp:
        try:
            write_run_video(tmp, scn, series, roles, TruthRecord.load(run / "truth.npz"),
                            view=args.view, progress=not args.quiet)
        except ValueError as err:
            raise UsageError(str(err)) from None
    print(f"video: {out} ({len(series['t'])} frames)")
    if out.resolve().parent == run.resolve() and (page := refresh_run_page(run)):
        print(f"report: {page}")
    return 0


def _study(args) -> int:
    from testbed.studies.localization_study import default_cases, run_study

    known = LOCALIZERS.names()
    modes = tuple(m.strip() for m in args.modes.split(",")) if args.modes else known
    unknown = sorted(set(modes) - set(known))
    if unknown:
        raise UsageError(f"--modes: {unknown[0]!r} is not one of {', '.join(known)}")
    if args.duration is not None and not args.duration > 0:
        raise UsageError(f"--duration {args.duration}: must be > 0 s")
    out = Path(args.out)
    rows = run_study(out, args.scenario, default_cases(modes), args.duration,
                     progress=not args.quiet, force=args.force)
    return print_study(out, len(rows))


def register(sub) -> None:
    p = sub.add_parser("frames", help="write one PNG per camera of a scenario at time T")
    p.add_argument("scenario", help="a shipped scenario name or a TOML file")
    p.add_argument("--t", type=float, required=True,
                   help="time (s) in [0, the scenario's duration]: the run is simulated to T")
    p.add_argument("--out", type=out_path, help="output directory (default frames/NAME-tT)")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--renderer", choices=("planar", "pybullet"),
                   help="default: the scenario's rendered mode, else planar")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario field by dotted key")
    p.set_defaults(func=_frames)

    p = sub.add_parser("video", help="write the MP4 of a run directory")
    p.add_argument("run", help="a run directory written by 'testbed run'")
    p.add_argument("--view", default="auto",
                   help="mosaic (the cameras), topdown (a map) or auto (the mosaic for runs "
                   "localized by cameras)")
    p.add_argument("--out", type=out_path,
                   help="output file (default RUN/video.mp4); an existing file is never "
                        "overwritten")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_video)

    p = sub.add_parser("localization-study",
                       help="tracking vs localizer mode, pixel noise and latency")
    p.add_argument("--scenario", default="arena-star", help="scenario to study")
    p.add_argument("--out", type=out_path, default="runs/localization-study",
                   help="output directory")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--duration", type=float, help="override each run's duration (s)")
    p.add_argument("--modes", help="comma-separated subset of truth,analytic,planar,pybullet")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_study)
