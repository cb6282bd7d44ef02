"""The message set of one control period, as DDS types with ROS 2 names (docs/hardware.md
"Topics and types").

ROS 2 maps a message ``pkg/msg/Name`` to the DDS type ``pkg::msg::dds_::Name_`` and a topic
``/name`` to the DDS topic ``rt/name``; the types below are those, field for field, so that a
ROS 2 system on the same network reads and writes them (CDR encoding). The standard ones
(``std_msgs``, ``builtin_interfaces``, ``geometry_msgs``, ``rosgraph_msgs``) are copies of the ROS
definitions; the team's own, in package ``lcs_testbed_msgs``, carry what no standard message does:
the team's samples as one robot holds them in one period (docs/radio.md: position, flow and the
time each was taken) and one robot's command with its copy of the team's commands. Times the
onboard code computes with travel as float64 seconds (``t``, ``stamp``), so that a run over the
bus is the in-process run bit for bit; every header carries the same time
rounded to nanoseconds for ROS tools.
"""

import math
from dataclasses import dataclass, field

import numpy as np
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int8, int32, sequence, uint16, uint32

from testbed.transport.cdr import fast_cdr

__all__ = ["Clock", "Header", "JointState", "Point", "Pose", "PoseStamped", "Quaternion",
           "RobotCommand", "TeamInput", "Time", "Vector3", "Vector3Stamped", "FRAME", "WHEELS",
           "flow_message", "input_topic", "pose_message", "pose_of", "robot_topic", "ros_time",
           "team_input", "team_topic", "topic", "wheel_message", "yaw_of"]

FRAME = "arena"
"""The ``frame_id`` of every pose: the scenario's world frame (x right, y up, docs/design.md)."""


def topic(name: str) -> str:
    """The DDS topic of the ROS 2 topic ``/name`` (ROS 2's ``rt/`` prefix)."""
    return "rt/" + name.lstrip("/")


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


