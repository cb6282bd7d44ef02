"""A run as a ROS 2 bag, ``run.mcap``, and a bag scored against a scenario's truth
(docs/hardware.md "The bag").

The bag holds every message of a run over the bus as it crossed the wire (``/clock``, each
robot's ``pose``, ``flow`` and ``command``, each team's ``team_input``), and what only the world
knows, for a viewer and for scoring: each robot's true pose (``/robot_<i>/truth``), each team's
estimate and the true boundary as ``visualization_msgs/msg/Marker``, the cameras' frames where
the run's localizer renders them (``sensor_msgs/msg/CompressedImage``), and the run's faults.
Messages are CDR-encoded with their ROS 2 schemas (``testbed.transport.msgdefs``), logged at the
simulated time, so that Foxglove and ``ros2 bag`` open it.

``score_bag`` reads the positions to score from ``/robot_<i>/truth``, or, in a bag recorded on
the real robots (which has no truth), from the localizer's ``/robot_<i>/pose``; the estimate
from ``/team_<k>/estimate``; each robot's mode from its commands; the robots lost from the team
inputs' ``lost``; and scores them as a run is scored (``testbed.run.rundir.summarize``).
"""

from __future__ import annotations

import re
from collections import defaultdict
from dataclasses import asdict
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer

from robots.team import Mode
from testbed.cameras import camera_setup
from testbed.cameras.localizer_modes import LOCALIZERS
from testbed.errors import UsageError
from testbed.run.recorder import atomic_directory, write_json, write_series
from testbed.run.robot_loss import Disabled
from testbed.run.rundir import summarize
from testbed.run.runner import RunRecord
from testbed.run.world import World, build_world
from testbed.settings.scenario import Scenario
from testbed.sim.base import Fault
from testbed.transport.messages import FRAME, Header, PoseStamped, pose_of, ros_time
from testbed.transport.msgdefs import MSGDEFS

__all__ = ["score_bag", "write_bag"]

_SPHERE, _LINE_STRIP, _DELETEALL = 2, 4, 3


def _ns(t: float) -> int:
    return round(float(t) * 1e9)


def _header(t: float) -> dict:
    return asdict(Header(ros_time(t), FRAME))


