"""``testbed scenarios``, ``testbed run`` and ``testbed demo``."""

from __future__ import annotations

import time
import tomllib
from contextlib import nullcontext
from pathlib import Path

from testbed.commands import FORCE_HELP, add_format_option, out_path
from testbed.commands.ros2 import DOMAIN_HELP
from testbed.errors import UsageError
from testbed.report import write_report
from testbed.run.pool import cores
from testbed.run.recorder import unique_directory
from testbed.run.rundir import default_out, execute
from testbed.settings.scenario import load_scenario, shipped_scenarios
from testbed.settings.seeds import SEEDS_HELP, parse_seeds

DEMO_SCENARIO = "arena-star"


def _scenarios(args) -> int:
    for name, path in sorted(shipped_scenarios().items()):
        data = tomllib.loads(path.read_text())
        print(f"{name:22s} {data.get('backend', 'kinematic'):10s} {data.get('description', '')}")
    return 0


def _outcome(summary: dict) -> str:
    """A run's verdict (``summary.json``'s, ``testbed.scoring.verdict``), its straddle, then its
    status and faults: the line a command prints for each run."""
    found, fraction = summary["verdict"], summary["metrics"]["straddle_fraction"]
    straddle = "" if fraction is None else f" ({100 * fraction:.1f}% straddle)"
    return (f"{found['label']}{straddle}; status {summary['status']}, "
            f"{len(summary['faults'])} fault(s)")


def _report(out: Path, summary: dict) -> None:
    m = summary["metrics"]
    print(f"run directory: {out}")
    print(f"  {_outcome(summary)}, {summary['simulated_seconds']:g} simulated s at "
          f"{summary['realtime_factor']:.0f}x real time")
    if m["straddle_fraction"] is not None:
        ran = "" if m["valid_fraction"] == 1.0 else \
            f" of the {100 * m['valid_fraction']:.1f}% of the planned periods it ran"
        print(f"  straddle {100 * m['straddle_fraction']:.1f}%{ran}, C error mean "
              f"{m['c_error_mean']:.4g} ({m['c_error_mean_dmin']:.3f} d_min), p95 "
              f"{m['c_error_p95']:.4g}, first loss t = {m['first_straddle_loss_t']}")
    print(f"  summary: {out / 'summary.json'}")
    print(f"  figure:  {out / 'trajectories.png'}")


def _out(args, scn):
    """``--out`` as given, or a new default name (``unique_directory``) for the block."""
    return nullcontext(Path(args.out)) if args.out else unique_directory(default_out(scn))


def _run_seeds(args) -> int:
    """``--seeds``: one process, the batch engine, one directory (``testbed.run.batch``)."""
    from testbed.run.batch import execute_batch

    if args.seed is not None or args.video or args.footage:
        raise UsageError("--seeds runs a batch: it takes neither --seed nor --video nor "
                         "--footage")
    scns = [load_scenario(args.scenario, args.set or [], seed)
            for seed in parse_seeds(args.seeds)]
    named = args.seeds.replace(":", "-").replace(",", "_").replace(" ", "")
    base = Path("runs") / f"{scns[0].name}-seeds{named}-{time.strftime('%Y%m%d-%H%M%S')}"
    with nullcontext(Path(args.out)) if args.out else unique_directory(base) as out:
        summaries = execute_batch(scns, out, progress=not args.quiet, force=args.force,
                                  figures=args.figures, workers=cores())
    print(f"batch directory: {out} ({len(summaries)} runs, one per seed)")
    for scn, summary in zip(scns, summaries, strict=True):
        print(f"  seed {scn.seed}: {_outcome(summary)}")
    print(f"  results: {out / 'results.csv'}")
    if not args.no_report:  # the batch's index page and each seed's page, after the batch
        print(f"  report:  {write_report(out, progress=not args.quiet, workers=cores())}")
    if not args.figures:
        print(f"  figures: each seed's trajectories.png with `testbed report {out} --figures`")
    return 0


TRANSPORT_OPTIONS = ("clock", "domain", "nodes", "mcap", "priority")
"""The ``testbed run`` options that only some transports take (``TransportSpec.options``)."""


def _transport(args):
    """The ``--transport`` spec of a run and its settings; UsageError for an option its
    transport does not take (``testbed.transport.transports``)."""
    from testbed.transport.transports import TRANSPORTS

    spec = TRANSPORTS.get(args.transport)
    given = {o: getattr(args, o) for o in TRANSPORT_OPTIONS if getattr(args, o) not in
             (None, False)}
    refused = [o for o in given if o not in spec.options]
    if refused:
        takers = " or ".join(s.name for s in TRANSPORTS.specs() if refused[0] in s.options)
        raise UsageError(f"{', '.join('--' + o for o in refused)} need --transport {takers}")
    if (args.seeds is not None and not spec.seeds) or (args.video and not spec.video):
        raise UsageError(f"--transport {spec.name} runs one seed: it takes "
                         f"{'neither --seeds nor --video' if not spec.video else 'no --seeds'}")
    launch = (args.scenario, *(f"--set={s}" for s in args.set or []),
              *(() if args.seed is None else (f"--seed={args.seed}",)))
    return spec, spec.configure(launch, **given)


