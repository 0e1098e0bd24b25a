"""ROS-free reading of recorded rosbag2 bags (MCAP or SQLite3) into numpy.

Only ``rosbags`` is used (no rclpy), so analysis and reports run anywhere.
Message types are taken from the definitions stored in the bag (MCAP schema /
metadata), falling back to the ROS 2 Jazzy type store, so custom types
recorded with their definitions can be read without their packages.

A bag folder with MCAP files but no ``metadata.yaml`` was not closed (its
recorder was killed); reading it raises :class:`BagNotClosedError`, which names
the command that recovers it (:mod:`uvm_correction.bags.bag_recover`).

Time bases: ``log_times_ns`` is the time the recorder received each message
(see :mod:`uvm_correction.nodes.recorder`); ``pose_series`` / ``joint_series``
return the header stamps, which the producers set.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, cast

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore


class BagNotClosedError(ValueError):
    """The folder holds MCAP files but no ``metadata.yaml``: its recorder never closed it."""


def _bag_path(path: str | Path) -> Path:
    """``path`` as a Path; BagNotClosedError if it is an unclosed MCAP bag folder."""
    bag = Path(path)
    if bag.is_dir() and not (bag / "metadata.yaml").exists() and any(bag.glob("*.mcap")):
        raise BagNotClosedError(
            f"{bag} has no metadata.yaml: the recorder did not close it (killed?). "
            f"Recover every complete chunk with: bag_recover {bag}"
        )
    return bag


@dataclass(frozen=True)
class TopicSeries:
    """All messages of one topic, in log-time order."""

    topic: str
    msgtype: str
    log_times_ns: np.ndarray  # (N,) int64, receive time [ns]
    messages: list[object] = field(repr=False)  # deserialized rosbags messages

    def __len__(self) -> int:
        return len(self.messages)


def _typestore() -> Typestore:
    return get_typestore(Stores.ROS2_JAZZY)


# The fields read from deserialized messages (rosbags returns them as ``object``).


class Stamp(Protocol):
    sec: int
    nanosec: int


class Header(Protocol):
    stamp: Stamp


class Vector3(Protocol):
    x: float
    y: float
    z: float


class Quaternion(Protocol):
    x: float
    y: float
    z: float
    w: float


class Pose(Protocol):
    position: Vector3
    orientation: Quaternion


class PoseStampedMessage(Protocol):
    header: Header
    pose: Pose


class JointStateMessage(Protocol):
    header: Header
    name: Sequence[str]


class Vector3StampedMessage(Protocol):
    header: Header
    vector: Vector3


# Typed views of a series' messages; the caller knows the topic's message type.


def pose_messages(series: TopicSeries) -> list[PoseStampedMessage]:
    """The messages of a ``geometry_msgs/PoseStamped`` series."""
    return cast("list[PoseStampedMessage]", series.messages)


def joint_state_messages(series: TopicSeries) -> list[JointStateMessage]:
    """The messages of a ``sensor_msgs/JointState`` series."""
    return cast("list[JointStateMessage]", series.messages)


def vector3_messages(series: TopicSeries) -> list[Vector3StampedMessage]:
    """The messages of a ``geometry_msgs/Vector3Stamped`` series."""
    return cast("list[Vector3StampedMessage]", series.messages)


def header_messages(series: TopicSeries) -> list[Header]:
    """The messages of a ``std_msgs/Header`` series."""
    return cast("list[Header]", series.messages)


def _norm(topic: str) -> str:
    return topic if topic.startswith("/") else "/" + topic


def read_bag(path: str | Path, topics: Sequence[str] | None = None) -> dict[str, TopicSeries]:
    """Read ``topics`` (all if None; relative names are taken as absolute) of the bag at ``path``.

    Returns ``{topic (absolute name): TopicSeries}``; a requested topic absent from
    the bag is absent from the result. A bag that was never closed raises
    :class:`BagNotClosedError`.
    """
    wanted = None if topics is None else {_norm(t) for t in topics}
    times: dict[str, list[int]] = {}
    msgs: dict[str, list[object]] = {}
    types: dict[str, str] = {}
    with AnyReader([_bag_path(path)], default_typestore=_typestore()) as reader:
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        for c in conns:
            types[c.topic] = c.msgtype
            times.setdefault(c.topic, [])
            msgs.setdefault(c.topic, [])
        for conn, timestamp, raw in reader.messages(connections=conns):
            times[conn.topic].append(timestamp)
            msgs[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    return {t: TopicSeries(t, types[t], np.asarray(times[t], dtype=np.int64), msgs[t]) for t in sorted(types)}


def stamp_ns(stamp: Stamp) -> int:
    """A message stamp in [ns]."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def pose_series(series: TopicSeries) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """PoseStamped series -> (header stamps [ns] (N,), positions (N,3) [m], quaternions xyzw (N,4))."""
    n = len(series.messages)
    stamps = np.empty(n, dtype=np.int64)
    pos = np.empty((n, 3))
    quat = np.empty((n, 4))
    for i, m in enumerate(pose_messages(series)):
        stamps[i] = stamp_ns(m.header.stamp)
        p = m.pose.position
        q = m.pose.orientation
        pos[i] = (p.x, p.y, p.z)
        quat[i] = (q.x, q.y, q.z, q.w)
    return stamps, pos, quat


def joint_series(
    series: TopicSeries,
) -> tuple[np.ndarray, list[str], np.ndarray, np.ndarray, np.ndarray]:
    """JointState series -> (stamps [ns] (N,), names, positions (N,n), velocities, efforts).

    Joint order is that of the first message; later messages are re-ordered by
    name. Missing velocity/effort entries are NaN. Raises ``ValueError`` if a
    message lacks a joint of the first one.
    """
    if not series.messages:
        empty = np.empty((0, 0))
        return np.empty(0, dtype=np.int64), [], empty, empty.copy(), empty.copy()
    messages = joint_state_messages(series)
    names = list(messages[0].name)
    n, k = len(messages), len(names)
    stamps = np.empty(n, dtype=np.int64)
    out = {key: np.full((n, k), np.nan) for key in ("position", "velocity", "effort")}
    for i, m in enumerate(messages):
        stamps[i] = stamp_ns(m.header.stamp)
        msg_names = list(m.name)
        try:
            idx = [msg_names.index(j) for j in names]
        except ValueError as exc:
            raise ValueError(f"{series.topic}: message {i} lacks a joint of {names}: {msg_names}") from exc
        for key in out:
            values = np.asarray(getattr(m, key), dtype=np.float64)
            if values.size == len(msg_names):
                out[key][i] = values[idx]
    return stamps, names, out["position"], out["velocity"], out["effort"]


def bag_summary(path: str | Path) -> dict[str, tuple[str, int]]:
    """``{topic: (msgtype, message count)}`` from the bag's index (no deserialization)."""
    with AnyReader([_bag_path(path)], default_typestore=_typestore()) as reader:
        return {name: (info.msgtype or "", info.msgcount) for name, info in sorted(reader.topics.items())}
