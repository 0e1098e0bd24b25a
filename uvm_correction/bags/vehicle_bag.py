"""A dive recorded on the user's own vehicle, read from its bag into the core's recorded vehicle.

Any bag ``rosbags`` reads: a rosbag2 folder (sqlite3 ``.db3`` or MCAP) or a ROS 1 ``.bag`` file
(converted on reading). The pose topic is ``nav_msgs/Odometry`` (robot_localization, a DVL driver,
``/mavros/local_position/odom``), ``geometry_msgs/PoseStamped`` or ``PoseWithCovarianceStamped``;
the optional IMU topic ``sensor_msgs/Imu`` (``/mavros/imu/data``). Frames: NED / FRD by
``world_convention`` / ``body_convention`` (never guessed from a frame name), converted to the z-up
frames by :mod:`uvm_correction.core.vehicle.frame_convention`.

Time: the program's t = 0 is ``start`` seconds after the bag's first message (any topic, log
time); header stamps are the measurement times, log times the arrival (taken no earlier than the
stamp). The poses (and the IMU's orientation when there is an IMU topic) over the run's window
with a margin are smoothed into the truth; every message up to the window's end is the
navigation stream (:mod:`uvm_correction.core.vehicle.recorded`).

What is wrong with a bag is said, never crashed on: a missing topic (the topics found are listed),
a wrong message type, a window the topic does not cover raise :class:`VehicleBagError` naming the
bag and topic; messages with non-finite values or without a usable orientation, and stamps
that do not increase, are skipped and counted, and gaps (intervals over :data:`GAP_FACTOR` times the
median) counted; both go into the report.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader

from uvm_correction.bags.bag_io import _typestore, stamp_ns
from uvm_correction.core.runners.scenario import Scenario, ScenarioError, VehicleBagSpec
from uvm_correction.core.runners.simulator import LEAD_IN
from uvm_correction.core.vehicle.frame_convention import FrameConvention
from uvm_correction.core.vehicle.recorded import (
    ImuRecord,
    Measurements,
    PoseRecord,
    RecordedVehicle,
    navigation_streams,
    recorded_motion,
    world_acceleration,
    world_velocity,
)
from uvm_correction.core.vehicle.sensor_model import EXACT_VARIANCE, GRAVITY, NS_PER_S

ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_COVARIANCE = "geometry_msgs/msg/PoseWithCovarianceStamped"
IMU = "sensor_msgs/msg/Imu"
POSE_TYPES = (ODOMETRY, POSE_STAMPED, POSE_COVARIANCE)

GAP_FACTOR = 5.0
"""An interval longer than this many times the topic's median interval is a gap."""
SMOOTHING_MARGIN = 5.0
"""[s] poses smoothed beyond the window on each side (where the bag has them): the smoother's ends
are less certain than its middle."""
QUATERNION_TOLERANCE = 0.01
"""A quaternion whose norm is further than this from 1 is not an orientation (an unset one is 0)."""


class VehicleBagError(ScenarioError):
    """A bag that cannot give the vehicle: the message names the bag, the topic and what is wrong."""


@dataclass
class _Stream:
    """One topic's usable messages as lists, in stamp order, and what was skipped."""

    topic: str
    msgtype: str
    stamps: list[int] = dataclasses.field(default_factory=list)
    delivery: list[int] = dataclasses.field(default_factory=list)
    rows: list[list[float]] = dataclasses.field(default_factory=list)
    skipped: dict[str, int] = dataclasses.field(default_factory=dict)

    def skip(self, reason: str) -> None:
        self.skipped[reason] = self.skipped.get(reason, 0) + 1


def _diagonal(values: Sequence[float], size: int) -> list[float]:
    """The diagonal of a row-major ``size`` x ``size`` covariance."""
    return [float(values[(size + 1) * i]) for i in range(size)]


def _vector(v: Any) -> list[float]:
    return [float(v.x), float(v.y), float(v.z)]


def _quaternion(q: Any) -> list[float]:
    return [float(q.x), float(q.y), float(q.z), float(q.w)]


# Each row: position (3), quaternion (4), position variance (3), orientation variance (3),
# then for Odometry linear velocity (3), angular velocity (3) and their variances (3 + 3).
def _pose_row(msgtype: str, msg: Any) -> list[float]:
    if msgtype == ODOMETRY:
        pose, covariance = msg.pose.pose, _diagonal(msg.pose.covariance, 6)
        twist, twist_covariance = msg.twist.twist, _diagonal(msg.twist.covariance, 6)
        extra = _vector(twist.linear) + _vector(twist.angular) + twist_covariance
    elif msgtype == POSE_COVARIANCE:
        pose, covariance, extra = msg.pose.pose, _diagonal(msg.pose.covariance, 6), []
    else:
        pose, covariance, extra = msg.pose, [0.0] * 6, []
    return _vector(pose.position) + _quaternion(pose.orientation) + covariance + extra


