"""One robot's onboard node on the bus: ``testbed node ROBOT_ID SCENARIO`` (docs/hardware.md
"One node per robot").

The node is the wire around ``robots.team.onboard.OnboardRobot``: it subscribes to its team's
``/team_<k>/team_input`` (``TeamInput``; behind an imperfect radio its own
``/robot_<i>/team_input``, what the radio delivered to it), steps its copy of the team strategy
on it and publishes ``/robot_<i>/command`` (``RobotCommand``), until the world says the run has
ended.
It knows the world only through those topics; the scenario tells it which team strategy it
runs (the settings a robot is flashed with). Robot ids count over all teams, team after team.
"""

from __future__ import annotations

import sys

import numpy as np
from cyclonedds.core import ReadCondition, SampleState, WaitSet
from cyclonedds.util import duration

from robots.team import TeamCommand, TeamObservation
from robots.team.onboard import OnboardRobot
from testbed.errors import UsageError
from testbed.run.world import onboard_team, team_count
from testbed.settings.scenario import Scenario
from testbed.transport.dds import HISTORY, participant, reader, writer
from testbed.transport.messages import (
    FRAME,
    Header,
    Point,
    RobotCommand,
    TeamInput,
    input_topic,
    robot_topic,
    ros_time,
)
from testbed.transport.scheduling import collect_due, raised_priority, settle, unsettle
from testbed.transport.settings import IDLE_TIMEOUT

__all__ = ["onboard_robot", "observation", "command_message", "serve"]


def onboard_robot(scn: Scenario, robot: int) -> OnboardRobot:
    """Robot ``robot`` (over all teams) of ``scn`` with a fresh copy of its team's strategy;
    UsageError for a robot the scenario does not have."""
    n = scn.strategy.team.robots
    total = n * team_count(scn)
    if not 0 <= robot < total:
        raise UsageError(f"robot {robot} is not one of the scenario's {total} robots "
                         f"(0 ... {total - 1})", key="ROBOT_ID")
    return OnboardRobot(onboard_team(scn), robot % n)


def observation(msg: TeamInput) -> TeamObservation:
    """The team's observation in ``msg``, its samples in team order."""
    order = np.argsort(np.asarray(msg.robot), kind="stable")
    return TeamObservation(msg.t, np.column_stack([msg.x, msg.y])[order],
                           np.column_stack([msg.u, msg.v])[order], np.asarray(msg.stamp)[order])


def command_message(msg: TeamInput, robot: int, row: int, cmd: TeamCommand,
                    estimate: np.ndarray) -> RobotCommand:
    """Robot ``robot``'s command (row ``row`` of its copy's ``cmd``) for the period of ``msg``."""
    return RobotCommand(
        Header(ros_time(msg.t), FRAME), msg.period, robot, float(cmd.speed[row]),
        float(cmd.heading[row]), int(cmd.mode[row]), bool(cmd.saturated[row]),
        cmd.speed.tolist(), cmd.heading.tolist(), cmd.mode.tolist(), cmd.saturated.tolist(),
        Point(float(estimate[0]), float(estimate[1]), 0.0))


def serve(scn: Scenario, robot: int, domain: int, idle_timeout: float = IDLE_TIMEOUT,
          priority: int | None = None) -> int:
    """Run robot ``robot``'s node until the world's last period: 0 then, 1 (with a line on
    stderr) when the world has been silent for ``idle_timeout`` seconds after its first period.
    Before the first period it waits for the world as long as it takes. ``priority``: its
    ``SCHED_FIFO`` priority, if permitted (``testbed.transport.scheduling``; a line on stderr
    says which it got)."""
    onboard = onboard_robot(scn, robot)
    with raised_priority(priority) as scheduling:  # before DDS starts its threads: they inherit
        if priority is not None:
            print(f"testbed node: robot {robot}: {scheduling}", file=sys.stderr, flush=True)
        return _serve(onboard, scn, robot, domain, idle_timeout)


def _serve(onboard: OnboardRobot, scn: Scenario, robot: int, domain: int,
           idle_timeout: float) -> int:
    """``serve``'s loop: each period's command written first, the garbage collector's turn
    after it (docs/hardware.md "The latency's tail")."""
    dp = participant(domain)
    inputs = reader(dp, input_topic(scn.radio.perfect, robot, robot // onboard.team.size),
                    TeamInput)
    commands = writer(dp, robot_topic(robot, "command"), RobotCommand)
    waitset = WaitSet(dp)
    waitset.attach(ReadCondition(inputs, SampleState.Any))
    started = False
    settle()
    try:
        while True:
            wait = duration(seconds=idle_timeout) if started else duration(infinite=True)
            if waitset.wait(wait) == 0:
                print(f"testbed node: robot {robot}: no period from the world for "
                      f"{idle_timeout:g} s; stopping", file=sys.stderr, flush=True)
                return 1
            for msg in inputs.take(N=HISTORY):
                if msg.stop:
                    return 0
                started = True
                cmd = onboard.step(observation(msg), list(msg.lost))
                commands.write(command_message(msg, robot, onboard.row, cmd,
                                               onboard.team.estimate))
            collect_due()
    finally:
        unsettle()
