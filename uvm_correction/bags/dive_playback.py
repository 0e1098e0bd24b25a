"""A recorded dive made playable through the node graph: one MCAP bag for ``replay``.

``graph_run --vehicle-bag`` (docs/recorded_dive.md) feeds a user's dive to live ``cmt``, ``ipk``
and ``arm_plant`` on sim time. What ``replay`` plays, on the user's bag's own clock (log times kept):

* the navigation as recorded: every message of the pose topic (and the IMU topic) from
  :data:`GRAPH_LEAD` + 1 s before the program's t = 0 to its end, under the names ``cmt`` takes
  (``odom`` for ``nav_msgs/Odometry``, ``nav/pose`` for ``PoseStamped``, ``gyro/imu`` for the IMU),
  with their stamps, frame ids, covariances and arrival order; the messages are copied field by
  field into ROS 2 messages (a ROS 1 bag's ``seq`` dropped), faulty ones included: ``cmt``'s own
  input checks drop and count them, as on the vehicle;
* the truth for the plant, ``truth/vehicle_pose`` and ``truth/imu`` at :data:`TRUTH_RATE`, from the
  same smoothed poses the offline simulator uses (:mod:`uvm_correction.bags.vehicle_bag`),
  in the z-up frames (``cmt`` converts NED / FRD inputs to them);
* the program, ``fps/target`` at :data:`TARGET_RATE` (P(t) of the scenario, its first point held
  before t = 0) and ``fps/program_start`` (t = 0).

The nodes' frame ids are the navigation's own (``cmt`` checks them): the pose's ``header.frame_id``
is the world frame of every node, the Odometry's ``child_frame_id`` (or the IMU's frame) the body
frame; the truth and the program carry the same ids. :func:`playback_params` writes the params
file with these frames and ``cmt``'s ``vehicle_input``, ``world_convention`` and
``body_convention``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from uvm_correction.bags.vehicle_bag import (
    IMU,
    ODOMETRY,
    POSE_STAMPED,
    VehicleBagError,
    _absolute,
)
from uvm_correction.core.arm.description import quaternion_from_rpy
from uvm_correction.core.rotation import quaternion_from_angles
from uvm_correction.core.runners.scenario import Scenario
from uvm_correction.core.vehicle.sensor_model import GRAVITY, NS_PER_S

GRAPH_LEAD = 3.0
"""[s] played before the program's t = 0: the arm reaches the path's first point and the estimator
settles (the node graph's own runs hold 2 s, fps's ``start_margin``)."""
TRUTH_RATE = 100.0
"""[Hz] truth/vehicle_pose and truth/imu (nav_gyro_sim's ``truth_rate`` in the shipped params)."""
TARGET_RATE = 100.0
"""[Hz] fps/target (fps's ``rate`` in the shipped params)."""
HOLD_AFTER = 0.5
"""[s] played after the program's end (graph_run's own runs record as long)."""
EXACT_COVARIANCE = 1e-12
"""The truth's covariance diagonal: exact (0 would read as "unknown")."""

CMT_TOPICS = {ODOMETRY: "/odom", POSE_STAMPED: "/nav/pose", IMU: "/gyro/imu"}
"""The name under which ``cmt`` takes each kind of navigation message."""
NODES_WITH_FRAMES = ("nav_gyro_sim", "fps", "cmt", "ipk", "arm_plant", "viz")

ROS2 = get_typestore(Stores.ROS2_JAZZY)


@dataclass(frozen=True)
class DivePlayback:
    """What :func:`write_playback_bag` wrote."""

    bag: Path
    topics: tuple[str, ...]  # every played topic (absolute names)
    vehicle_input: str  # cmt's vehicle_input for these topics
    world_frame: str
    body_frame: str
    origin_ns: int  # the program's t = 0 on the bag's clock
    navigation: dict[str, int]  # source topic -> messages copied


def _ros2(source: Any, msgtype: str) -> Any:
    """``source`` (a message of any rosbags store) as a ROS 2 Jazzy message of ``msgtype``, field by
    field; fields the ROS 2 type lacks (a ROS 1 header's ``seq``) are dropped."""
    cls: Any = ROS2.types[msgtype]
    values: dict[str, Any] = {}
    for field in dataclasses.fields(cls):
        if field.name == "__msgtype__":
            continue
        value = getattr(source, field.name)
        nested = getattr(value, "__msgtype__", None)
        values[field.name] = _ros2(value, nested) if isinstance(nested, str) else value
    return cls(**values)


def _header(stamp_ns: int, frame: str) -> Any:
    t = ROS2.types
    time = t["builtin_interfaces/msg/Time"](sec=stamp_ns // NS_PER_S, nanosec=stamp_ns % NS_PER_S)
    return t["std_msgs/msg/Header"](stamp=time, frame_id=frame)


def _vector(v: np.ndarray) -> Any:
    return ROS2.types["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _pose(position: np.ndarray, quaternion: np.ndarray) -> Any:
    t = ROS2.types
    return t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](
            x=float(position[0]), y=float(position[1]), z=float(position[2])
        ),
        orientation=t["geometry_msgs/msg/Quaternion"](
            x=float(quaternion[0]), y=float(quaternion[1]), z=float(quaternion[2]), w=float(quaternion[3])
        ),
    )


def _frames(bag: Path, reader: AnyReader, pose_topic: str, imu_topic: str) -> tuple[str, str]:
    """(world, body) frame ids: the pose's frame id; the Odometry's child frame or the IMU's frame,
    which must agree (cmt has one body frame)."""
    first: dict[str, Any] = {}
    wanted = [c for c in reader.connections if c.topic in (pose_topic, imu_topic)]
    for connection, _, raw in reader.messages(connections=wanted):
        first.setdefault(connection.topic, reader.deserialize(raw, connection.msgtype))
        if len(first) == len({c.topic for c in wanted}):
            break
    pose = first[pose_topic]
    world = str(pose.header.frame_id)
    child = str(getattr(pose, "child_frame_id", ""))
    body = str(first[imu_topic].header.frame_id) if imu_topic else child
    if imu_topic and child and child != body:
        raise VehicleBagError(
            f"vehicle bag {bag}: {pose_topic} has child_frame_id {child!r}, {imu_topic} frame_id {body!r}: "
            "cmt takes one body frame for both"
        )
    if not world or not body:
        raise VehicleBagError(
            f"vehicle bag {bag}: {pose_topic}: empty frame id (world {world!r}, body {body!r}); the graph "
            "checks every input's frame"
        )
    return world, body


def vehicle_input_for(bag: Path, pose_type: str, imu_topic: str) -> str:
    """cmt's ``vehicle_input`` for a pose message type with or without an IMU topic."""
    if pose_type == ODOMETRY:
        return "odometry_imu" if imu_topic else "odometry"
    if pose_type == POSE_STAMPED and imu_topic:
        return "pose_imu"
    raise VehicleBagError(
        f"vehicle bag {bag}: cmt takes nav_msgs/Odometry, or geometry_msgs/PoseStamped with an IMU topic "
        f"(--imu-topic); the pose topic carries {pose_type}"
        + ("" if imu_topic else " and there is no IMU topic")
    )


def write_playback_bag(scenario: Scenario, out: Path) -> DivePlayback:
    """The playable bag of ``scenario``'s recorded vehicle (module text) at ``out`` (must not exist)."""
    spec, recording = scenario.vehicle_bag, scenario.recording
    if spec is None or recording is None:
        raise ValueError("write_playback_bag: the scenario has no recorded vehicle (with_recording)")
    pose_topic = _absolute(spec.pose_topic)
    imu_topic = _absolute(spec.imu_topic) if spec.imu_topic else ""
    with AnyReader([spec.bag], default_typestore=ROS2) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        vehicle_input = vehicle_input_for(spec.bag, types[pose_topic], imu_topic)
        world, body = _frames(spec.bag, reader, pose_topic, imu_topic)
        origin = int(reader.start_time) + round(spec.start * NS_PER_S)
        first = origin - round((GRAPH_LEAD + 1.0) * NS_PER_S)
        last = origin + round((scenario.duration + HOLD_AFTER) * NS_PER_S)
        messages: list[tuple[int, str, str, Any]] = []

        def write(topic: str, msgtype: str, log_ns: int, msg: Any) -> None:
            messages.append((log_ns, topic, msgtype, msg))

        copied = dict.fromkeys([t for t in (pose_topic, imu_topic) if t], 0)
        wanted = [c for c in reader.connections if c.topic in copied]
        for connection, log_ns, raw in reader.messages(connections=wanted, start=first, stop=last + 1):
            msg = reader.deserialize(raw, connection.msgtype)
            write(
                CMT_TOPICS[connection.msgtype],
                connection.msgtype,
                int(log_ns),
                _ros2(msg, connection.msgtype),
            )
            copied[connection.topic] += 1
    _write_truth(write, scenario, origin, world, body)
    _write_program(write, scenario, origin, world)
    out.parent.mkdir(parents=True, exist_ok=True)
    with Writer(out, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        connections: dict[str, Any] = {}
        # In log-time order (a stable sort: each topic keeps its recorded order), as replay plays them.
        for log_ns, topic, msgtype, msg in sorted(messages, key=lambda m: m[0]):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=ROS2)
            writer.write(connections[topic], log_ns, ROS2.serialize_cdr(msg, msgtype))
    played = sorted(
        {CMT_TOPICS[types[t]] for t in copied}
        | {"/truth/vehicle_pose", "/truth/imu", "/fps/target", "/fps/program_start"}
    )
    return DivePlayback(out, tuple(played), vehicle_input, world, body, origin, copied)


def _times(start: float, end: float, rate: float) -> np.ndarray:
    """[s] a grid of ``rate`` through 0 covering [start, end]."""
    return np.arange(np.ceil(start * rate), np.floor(end * rate) + 1) / rate


def _write_truth(write: Any, scenario: Scenario, origin: int, world: str, body: str) -> None:
    """truth/vehicle_pose and truth/imu from the smoothed motion over what it covers of the playback."""
    assert scenario.recording is not None
    low, high = scenario.recording.motion.span
    times = _times(max(-GRAPH_LEAD - 1.0, low), min(scenario.duration + HOLD_AFTER, high), TRUTH_RATE)
    s = scenario.recording.motion.sample(times)
    rotation = s.rotation()
    quaternion = quaternion_from_angles(s.angles[:, 0], s.angles[:, 1], s.angles[:, 2])
    force = np.einsum("nji,nj->ni", rotation, s.acceleration + np.array([0.0, 0.0, GRAVITY]))
    rates = s.angular_velocity_body()
    exact = np.zeros(9)
    exact[[0, 4, 8]] = EXACT_COVARIANCE
    t = ROS2.types
    for k, time in enumerate(times):
        stamp = origin + round(time * NS_PER_S)
        pose = t["geometry_msgs/msg/PoseStamped"](
            header=_header(stamp, world), pose=_pose(s.position[k], quaternion[k])
        )
        write("/truth/vehicle_pose", "geometry_msgs/msg/PoseStamped", stamp, pose)
        orientation = _pose(s.position[k], quaternion[k]).orientation
        imu = t["sensor_msgs/msg/Imu"](
            header=_header(stamp, body),
            orientation=orientation,
            orientation_covariance=exact,
            angular_velocity=_vector(rates[k]),
            angular_velocity_covariance=exact,
            linear_acceleration=_vector(force[k]),
            linear_acceleration_covariance=exact,
        )
        write("/truth/imu", IMU, stamp, imu)


def _write_program(write: Any, scenario: Scenario, origin: int, world: str) -> None:
    """fps/target (the first point held before t = 0) and fps/program_start."""
    times = _times(-GRAPH_LEAD - 1.0, scenario.duration + HOLD_AFTER, TARGET_RATE)
    running = times >= 0.0
    sampled = scenario.trajectory().sample(times[running]).position
    position = np.concatenate([np.repeat(sampled[:1], int(np.sum(~running)), axis=0), sampled])
    tool = quaternion_from_rpy(scenario.orientation_rpy)
    start = origin + round(times[0] * NS_PER_S)
    write("/fps/program_start", "std_msgs/msg/Header", start, _header(origin, world))
    for k, time in enumerate(times):
        stamp = origin + round(time * NS_PER_S)
        target = ROS2.types["geometry_msgs/msg/PoseStamped"](
            header=_header(stamp, world), pose=_pose(position[k], tool)
        )
        write("/fps/target", "geometry_msgs/msg/PoseStamped", stamp, target)


def playback_params(
    params_file: Path, playback: DivePlayback, spec_conventions: tuple[str, str], out: Path
) -> Path:
    """``params_file`` with the dive's frames for every node and cmt's vehicle input, written to ``out``."""
    document = yaml.safe_load(params_file.read_text(encoding="utf-8")) or {}
    for node in NODES_WITH_FRAMES:
        values = document.get(node, {}).get("ros__parameters")
        if values is None:
            continue
        if "world_frame" in values or node in ("fps", "cmt", "ipk", "arm_plant"):
            values["world_frame"] = playback.world_frame
        if node != "fps":
            values["body_frame"] = playback.body_frame
    cmt = document.setdefault("cmt", {}).setdefault("ros__parameters", {})
    cmt["vehicle_input"] = playback.vehicle_input
    cmt["world_convention"], cmt["body_convention"] = spec_conventions
    out.parent.mkdir(parents=True, exist_ok=True)
    header = (
        f"# {params_file} with the frames and vehicle input of the recorded dive played from {playback.bag}\n"
    )
    out.write_text(header + yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    return out