# IMU row: quaternion (4), angular velocity (3), linear acceleration (3), then the three covariances'
# diagonals (3 each).
def _imu_row(msgtype: str, msg: Any) -> list[float]:
    return (
        _quaternion(msg.orientation)
        + _vector(msg.angular_velocity)
        + _vector(msg.linear_acceleration)
        + _diagonal(msg.orientation_covariance, 3)
        + _diagonal(msg.angular_velocity_covariance, 3)
        + _diagonal(msg.linear_acceleration_covariance, 3)
    )


def _read(
    bag: Path, topics: dict[str, tuple[tuple[str, ...], Callable[[str, Any], list[float]], int]]
) -> tuple[int, dict[str, _Stream]]:
    """(the bag's first log time [ns], each topic's usable messages) for ``{topic: (types, row, q)}``,
    ``q`` the index of the row's quaternion."""
    if not bag.exists():
        raise VehicleBagError(f"vehicle bag {bag}: no such file or folder")
    try:
        with AnyReader([bag], default_typestore=_typestore()) as reader:
            found = {name: info.msgtype or "" for name, info in sorted(reader.topics.items())}
            listing = ", ".join(f"{name} ({kind})" for name, kind in found.items()) or "none"
            streams: dict[str, _Stream] = {}
            for topic, (types, _, _) in topics.items():
                if topic not in found:
                    raise VehicleBagError(f"vehicle bag {bag}: no topic {topic}; the bag has: {listing}")
                if found[topic] not in types:
                    raise VehicleBagError(
                        f"vehicle bag {bag}: topic {topic} carries {found[topic]}, not {' or '.join(types)}"
                    )
                streams[topic] = _Stream(topic, found[topic])
            connections = [c for c in reader.connections if c.topic in topics]
            for connection, log_ns, raw in reader.messages(connections=connections):
                stream = streams[connection.topic]
                _, row_of, q = topics[connection.topic]
                msg: Any = reader.deserialize(raw, connection.msgtype)
                _admit(stream, stamp_ns(msg.header.stamp), int(log_ns), row_of(stream.msgtype, msg), q)
            return int(reader.start_time), streams
    except VehicleBagError:
        raise
    except Exception as error:  # rosbags' reader and deserialiser errors have no common base
        raise VehicleBagError(f"vehicle bag {bag}: cannot be read: {error}") from None


def _admit(stream: _Stream, stamp: int, log_ns: int, row: list[float], q: int) -> None:
    """Keep a message's row unless it has non-finite values, no orientation or a stamp not after the last."""
    if not all(math.isfinite(v) for v in row):
        stream.skip("non-finite values")
        return
    norm = math.sqrt(sum(v * v for v in row[q : q + 4]))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        stream.skip("no unit orientation")
        return
    if stream.stamps and stamp <= stream.stamps[-1]:
        stream.skip("stamp not after the previous")
        return
    row[q : q + 4] = [v / norm for v in row[q : q + 4]]
    stream.stamps.append(stamp)
    stream.delivery.append(max(log_ns, stamp))
    stream.rows.append(row)


def _gaps(stamps: np.ndarray) -> tuple[int, float]:
    """(count, longest [s]) of the intervals over GAP_FACTOR times the median."""
    intervals = np.diff(stamps) / NS_PER_S
    if len(intervals) < 2:
        return 0, 0.0
    long = intervals[intervals > GAP_FACTOR * float(np.median(intervals))]
    return len(long), float(long.max()) if len(long) else 0.0


def _variances(values: np.ndarray, default: float) -> np.ndarray:
    """Stated variances, unknown (<= 0) replaced by ``default`` (itself at least exact)."""
    return np.where(values > 0.0, values, max(default, EXACT_VARIANCE))


@dataclass(frozen=True)
class _Window:
    """The run's window on the program's time base and the bag's."""

    origin_ns: int  # the bag's log time of the program's t = 0
    first: float  # [s] the truth must cover [first, last]
    last: float

    def check(self, bag: Path, stream: _Stream, stamps: np.ndarray) -> None:
        inside = stamps[(stamps >= self.first * NS_PER_S) & (stamps <= self.last * NS_PER_S)]
        covered = (
            len(stamps) >= 2 and stamps[0] <= self.first * NS_PER_S and stamps[-1] >= self.last * NS_PER_S
        )
        if len(inside) < 2 or not covered:
            span = (
                "no usable message"
                if len(stamps) == 0
                else f"usable stamps from {stamps[0] / NS_PER_S:.3f} to {stamps[-1] / NS_PER_S:.3f} s"
            )
            skipped = "".join(f"; {n} skipped: {reason}" for reason, n in stream.skipped.items())
            raise VehicleBagError(
                f"vehicle bag {bag}: topic {stream.topic}: empty window: the run needs t = {self.first:.3f} "
                f"to {self.last:.3f} s (t = 0 at {self.origin_ns / NS_PER_S:.3f} s on the bag's clock, "
                f"vehicle_bag.start after its first message), the topic has {span}{skipped}"
            )


