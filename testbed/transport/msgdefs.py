"""The ROS 2 message definitions (``.msg`` text) of the bag's schemas, each with its
dependencies as ``ros2 bag`` writes them (docs/hardware.md "The bag"). The standard ones are
those of ROS 2 Humble; ``lcs_testbed_msgs`` are the team's own, field for field the types of
``testbed.transport.messages``."""

__all__ = ["MSGDEFS"]

_SEP = "=" * 80 + "\n"

_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_POINT = "float64 x\nfloat64 y\nfloat64 z\n"
_QUATERNION = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
_POSE = "Point position\nQuaternion orientation\n"
_VECTOR3 = "float64 x\nfloat64 y\nfloat64 z\n"
_COLOR = "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n"
_DURATION = "int32 sec\nuint32 nanosec\n"

_DEPS = {
    "builtin_interfaces/Time": _TIME,
    "builtin_interfaces/Duration": _DURATION,
    "std_msgs/Header": _HEADER,
    "std_msgs/ColorRGBA": _COLOR,
    "geometry_msgs/Point": _POINT,
    "geometry_msgs/Quaternion": _QUATERNION,
    "geometry_msgs/Pose": _POSE,
    "geometry_msgs/Vector3": _VECTOR3,
}


def _with(main: str, *deps: str) -> str:
    return main + "".join(f"{_SEP}MSG: {name}\n{_DEPS[name]}" for name in deps)


_MARKER = """int32 ARROW=0
int32 CUBE=1
int32 SPHERE=2
int32 CYLINDER=3
int32 LINE_STRIP=4
int32 LINE_LIST=5
int32 CUBE_LIST=6
int32 SPHERE_LIST=7
int32 POINTS=8
int32 TEXT_VIEW_FACING=9
int32 MESH_RESOURCE=10
int32 TRIANGLE_LIST=11
int32 ADD=0
int32 MODIFY=0
int32 DELETE=2
int32 DELETEALL=3
std_msgs/Header header
string ns
int32 id
int32 type
int32 action
geometry_msgs/Pose pose
geometry_msgs/Vector3 scale
std_msgs/ColorRGBA color
builtin_interfaces/Duration lifetime
bool frame_locked
geometry_msgs/Point[] points
std_msgs/ColorRGBA[] colors
string text
string mesh_resource
bool mesh_use_embedded_materials
"""

MSGDEFS = {
    "rosgraph_msgs/msg/Clock": _with("builtin_interfaces/Time clock\n",
                                     "builtin_interfaces/Time"),
    "geometry_msgs/msg/PoseStamped": _with(
        "std_msgs/Header header\nPose pose\n", "std_msgs/Header", "builtin_interfaces/Time",
        "geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion"),
    "geometry_msgs/msg/Vector3Stamped": _with(
        "std_msgs/Header header\nVector3 vector\n", "std_msgs/Header",
        "builtin_interfaces/Time", "geometry_msgs/Vector3"),
    "sensor_msgs/msg/CompressedImage": _with(
        "std_msgs/Header header\nstring format\nuint8[] data\n", "std_msgs/Header",
        "builtin_interfaces/Time"),
    "visualization_msgs/msg/Marker": _with(
        _MARKER, "std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Pose",
        "geometry_msgs/Point", "geometry_msgs/Quaternion", "geometry_msgs/Vector3",
        "std_msgs/ColorRGBA", "builtin_interfaces/Duration"),
    "lcs_testbed_msgs/msg/TeamInput": _with(
        "std_msgs/Header header\nuint32 period\nfloat64 t\nuint16[] robot\nfloat64[] stamp\n"
        "float64[] x\nfloat64[] y\nfloat64[] u\nfloat64[] v\nuint16[] lost\nbool stop\n",
        "std_msgs/Header", "builtin_interfaces/Time"),
    "lcs_testbed_msgs/msg/RobotCommand": _with(
        "std_msgs/Header header\nuint32 period\nuint16 robot\nfloat64 speed\nfloat64 heading\n"
        "int8 mode\nbool saturated\nfloat64[] team_speed\nfloat64[] team_heading\n"
        "int8[] team_mode\nbool[] team_saturated\ngeometry_msgs/Point estimate\n",
        "std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Point"),
    "lcs_testbed_msgs/msg/Fault": _with(
        "std_msgs/Header header\nfloat64 t\nint32 robot\nstring kind\nstring detail\n",
        "std_msgs/Header", "builtin_interfaces/Time"),
}
"""The definition of every type the bag holds, by its ROS 2 name."""