def ros_time(seconds: float) -> Time:
    """``seconds`` (simulated or wall) as a ROS time, rounded to the nanosecond; a time that is
    not finite (a sample never taken) is time zero."""
    if not math.isfinite(seconds):
        return Time()
    ns = round(seconds * 1e9)
    return Time(ns // 1_000_000_000, ns % 1_000_000_000)


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@fast_cdr
@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time = field(default_factory=Time)


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@fast_cdr
@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@fast_cdr
@dataclass
class Vector3Stamped(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3Stamped_"):
    header: Header = field(default_factory=Header)
    vector: Vector3 = field(default_factory=Vector3)


@fast_cdr
@dataclass
class TeamInput(IdlStruct, typename="lcs_testbed_msgs::msg::dds_::TeamInput_"):
    """What one robot knows at the start of control period ``period`` (time ``t``): the team's
    messages, each teammate's latest sample as the radio delivered it, its own included (always
    fresh): the robot (team index), the time its position was taken (``stamp``), its localized
    position (``x``, ``y``) and the flow it measured there (``u``, ``v``), one array per field
    (docs/radio.md); and the teammates lost so far, in the order they were lost. ``stop``: the
    run has ended."""

    header: Header = field(default_factory=Header)
    period: uint32 = 0
    t: float64 = 0.0
    robot: sequence[uint16] = field(default_factory=list)
    stamp: sequence[float64] = field(default_factory=list)
    x: sequence[float64] = field(default_factory=list)
    y: sequence[float64] = field(default_factory=list)
    u: sequence[float64] = field(default_factory=list)
    v: sequence[float64] = field(default_factory=list)
    lost: sequence[uint16] = field(default_factory=list)
    stop: bool = False


@fast_cdr
@dataclass
class RobotCommand(IdlStruct, typename="lcs_testbed_msgs::msg::dds_::RobotCommand_"):
    """Robot ``robot``'s command for ``period``: through-water speed V and heading theta
    (eq. kinematics), its mode (``robots.team.Mode``) and whether it was cut to the top speed;
    and its copy's commands for the whole team and the team's estimate (P7), from which the
    world takes a lost teammate's row (docs/hardware.md "A node that dies")."""

    header: Header = field(default_factory=Header)
    period: uint32 = 0
    robot: uint16 = 0
    speed: float64 = 0.0
    heading: float64 = 0.0
    mode: int8 = 0
    saturated: bool = False
    team_speed: sequence[float64] = field(default_factory=list)
    team_heading: sequence[float64] = field(default_factory=list)
    team_mode: sequence[int8] = field(default_factory=list)
    team_saturated: sequence[bool] = field(default_factory=list)
    estimate: Point = field(default_factory=Point)


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    """ROS's joint state; the driver's wheel speeds: ``name`` the wheels (``WHEELS``),
    ``velocity`` their speeds in rad/s, positive forward (docs/hardware.md "The robot's
    driver"); no positions or efforts. Its sequence of strings goes through cyclonedds's own
    encoding (``fast_cdr`` has none), at the drive's rate on one robot."""

    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


WHEELS = ["left_wheel", "right_wheel"]
"""The joints of a robot's wheel speeds (``JointState.name``)."""


def wheel_message(t: float, wheels) -> JointState:
    """The ``JointState`` of one robot's wheel speeds (omega_L, omega_R) rad/s at ``t``."""
    return JointState(Header(ros_time(t), FRAME), list(WHEELS), [],
                      [float(wheels[0]), float(wheels[1])], [])


def robot_topic(robot: int, leaf: str) -> str:
    """The DDS topic of robot ``robot``'s ``/robot_<robot>/<leaf>`` (docs/hardware.md)."""
    return topic(f"robot_{robot}/{leaf}")


def team_topic(team: int) -> str:
    """The DDS topic of team ``team``'s ``/team_<team>/team_input``, every robot's of the team
    (docs/hardware.md)."""
    return topic(f"team_{team}/team_input")


def pose_of(pose) -> Pose:
    """The ``Pose`` of an (x, y, theta) pose in the plane: theta about +z."""
    yaw = float(pose[2])
    return Pose(Point(float(pose[0]), float(pose[1]), 0.0),
                Quaternion(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))


def yaw_of(pose: Pose) -> float:
    """The heading theta of a ``Pose`` in the plane (its rotation about +z), as ``pose_of``
    wrote it."""
    q = pose.orientation
    return 2.0 * math.atan2(q.z, q.w)


def pose_message(stamp: float, pose) -> PoseStamped:
    """The ``PoseStamped`` of an (x, y, theta) fix taken at ``stamp`` seconds, frame ``arena``
    (docs/hardware.md "Topics and types")."""
    return PoseStamped(Header(ros_time(stamp), FRAME), pose_of(pose))


def flow_message(stamp: Time, uv) -> Vector3Stamped:
    """The ``Vector3Stamped`` of a flow sample (u, v)."""
    return Vector3Stamped(Header(stamp, FRAME), Vector3(float(uv[0]), float(uv[1])))


def team_input(period: int, t: float, xy, uv, stamp, lost: list[int]) -> TeamInput:
    """The ``TeamInput`` of period ``period`` (time ``t``): the team's samples, one row per
    robot in team order, positions ``xy`` (n, 2), flow ``uv`` (n, 2) and the time each was
    taken (n,), and the team's robots lost so far, in that order; what the world and the base
    station publish alike (docs/hardware.md "Topics and types")."""
    xy, uv, stamp = np.asarray(xy), np.asarray(uv), np.asarray(stamp)
    return TeamInput(Header(ros_time(t), FRAME), period, t, list(range(len(stamp))),
                     stamp.tolist(), xy[:, 0].tolist(), xy[:, 1].tolist(), uv[:, 0].tolist(),
                     uv[:, 1].tolist(), list(lost))


def input_topic(perfect_radio: bool, robot: int, team: int) -> str:
    """The DDS topic of robot ``robot``'s team input: its team's ``/team_<team>/team_input``
    behind the perfect radio (every robot of the team holds the same samples), else its own
    ``/robot_<robot>/team_input``."""
    return team_topic(team) if perfect_radio else robot_topic(robot, "team_input")