def _pose_record(
    stream: _Stream, window: _Window, convention: FrameConvention, defaults: tuple[float, float]
) -> PoseRecord:
    rows = np.array(stream.rows, dtype=float).reshape(len(stream.rows), -1)
    stamps = np.array(stream.stamps, dtype=np.int64) - window.origin_ns
    delivery = np.array(stream.delivery, dtype=np.int64) - window.origin_ns
    position = np.array([convention.world_vector((r[0], r[1], r[2])) for r in rows.tolist()]).reshape(-1, 3)
    quaternion = np.array([convention.orientation((r[3], r[4], r[5], r[6])) for r in rows.tolist()]).reshape(
        -1, 4
    )
    position_variance = np.array([convention.world_variances((r[7], r[8], r[9])) for r in rows.tolist()])
    position_variance = _variances(position_variance.reshape(-1, 3), defaults[0] ** 2)
    orientation_variance = _variances(rows[:, 10:13], defaults[1] ** 2)
    twist: dict[str, np.ndarray | None] = dict.fromkeys(
        ("linear_velocity", "angular_velocity", "linear_velocity_variance", "angular_velocity_variance")
    )
    if stream.msgtype == ODOMETRY:
        twist["linear_velocity"] = np.array(
            [convention.body_vector((r[13], r[14], r[15])) for r in rows.tolist()]
        )
        twist["angular_velocity"] = np.array(
            [convention.body_vector((r[16], r[17], r[18])) for r in rows.tolist()]
        )
        twist["linear_velocity_variance"] = _variances(rows[:, 19:22], EXACT_VARIANCE)
        twist["angular_velocity_variance"] = _variances(rows[:, 22:25], EXACT_VARIANCE)
    return PoseRecord(
        stamps, delivery, position, quaternion, position_variance, orientation_variance, **twist
    )


def _imu_record(stream: _Stream, window: _Window, convention: FrameConvention, default: float) -> ImuRecord:
    rows = np.array(stream.rows, dtype=float).reshape(len(stream.rows), -1)
    listed = rows.tolist()
    return ImuRecord(
        np.array(stream.stamps, dtype=np.int64) - window.origin_ns,
        np.array(stream.delivery, dtype=np.int64) - window.origin_ns,
        np.array([convention.orientation((r[0], r[1], r[2], r[3])) for r in listed]).reshape(-1, 4),
        _variances(rows[:, 10:13], default**2),
        np.array([convention.body_vector((r[4], r[5], r[6])) for r in listed]).reshape(-1, 3),
        _variances(rows[:, 13:16], EXACT_VARIANCE),
        np.array([convention.body_vector((r[7], r[8], r[9])) for r in listed]).reshape(-1, 3),
        _variances(rows[:, 16:19], EXACT_VARIANCE),
    )