def _run(args) -> int:
    spec, settings = _transport(args)
    if args.seeds is not None:
        return _run_seeds(args)
    from testbed.transport.execute import execute_over

    scn = load_scenario(args.scenario, args.set or [], args.seed)
    with _out(args, scn) as out:
        summary = execute_over(scn, out, spec.name, settings, progress=not args.quiet,
                               force=args.force, video=args.video, footage=args.footage,
                               mcap=args.mcap)
    _report(out, summary)
    if "transport" in summary:
        _report_transport(summary["transport"])
    if args.mcap:
        print(f"  bag:     {out / 'run.mcap'}")
    if args.video:
        print(f"  video:   {out / 'video.mp4'}")
    if args.footage:
        print(f"  footage: {out / 'footage.mkv'} (time stamps in footage.json)")
    if not args.no_report:
        print(f"  report:  {write_report(out)}")
    return 0


def _report_transport(found: dict) -> None:
    ms = {k: "-" if found[k] is None else f"{1e3 * found[k]:.2f}"
          for k in ("latency_p50", "latency_p99", "jitter_p99")}
    print(f"  ros2 ({found['clock']}, domain {found['domain']}): command latency p50 "
          f"{ms['latency_p50']} ms, p99 {ms['latency_p99']} ms; jitter p99 {ms['jitter_p99']} "
          f"ms; {found['deadline_misses']} deadline(s) missed; nodes lost "
          f"{found['nodes_lost'] or 'none'}")


def _demo(args) -> int:
    scn = load_scenario(DEMO_SCENARIO)
    with _out(args, scn) as out:
        summary = execute(scn, out, progress=True, force=args.force)
    _report(out, summary)
    print(f"  report:  {write_report(out)}")
    return 0


def _reproduce(args) -> int:
    from testbed.studies.reproduce import reproduce

    seeds = {"seeds": parse_seeds(args.seeds)} if args.seeds else {}
    if args.heldout_seeds is not None:
        seeds["heldout_seeds"] = () if args.heldout_seeds == "none" else \
            parse_seeds(args.heldout_seeds, "--heldout-seeds")
    out = reproduce(Path(args.out), progress=not args.quiet, force=args.force, **seeds)
    print(f"figures and report.md in {out}")
    print((out / "report.md").read_text())
    print(f"report: {write_report(out, progress=not args.quiet)}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("scenarios", help="list the shipped scenarios")
    p.set_defaults(func=_scenarios)

    p = sub.add_parser("run", help="run a scenario and write its run directory")
    p.add_argument("scenario", help="a shipped scenario name or a TOML file")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario field by dotted key, e.g. strategy.d_min=0.4")
    p.add_argument("--seed", type=int, help="replace the scenario's seed")
    p.add_argument("--seeds", metavar="SEEDS",
                   help=f"run a batch of seeds in one process, {SEEDS_HELP}: a run directory "
                        "per seed and results.csv in --out")
    p.add_argument("--out", type=out_path, help="run directory (default runs/NAME-seedN-TIME)")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--video", action="store_true",
                   help="also write video.mp4 (camera mosaic, or a top-down map)")
    p.add_argument("--footage", action="store_true",
                   help="also write footage.mkv and footage.json: the frames a rendered "
                        "localizer mode searched, lossless, with their time stamps "
                        "(testbed localize reads them)")
    p.add_argument("--no-report", action="store_true",
                   help="do not write report.html (testbed report DIR writes it later)")
    p.add_argument("--figures", action="store_true",
                   help="with --seeds, also draw each seed's trajectories.png (a run alone "
                        "always has it; testbed report DIR --figures draws them later)")
    p.add_argument("--transport", default="inprocess", metavar="NAME",
                   help="how the world reaches the onboard software: inprocess (default) or "
                        "ros2, one node process per robot over DDS (docs/hardware.md)")
    p.add_argument("--clock", choices=("lockstep", "realtime"),
                   help="ros2: the world waits for every node each period (lockstep, default) "
                        "or the wall clock drives (realtime)")
    p.add_argument("--domain", metavar="ID", help=f"ros2: {DOMAIN_HELP}")
    p.add_argument("--nodes", choices=("spawn", "external"),
                   help="ros2: start one node per robot (spawn, default) or wait for nodes "
                        "started by hand with `testbed node` (external)")
    p.add_argument("--mcap", action="store_true",
                   help="also write run.mcap, the run as a ROS 2 bag (docs/hardware.md)")
    p.add_argument("--priority", metavar="1-99",
                   help="ros2: the world and the nodes it starts at this real-time priority "
                        "(SCHED_FIFO) if the OS permits it, else normal scheduling, said in "
                        "summary.json (docs/hardware.md)")
    add_format_option(p)
    p.set_defaults(func=_run)

    p = sub.add_parser("reproduce", help="regenerate the paper's figures and report.md")
    p.add_argument("--out", type=out_path, default="runs/reproduce", help="output directory")
    p.add_argument("--seeds", metavar="SEEDS",
                   help=f"seeds of each row of report.md's table, {SEEDS_HELP} (default: "
                        "seeds 0-9); the figures are seed 0 as shipped")
    p.add_argument("--heldout-seeds", metavar="SEEDS",
                   help=f"seeds of report.md's held-out table, {SEEDS_HELP} (default: seeds "
                        "0-4), or none")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    add_format_option(p)
    p.set_defaults(func=_reproduce)

    p = sub.add_parser("demo", help=f"run the default scenario ({DEMO_SCENARIO})")
    p.add_argument("--out", type=out_path, help="run directory (default runs/NAME-seedN-TIME)")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.set_defaults(func=_demo)