def _marker(t: float, ns: str, ident: int, kind: int, *, position=(0.0, 0.0),
            points=(), color=(1.0, 1.0, 1.0), scale=0.05, action=0) -> dict:
    return {"header": _header(t), "ns": ns, "id": ident, "type": kind, "action": action,
            "pose": {"position": {"x": float(position[0]), "y": float(position[1]), "z": 0.0},
                     "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
            "scale": {"x": scale, "y": scale, "z": scale},
            "color": {"r": color[0], "g": color[1], "b": color[2], "a": 1.0},
            "lifetime": {"sec": 0, "nanosec": 0}, "frame_locked": False,
            "points": [{"x": float(x), "y": float(y), "z": 0.0} for x, y in points],
            "colors": [], "text": "", "mesh_resource": "", "mesh_use_embedded_materials": False}


def _world_messages(world: World, series: dict, faults: list[Fault]):
    """(time, topic, type, message dict) of what only the world knows (module docstring)."""
    t = series["t"]
    for k, tk in enumerate(t):
        for i in range(series["true_xy"].shape[1]):
            pose = (*series["true_xy"][k, i], series["true_heading"][k, i])
            yield tk, f"/robot_{i}/truth", "geometry_msgs/msg/PoseStamped", \
                asdict(PoseStamped(Header(ros_time(tk), FRAME), pose_of(pose)))
        for team, xy in enumerate(series["estimate_xy"][k]):
            if np.isfinite(xy).all():
                yield tk, f"/team_{team}/estimate", "visualization_msgs/msg/Marker", \
                    _marker(tk, "estimate", team, _SPHERE, position=xy, color=(1.0, 0.5, 0.0),
                            scale=2 * world.scenario.strategy.team.d_min / 10)
    record = world.truth.record()
    end = t[-1] if len(t) else 0.0
    times = [tr for tr in record.times if tr <= end] or list(record.times[:1])
    for tr in times:
        yield tr, "/truth/boundary", "visualization_msgs/msg/Marker", \
            _marker(tr, "boundary", 0, _LINE_STRIP, action=_DELETEALL)
        for piece, line in enumerate(record.polylines(tr)):
            yield tr, "/truth/boundary", "visualization_msgs/msg/Marker", \
                _marker(tr, "boundary", piece, _LINE_STRIP, points=line, color=(0.2, 0.6, 1.0),
                        scale=0.01)
    yield from _camera_frames(world, series)
    for f in faults:
        yield f.t, "/faults", "lcs_testbed_msgs/msg/Fault", \
            {"header": _header(f.t), "t": float(f.t), "robot": f.robot, "kind": f.kind,
             "detail": f.detail}


def _camera_frames(world: World, series: dict):
    """Each camera's frame of each period (JPEG, ``/cameras/<name>/image/compressed``) where the
    run's localizer renders frames: drawn again from the true poses by the scenario's own
    renderer, as ``--video`` draws them (docs/cameras.md "Frames and video")."""
    scn = world.scenario
    make = LOCALIZERS.get(scn.localizer.mode).renderer
    if make is None:
        return
    import cv2

    setup = camera_setup(scn.cameras)
    renderer = make(setup, series["true_xy"].shape[1], np.random.default_rng(scn.seed))
    names = [re.sub(r"[^A-Za-z0-9_]", "_", camera.name) for camera in setup.cameras]
    try:
        for k, t in enumerate(series["t"]):
            poses = np.column_stack([series["true_xy"][k], series["true_heading"][k]])
            for index, name in enumerate(names):
                frame = renderer.render(index, poses)
                _, jpeg = cv2.imencode(".jpg", frame if frame.ndim == 2 else frame[..., ::-1])
                yield t, f"/cameras/{name}/image/compressed", \
                    "sensor_msgs/msg/CompressedImage", \
                    {"header": asdict(Header(ros_time(t), name)), "format": "jpeg",
                     "data": jpeg.tobytes()}
    finally:
        renderer.close()


def write_bag(path: Path, world: World, record: RunRecord, log) -> None:
    """``run.mcap`` of a run over the bus: ``log`` the bus's messages (``Bus.log``), and the
    world's (module docstring); its metadata ``lcs_testbed`` says the scenario, the seed and the
    run's status."""
    scn = world.scenario
    events = [(t, topic, kind, asdict(msg)) for t, topic, kind, msg in log]
    events += list(_world_messages(world, record.series, record.faults))
    events.sort(key=lambda event: event[0])  # stable: the order each period was sent in
    with open(path, "wb") as fh:
        writer = Writer(fh)
        schemas = {kind: writer.register_msgdef(kind, text) for kind, text in MSGDEFS.items()}
        writer.add_metadata("lcs_testbed", {"scenario": scn.name, "seed": str(scn.seed),
                                            "status": record.status,
                                            "control_period": repr(scn.control_period)})
        for seq, (t, topic, kind, msg) in enumerate(events):
            writer.write_message(topic, schemas[kind], msg, log_time=_ns(t), publish_time=_ns(t),
                                 sequence=seq)
        writer.finish()


def _read(bag: Path) -> tuple[dict[str, list], dict[str, str]]:
    """The bag's messages by topic, (log time ns, message), and its ``lcs_testbed`` metadata;
    UsageError for a file that is not an MCAP bag."""
    by_topic: dict[str, list] = defaultdict(list)
    try:
        with open(bag, "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            meta = next((m.metadata for m in reader.iter_metadata()
                         if m.name == "lcs_testbed"), {})
            for _, channel, message, decoded in reader.iter_decoded_messages():
                by_topic[channel.topic].append((message.log_time, decoded))
    except (OSError, McapError, ValueError) as err:
        raise UsageError(f"{bag}: not a readable MCAP bag ({err})") from None
    return by_topic, meta