def read_vehicle_bag(
    spec: VehicleBagSpec,
    duration: float,
    default_noise: tuple[float, float] = (0.0, 0.0),
    gravity: float = GRAVITY,
) -> RecordedVehicle:
    """The recorded vehicle of ``spec`` for a run of ``duration`` [s] (module text); ``default_noise``
    (position std [m], attitude std [rad]) stands where a message states no covariance."""
    topics: dict[str, tuple[tuple[str, ...], Callable[[str, Any], list[float]], int]] = {
        _absolute(spec.pose_topic): (POSE_TYPES, _pose_row, 3)
    }
    if spec.imu_topic:
        topics[_absolute(spec.imu_topic)] = ((IMU,), _imu_row, 0)
    first_ns, streams = _read(spec.bag, topics)
    origin = first_ns + round(spec.start * NS_PER_S)
    window = _Window(origin, -LEAD_IN, duration)
    convention = FrameConvention(spec.world_convention, spec.body_convention)
    pose_stream = streams[_absolute(spec.pose_topic)]
    if spec.imu_topic:
        imu_stream = streams[_absolute(spec.imu_topic)]
    pose = _pose_record(pose_stream, window, convention, default_noise)
    window.check(spec.bag, pose_stream, pose.stamps_ns)
    imu = None
    attitude_stamps, attitude, attitude_variance = pose.stamps_ns, pose.quaternion, pose.orientation_variance
    if spec.imu_topic:
        imu = _imu_record(imu_stream, window, convention, default_noise[1])
        window.check(spec.bag, imu_stream, imu.stamps_ns)
        attitude_stamps, attitude, attitude_variance = imu.stamps_ns, imu.quaternion, imu.orientation_variance
    margin = SMOOTHING_MARGIN * NS_PER_S
    low, high = (window.first * NS_PER_S - margin, window.last * NS_PER_S + margin)
    near = (pose.stamps_ns >= low) & (pose.stamps_ns <= high)
    near_attitude = (attitude_stamps >= low) & (attitude_stamps <= high)
    velocity = world_velocity(pose) if _twist_stated(pose_stream) else None
    acceleration = None if imu is None else world_acceleration(imu, gravity)
    motion = recorded_motion(
        _near((pose.stamps_ns, pose.position, pose.position_variance), low, high),
        (attitude_stamps[near_attitude], attitude[near_attitude], attitude_variance[near_attitude]),
        None if velocity is None else _near(velocity, low, high),
        None if acceleration is None else _near(acceleration, low, high),
    )
    until = round((duration + 1.0) * NS_PER_S)
    navigation = navigation_streams(_until(pose, until), None if imu is None else _until(imu, until), gravity)
    source = f"{spec.bag}: {pose_stream.topic} ({pose_stream.msgtype})"
    if spec.imu_topic:
        source += f", {imu_stream.topic} ({imu_stream.msgtype})"
    in_window = [(s.topic, np.array(s.stamps) - origin) for s in streams.values()]
    return RecordedVehicle(
        motion=motion,
        navigation=navigation,
        source=source + f"; {spec.world_convention}/{spec.body_convention}, t = 0 at {spec.start:g} s",
        skipped={f"{s.topic} {reason}": n for s in streams.values() for reason, n in s.skipped.items()},
        gaps={topic: _gaps(stamps) for topic, stamps in in_window},
        rates={topic: _rate(stamps, window) for topic, stamps in in_window},
        stated_position_std=float(np.sqrt(np.median(pose.position_variance[near]))),
        stated_attitude_std=float(np.sqrt(np.median(attitude_variance[near_attitude]))),
        noise_source=_noise_source(pose_stream, imu_stream if spec.imu_topic else None),
    )


def _noise_source(pose: _Stream, imu: _Stream | None) -> tuple[str, str]:
    """Whether the messages state their noise (a covariance > 0) or the scenario's defaults stand in."""
    rows = np.array(pose.rows, dtype=float)
    position = bool(len(rows)) and bool(np.all(rows[:, 7:10] > 0.0))
    attitude_rows = np.array(imu.rows, dtype=float)[:, 10:13] if imu is not None else rows[:, 10:13]
    attitude = bool(len(attitude_rows)) and bool(np.all(attitude_rows > 0.0))
    said = {True: "the messages' covariances", False: "no covariance in the messages: the scenario's"}
    return said[position], said[attitude]


def _near(measurements: Measurements, low: float, high: float) -> Measurements:
    """The measurements stamped within [low, high] [ns]."""
    stamps, values, variances = measurements
    keep = (stamps >= low) & (stamps <= high)
    return stamps[keep], values[keep], variances[keep]


def _twist_stated(stream: _Stream) -> bool:
    """An Odometry stream whose twist states its linear velocity's variance (> 0) in every message:
    a twist without one may be a placeholder (zeros), so the smoother does not take it."""
    if stream.msgtype != ODOMETRY or not stream.rows:
        return False
    return bool(np.all(np.array(stream.rows, dtype=float)[:, 19:22] > 0.0))


def _rate(stamps: np.ndarray, window: _Window) -> float:
    """[Hz] a topic's mean rate over the window (0 with fewer than two messages in it)."""
    inside = stamps[(stamps >= window.first * NS_PER_S) & (stamps <= window.last * NS_PER_S)]
    return float((len(inside) - 1) * NS_PER_S / (inside[-1] - inside[0])) if len(inside) > 1 else 0.0


def _until(record: Any, until_ns: int) -> Any:
    """A record's messages stamped up to ``until_ns``."""
    keep = record.stamps_ns <= until_ns
    values = {
        f.name: (None if getattr(record, f.name) is None else getattr(record, f.name)[keep])
        for f in dataclasses.fields(record)
    }
    return type(record)(**values)


def _absolute(topic: str) -> str:
    return topic if topic.startswith("/") else "/" + topic


def with_recording(scenario: Scenario) -> Scenario:
    """The scenario with its ``vehicle_bag`` read and attached (unchanged without one);
    :class:`VehicleBagError` (a ScenarioError) when the bag cannot give the vehicle."""
    spec = scenario.vehicle_bag
    if spec is None or scenario.recording is not None:
        return scenario
    duration = spec.duration if spec.duration is not None else scenario.duration
    measurement = scenario.measurement
    recording = read_vehicle_bag(spec, duration, (measurement.position_noise, measurement.attitude_noise))
    return scenario.with_changes(vehicle_motion=recording.motion, recording=recording, duration=duration)
