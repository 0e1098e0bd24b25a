"""Bags of a dive as another stack records them, written with rosbags' own writers for the tests.

The vehicle's motion is a motion law (the paper's by default) sampled at the stream's rate and
published as ``nav_msgs/Odometry`` (and optionally ``sensor_msgs/Imu``) in NED / FRD or ENU / FLU,
stored as rosbag2 sqlite3, rosbag2 MCAP or a ROS 1 bag. Time: the bag's first message is at
``EPOCH_NS``; the motion's t = 0 is ``start`` seconds later, so a scenario with ``vehicle_bag.start``
= ``start`` sees the law's own time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_typestore

from uvm_correction.core.rotation import quaternion_from_angles, quaternion_product
from uvm_correction.core.vehicle.frame_convention import FRD_TO_FLU_QUATERNION, NED_TO_ENU_QUATERNION
from uvm_correction.core.vehicle.motion import VehicleMotion
from uvm_correction.core.vehicle.sensor_model import GRAVITY, NS_PER_S

EPOCH_NS = 1_766_000_000 * NS_PER_S
"""The bag's first log time: a wall-clock epoch, as a real dive has."""

ROS2 = get_typestore(Stores.ROS2_JAZZY)
ROS1 = get_typestore(Stores.ROS1_NOETIC)


@dataclass
class DiveBag:
    """What to write: the streams' rates [Hz], frames, noise and the faults to put in."""

    rate: float = 50.0
    imu_rate: float = 0.0  # 0: no IMU topic
    ned: bool = True
    position_noise: float = 0.0  # [m] white noise added to the fixes, stated in the covariance
    start: float = 6.0  # [s] the law's t = 0 after the bag's first message
    end: float = 10.5  # [s] last stamp, law time
    seed: int = 1
    motion: VehicleMotion = field(default_factory=VehicleMotion.paper)
    nan_at: tuple[int, ...] = ()  # indices of odometry messages whose position is NaN
    backwards_at: tuple[int, ...] = ()  # indices of messages stamped 0.5 s before the previous
    extra_topics: dict[str, str] = field(default_factory=dict)  # topic: msgtype, one empty message each
    pose_stamped: bool = False  # the pose as geometry_msgs/PoseStamped on /pose instead of Odometry on /odom


def _to_ned(p: np.ndarray) -> np.ndarray:
    return np.stack([p[:, 1], p[:, 0], -p[:, 2]], axis=1)


def _to_frd(v: np.ndarray) -> np.ndarray:
    return np.stack([v[:, 0], -v[:, 1], -v[:, 2]], axis=1)


def _orientation_in(q: np.ndarray, ned: bool) -> np.ndarray:
    """The body-to-world quaternion in NED / FRD: ``q_M^-1 q q_B^-1`` (both are pi turns)."""
    if not ned:
        return q
    m_inv = tuple(-c for c in NED_TO_ENU_QUATERNION[:3]) + (NED_TO_ENU_QUATERNION[3],)
    b_inv = tuple(-c for c in FRD_TO_FLU_QUATERNION[:3]) + (FRD_TO_FLU_QUATERNION[3],)
    out = [quaternion_product(quaternion_product(m_inv, tuple(row)), b_inv) for row in q.tolist()]  # type: ignore[arg-type]
    return np.array(out)