def _periods(by_topic: dict[str, list], bag: Path) -> tuple[np.ndarray, np.ndarray]:
    """The periods' times, exact from the team inputs where the bag has them, else the
    clock's; and their log times (ns)."""
    inputs = by_topic.get("/team_0/team_input")
    if inputs:
        return np.array([msg.t for _, msg in inputs]), np.array([ns for ns, _ in inputs])
    clock = by_topic.get("/clock")
    if not clock:
        raise UsageError(f"{bag}: no /clock and no /team_0/team_input: nothing says the "
                         "periods")
    ns = np.array([n for n, _ in clock])
    return ns * 1e-9, ns


def _per_period(messages, log_ns: np.ndarray, shape, fill, value):
    """``value(msg)`` of each message at the period it was logged in (the last period at or
    before its log time), ``fill`` where a period has none."""
    out = np.full((len(log_ns), *shape), fill)
    for ns, msg in messages:
        k = int(np.searchsorted(log_ns, ns, side="right")) - 1
        if k >= 0:
            out[k] = value(msg)
    return out


def _series(by_topic: dict[str, list], n: int, teams: int, bag: Path) -> dict[str, np.ndarray]:
    t, log_ns = _periods(by_topic, bag)

    def xy(msg):
        return msg.pose.position.x, msg.pose.position.y

    def heading(msg):
        q = msg.pose.orientation
        return 2 * np.arctan2(q.z, q.w)

    def robots(leaf, shape, fill, value):
        return np.stack([_per_period(by_topic.get(f"/robot_{i}/{leaf}", []), log_ns, shape,
                                     fill, value) for i in range(n)], axis=1)

    if not any(f"/robot_{i}/pose" in by_topic for i in range(n)):
        raise UsageError(f"{bag}: no /robot_<i>/pose topic for the scenario's {n} robots")
    truth = "truth" if "/robot_0/truth" in by_topic else "pose"
    return {
        "t": t,
        "true_xy": robots(truth, (2,), np.nan, xy),
        "true_heading": robots(truth, (), np.nan, heading),
        "measured_xy": robots("pose", (2,), np.nan, xy),
        "mode": robots("command", (), int(Mode.HOLD), lambda m: m.mode).astype(np.int8),
        "saturated": robots("command", (), False, lambda m: m.saturated).astype(bool),
        "estimate_xy": np.stack([_per_period(
            by_topic.get(f"/team_{k}/estimate", []), log_ns, (2,), np.nan,
            lambda m: (m.pose.position.x, m.pose.position.y)) for k in range(teams)], axis=1),
    }


def _losses(world: World, by_topic: dict[str, list]) -> None:
    """The robots the team inputs say were lost, lost from the first period that says so."""
    for team in range(len(world.strategies)):
        for _, msg in by_topic.get(f"/team_{team}/team_input", []):
            for row in msg.lost:
                strategy = world.strategies[team]
                if not isinstance(strategy, Disabled):
                    strategy = world.strategies[team] = Disabled(strategy, {})
                strategy.at.setdefault(int(row), float(msg.t))


def score_bag(bag: Path, scn: Scenario, out: Path, *, force: bool = False) -> dict:
    """Score ``bag`` against ``scn``'s truth; ``out`` gets ``summary.json`` and ``run.npz`` as a
    run directory has them; returns the summary."""
    by_topic, meta = _read(bag)
    with build_world(scn) as world:
        n, teams = len(world.initial_poses), len(world.strategies)
        series = _series(by_topic, n, teams, bag)
        _losses(world, by_topic)
        faults = [Fault(m.t, m.robot, m.kind, m.detail) for _, m in by_topic.get("/faults", [])]
        record = RunRecord(series, faults, meta.get("status", "completed"), 0.0)
        summary = summarize(world, record)
        summary["bag"] = str(bag)
        with atomic_directory(out, force=force) as tmp:
            write_series(tmp / "run.npz", record.series)
            write_json(tmp / "summary.json", summary)
    return summary
