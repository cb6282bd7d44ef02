"""``testbed node`` (one robot's onboard node on the bus), ``testbed base-station`` (the lab's
base station on the bus), ``testbed driver`` (a robot's wheels on the bus) and ``testbed score``
(a recorded bag scored against its scenario's truth); docs/hardware.md."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from testbed.commands import FORCE_HELP, out_path
from testbed.errors import UsageError
from testbed.settings.scenario import load_scenario
from testbed.transport.settings import IDLE_TIMEOUT, Ros2Settings

DOMAIN_HELP = "the DDS domain, ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else 0)"
PRIORITY_HELP = ("run at this real-time priority (SCHED_FIFO) if the OS permits it (root or "
                 "CAP_SYS_NICE), else normal scheduling, said in the log (docs/hardware.md)")


def _node(args) -> int:
    from testbed.transport.node import serve  # cyclonedds only for this command
    from testbed.transport.transports import domain_id, priority_of

    scn = load_scenario(args.scenario, args.set or [], args.seed)
    return serve(scn, args.robot, domain_id(args.domain), args.idle_timeout,
                 priority_of(args.priority))


def _epoch(text: str) -> float | None:
    """``--epoch``: seconds on the localizer's clock, or ``first`` (None: the first pose's)."""
    if text == "first":
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise UsageError(f"--epoch {text!r}: a time in seconds, or 'first'")
    return value


def _base_station(args) -> int:
    from testbed.transport.base_station import BaseStation  # cyclonedds only for this command
    from testbed.transport.transports import domain_id

    epoch = _epoch(args.epoch)
    scn = load_scenario(args.scenario, args.set or [], args.seed)
    domain = domain_id(args.domain)
    stats = BaseStation(scn, domain, args.lost_after, epoch).run()
    latency, jitter = np.array(stats.latency), np.array(stats.jitter)
    flow = np.array(stats.flow_latency)

    def ms(values: np.ndarray, q: float) -> str:
        return f"{1e3 * np.percentile(values, q):.2f}" if values.size else "-"

    print(f"base station {scn.name} (domain {domain}): {stats.periods} periods, "
          f"{stats.poses} poses; pose -> flow p50 {ms(flow, 50)} ms, p99 {ms(flow, 99)} ms; "
          f"pose -> team input p50 {ms(latency, 50)} ms, p99 {ms(latency, 99)} ms, max "
          f"{ms(latency, 100)} ms; jitter p99 {ms(jitter, 99)} ms; "
          f"CPU {1e3 * stats.cpu_seconds / max(stats.periods, 1):.2f} ms a period; robots lost "
          f"{stats.lost or 'none'}")
    return 0


def _driver(args) -> int:
    from testbed.sim.settings import ArenaSettings
    from testbed.transport.driver import drive_robot  # cyclonedds only for this command
    from testbed.transport.transports import domain_id

    scn = load_scenario(args.scenario, args.set or [], args.seed)
    rate = args.rate if args.rate is not None else getattr(
        scn.backend_settings, "drive_rate", ArenaSettings.drive_rate)
    return drive_robot(scn, args.robot, domain_id(args.domain), rate, args.idle_timeout)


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


def _add_scenario_options(p, who: str, whose: str) -> None:
    """The scenario as ``who`` runs it (the world, the robots): its name, ``--set`` and
    ``--seed`` (``whose``, the same), and the DDS ``--domain``."""
    p.add_argument("scenario", help=f"the scenario {who} (shipped name or TOML file)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help=f"{whose} --set overrides, the same")
    p.add_argument("--seed", type=int, help=f"{whose} --seed, the same")
    p.add_argument("--domain", metavar="ID", help=DOMAIN_HELP)


def register(sub) -> None:
    p = sub.add_parser("node", help="run one robot's onboard node on the ROS 2 bus")
    p.add_argument("robot", type=int, metavar="ROBOT_ID",
                   help="the robot, counted over all teams from 0")
    _add_scenario_options(p, "the world runs", "the world's")
    p.add_argument("--idle-timeout", type=float, default=IDLE_TIMEOUT, metavar="SECONDS",
                   help="stop when the world has been silent this long after its first period "
                        f"(default {IDLE_TIMEOUT:g})")
    p.add_argument("--priority", metavar="1-99", help=PRIORITY_HELP)
    p.set_defaults(func=_node)

    p = sub.add_parser("base-station", help="the lab's base station on the ROS 2 bus: poses in, "
                       "the virtual current and each team's input out")
    _add_scenario_options(p, "the robots run", "the nodes'")
    p.add_argument("--lost-after", type=float, default=Ros2Settings.node_timeout,
                   metavar="SECONDS", help="a robot without a pose this long is lost (default "
                                           f"{Ros2Settings.node_timeout:g})")
    p.add_argument("--epoch", default="0", metavar="SECONDS|first",
                   help="the localizer's time stamp of the run's t = 0: 0 (the default: the "
                        "stamps are the run's time, as footage's are) or 'first' (the first "
                        "pose's)")
    p.set_defaults(func=_base_station)

    p = sub.add_parser("driver", help="one robot's driver on the ROS 2 bus: its command and "
                       "virtual current in, wheel speeds out")
    p.add_argument("robot", type=int, metavar="ROBOT_ID",
                   help="the robot, counted over all teams from 0")
    _add_scenario_options(p, "the robots run", "the nodes'")
    p.add_argument("--rate", type=float, metavar="HZ",
                   help="wheel speeds a second (default: the scenario's arena drive_rate, else "
                        "60)")
    p.add_argument("--idle-timeout", type=float, default=Ros2Settings.node_timeout,
                   metavar="SECONDS",
                   help="stop the wheels and exit when no command has come this long after "
                        f"the first (default {Ros2Settings.node_timeout:g}, the world's "
                        "node_timeout)")
    p.set_defaults(func=_driver)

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
