"""``testbed node`` (one robot's onboard node on the bus) and ``testbed score`` (a recorded bag
scored against its scenario's truth); docs/hardware.md."""

from __future__ import annotations

from pathlib import Path

from testbed.commands import FORCE_HELP, out_path
from testbed.settings.scenario import load_scenario
from testbed.transport.settings import IDLE_TIMEOUT

DOMAIN_HELP = "the DDS domain, ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else 0)"
PRIORITY_HELP = ("run at this real-time priority (SCHED_FIFO) if the OS permits it (root or "
                 "CAP_SYS_NICE), else normal scheduling, said in the log (docs/hardware.md)")


def _node(args) -> int:
    from testbed.transport.node import serve  # cyclonedds only for this command
    from testbed.transport.transports import domain_id, priority_of

    scn = load_scenario(args.scenario, args.set or [], args.seed)
    return serve(scn, args.robot, domain_id(args.domain), args.idle_timeout,
                 priority_of(args.priority))


def _score(args) -> int:
    from testbed.transport.bag import score_bag

    scn = load_scenario(args.scenario, args.set or [], args.seed)
    out = Path(args.out) if args.out else Path(args.bag).with_suffix("").with_name(
        Path(args.bag).stem + "-scored")
    summary = score_bag(Path(args.bag), scn, out, force=args.force)
    m = summary["metrics"]
    print(f"scored {args.bag} against {scn.name}: {summary['verdict']['label']}")
    if m["straddle_fraction"] is not None:
        print(f"  straddle {100 * m['straddle_fraction']:.1f}%, C error mean "
              f"{m['c_error_mean']:.4g} ({m['c_error_mean_dmin']:.3f} d_min)")
    print(f"  summary: {out / 'summary.json'}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("node", help="run one robot's onboard node on the ROS 2 bus")
    p.add_argument("robot", type=int, metavar="ROBOT_ID",
                   help="the robot, counted over all teams from 0")
    p.add_argument("scenario", help="the scenario the world runs (shipped name or TOML file)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="the world's --set overrides, the same")
    p.add_argument("--seed", type=int, help="the world's --seed, the same")
    p.add_argument("--domain", metavar="ID", help=DOMAIN_HELP)
    p.add_argument("--idle-timeout", type=float, default=IDLE_TIMEOUT, metavar="SECONDS",
                   help="stop when the world has been silent this long after its first period "
                        f"(default {IDLE_TIMEOUT:g})")
    p.add_argument("--priority", metavar="1-99", help=PRIORITY_HELP)
    p.set_defaults(func=_node)

    p = sub.add_parser("score", help="score a recorded ROS 2 bag (run.mcap) against a "
                                     "scenario's truth")
    p.add_argument("bag", help="the bag: an MCAP file with the topics of docs/hardware.md")
    p.add_argument("--scenario", required=True, help="the scenario the bag was recorded in")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="its --set overrides")
    p.add_argument("--seed", type=int, help="its --seed")
    p.add_argument("--out", type=out_path,
                   help="directory of the summary (default: BAG's name with -scored)")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.set_defaults(func=_score)