def _messages(dive: DiveBag, ros1: bool) -> list[tuple[int, str, str, Any]]:
    """(log time [ns], topic, msgtype, message) in log-time order."""
    store = ROS1 if ros1 else ROS2
    t_ = store.types
    origin = EPOCH_NS + round(dive.start * NS_PER_S)
    out: list[tuple[int, str, str, Any]] = []

    def header(stamp: int, frame: str) -> Any:
        time = t_["builtin_interfaces/msg/Time"](sec=stamp // NS_PER_S, nanosec=stamp % NS_PER_S)
        if ros1:
            return t_["std_msgs/msg/Header"](seq=0, stamp=time, frame_id=frame)
        return t_["std_msgs/msg/Header"](stamp=time, frame_id=frame)

    def vector(v: np.ndarray) -> Any:
        return t_["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def quaternion(q: np.ndarray) -> Any:
        return t_["geometry_msgs/msg/Quaternion"](x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))

    period = 1.0 / dive.rate
    times = np.arange(round(-dive.start / period), round(dive.end / period) + 1) * period
    s = dive.motion.sample(times)
    rotation = s.rotation()
    q = quaternion_from_angles(s.angles[:, 0], s.angles[:, 1], s.angles[:, 2])
    rates = s.angular_velocity_body()
    body_velocity = np.einsum("nji,nj->ni", rotation, s.velocity)
    position = (
        s.position + np.random.default_rng(dive.seed).normal(0.0, 1.0, s.position.shape) * dive.position_noise
    )
    if dive.ned:
        position, rates, body_velocity = _to_ned(position), _to_frd(rates), _to_frd(body_velocity)
    q = _orientation_in(q, dive.ned)
    variance = dive.position_noise**2
    world, body = ("map_ned", "base_link_frd") if dive.ned else ("odom", "base_link")
    stamps = [origin + round(t * NS_PER_S) for t in times]
    for k, stamp in enumerate(stamps):
        p = position[k].copy()
        if k in dive.nan_at:
            p[0] = float("nan")
        written = stamp - NS_PER_S // 2 if k in dive.backwards_at else stamp
        covariance = np.zeros(36)
        covariance[[0, 7, 14]] = variance
        pose: Any = t_["geometry_msgs/msg/PoseWithCovariance"](
            pose=t_["geometry_msgs/msg/Pose"](
                position=t_["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2])),
                orientation=quaternion(q[k]),
            ),
            covariance=covariance,
        )
        twist = t_["geometry_msgs/msg/TwistWithCovariance"](
            twist=t_["geometry_msgs/msg/Twist"](linear=vector(body_velocity[k]), angular=vector(rates[k])),
            covariance=np.zeros(36),
        )
        odom = t_["nav_msgs/msg/Odometry"](
            header=header(written, world), child_frame_id=body, pose=pose, twist=twist
        )
        if dive.pose_stamped:
            stamped = t_["geometry_msgs/msg/PoseStamped"](header=header(written, world), pose=pose.pose)
            out.append((stamp, "/pose", "geometry_msgs/msg/PoseStamped", stamped))
        else:
            out.append((stamp, "/odom", "nav_msgs/msg/Odometry", odom))
    if dive.imu_rate > 0.0:
        imu_period = 1.0 / dive.imu_rate
        imu_times = np.arange(round(-dive.start / imu_period), round(dive.end / imu_period) + 1) * imu_period
        m = dive.motion.sample(imu_times)
        r = m.rotation()
        iq = quaternion_from_angles(m.angles[:, 0], m.angles[:, 1], m.angles[:, 2])
        force = np.einsum("nji,nj->ni", r, m.acceleration + np.array([0.0, 0.0, GRAVITY]))
        w = m.angular_velocity_body()
        if dive.ned:
            force, w = _to_frd(force), _to_frd(w)
        iq = _orientation_in(iq, dive.ned)
        exact = np.zeros(9)
        exact[[0, 4, 8]] = 1e-12
        for k, t in enumerate(imu_times):
            stamp = origin + round(t * NS_PER_S)
            imu = t_["sensor_msgs/msg/Imu"](
                header=header(stamp, body),
                orientation=quaternion(iq[k]),
                orientation_covariance=exact,
                angular_velocity=vector(w[k]),
                angular_velocity_covariance=exact,
                linear_acceleration=vector(force[k]),
                linear_acceleration_covariance=exact,
            )
            out.append((stamp, "/mavros/imu/data", "sensor_msgs/msg/Imu", imu))
    for topic, msgtype in dive.extra_topics.items():
        out.append((EPOCH_NS, topic, msgtype, _empty(store, msgtype, header(EPOCH_NS, world))))
    out.sort(key=lambda item: item[0])
    return out


def _empty(store: Any, msgtype: str, header: Any) -> Any:
    if msgtype == "std_msgs/msg/String":
        return store.types[msgtype](data="")
    if msgtype == "geometry_msgs/msg/PointStamped":
        return store.types[msgtype](
            header=header, point=store.types["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0)
        )
    raise ValueError(msgtype)


def write_dive_bag(path: Path, storage: str, dive: DiveBag) -> Path:
    """Write ``dive`` to ``path`` as ``sqlite3``, ``mcap`` (rosbag2 folders) or ``ros1`` (a .bag file)."""
    ros1 = storage == "ros1"
    messages = _messages(dive, ros1)
    serialize: Callable[[Any, str], bytes | memoryview]
    if ros1:
        writer: Any = Ros1Writer(path)
        serialize = ROS1.serialize_ros1
    else:
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        writer = Ros2Writer(path, version=8, storage_plugin=plugin)
        serialize = ROS2.serialize_cdr
    with writer:
        connections: dict[str, Any] = {}
        for log_ns, topic, msgtype, msg in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=ROS1 if ros1 else ROS2)
            writer.write(connections[topic], log_ns, serialize(msg, msgtype))
    return path


if __name__ == "__main__":  # the worked example's bag (docs/recorded_dive.md): python test/dive_bags.py OUT
    import sys

    print(write_dive_bag(Path(sys.argv[1]), "sqlite3", DiveBag()))
