"""``cmt``: the correction block of the paper's Fig. 3, eq. (2) ``P* = R^T (P - Pc)``.

Subscribes (SENSOR QoS)
    ``fps/target`` (PoseStamped, ``world_frame``): the program point P; its
    orientation is not used.
    ``nav/pose`` (PoseStamped, ``world_frame``): the measured vehicle offset Pc;
    its orientation is not used, because the attitude comes from the gyros
    (as in the paper).
    ``gyro/imu`` (Imu, ``body_frame``): the measured R of eq. (4) as the
    quaternion (x, y, z, w) and the body rates (used to extrapolate).

Publishes
    ``cmt/target`` (PoseStamped, ``body_frame``, COMMAND QoS): P* [m], origin at
    the vehicle centre C, body axes (the arm's mount offset is IPK's business),
    orientation identity, ``header.stamp`` = the stamp of the fps/target it
    corrects. With ``correction_enabled`` false, P* = P (the comparison run of
    the paper's Fig. 6), still stamped and framed as body, and no vehicle
    measurements are needed.
    ``status`` (DiagnosticArray, STATE QoS): at 1 Hz and on change of level or message.

Pairing rule (:class:`~uvm_correction.core.sensor_sync.SensorSync`): every
target is paired with the measurements at its own header stamp t. Each
channel (nav position, gyro attitude) is interpolated when t is bracketed by
two of its samples (linear for Pc, slerp for R), else extrapolated from its
newest samples (Pc linearly from the last two, R by integrating the last body
rate) if t is at most ``max_extrapolation`` past the newest sample. A target
is not corrected, and nothing is published for it, when either channel has
no data or its newest sample is older than ``sensor_timeout`` relative to t
(status STALE), or when t lies beyond the extrapolation bound or before the
kept history (status WARN). Each case is logged as a throttled warning naming
the topic and the age of its newest sample.

Bad input is dropped with a throttled warning naming topic, field and value:
NaN/Inf in a used field, a quaternion whose norm is not 1 within
:data:`~uvm_correction.core.sensor_sync.QUATERNION_NORM_TOLERANCE` (zero norm
included), an orientation covariance marked "not provided" (-1), a wrong
frame id, a sample older than the newest one of its stream. No NaN is ever
published.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import Imu

from uvm_correction.core.correction import correct
from uvm_correction.core.sensor_sync import ChannelResult, Failure, SensorSync, check_quaternion
from uvm_correction.ros.conversions import (
    IDENTITY_QUATERNION,
    NS_PER_S,
    imu_from_msg,
    pose_from_msg,
    pose_to_msg,
)
from uvm_correction.ros.params import ParameterSpec, declare_parameters
from uvm_correction.ros.qos import COMMAND_QOS, SENSOR_QOS
from uvm_correction.ros.runtime import main_entry
from uvm_correction.ros.status import StatusReporter

THROTTLE_S = 1.0
"""Least interval [s] between two warnings of the same kind."""

PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec(
        "correction_enabled",
        True,
        "[bool] apply eq. (2); false publishes P* = P (comparison run without correction)",
    ),
    ParameterSpec(
        "sensor_timeout",
        0.2,
        "[s] nav/gyro data older than this relative to the target stamp is stale",
        minimum=1e-3,
        maximum=10.0,
    ),
    ParameterSpec(
        "max_extrapolation",
        0.05,
        "[s] how far past the newest nav/gyro sample the measurements may be extrapolated",
        minimum=0.0,
        maximum=1.0,
    ),
    ParameterSpec(
        "buffer_duration",
        2.0,
        "[s] history of nav/gyro samples kept for pairing",
        minimum=0.01,
        maximum=60.0,
        read_only=True,
    ),
    ParameterSpec("world_frame", "world", "expected frame id of fps/target and nav/pose", read_only=True),
    ParameterSpec(
        "body_frame", "body", "expected frame id of gyro/imu; frame id of cmt/target", read_only=True
    ),
)

_STALE_FAILURES = (Failure.NO_DATA, Failure.STALE)


def non_finite(fields: dict[str, np.ndarray]) -> str:
    """'' if every field is finite, else 'field <name> = <value>' of the first bad one."""
    for name, value in fields.items():
        arr = np.asarray(value, dtype=float).reshape(-1)
        if not np.all(np.isfinite(arr)):
            shown = float(arr[0]) if arr.size == 1 else arr.tolist()
            return f"field {name} = {shown}"
    return ""


class Cmt(Node):
    """Corrects each program point for the vehicle's measured displacement."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("cmt", **node_kwargs)
        p = declare_parameters(self, PARAMETERS, on_change=self._on_parameters)
        self.correction_enabled = bool(p["correction_enabled"])
        self.world_frame = str(p["world_frame"])
        self.body_frame = str(p["body_frame"])
        self.sync = SensorSync(
            max_extrapolation=float(p["max_extrapolation"]),  # type: ignore[arg-type]
            timeout=float(p["sensor_timeout"]),  # type: ignore[arg-type]
            history=float(p["buffer_duration"]),  # type: ignore[arg-type]
        )
        self.counts = {"published": 0, "not corrected": 0, "rejected input": 0}
        self._last_ages: dict[str, float | None] = {"position": None, "attitude": None}
        self._last_modes = ""
        self._publisher = self.create_publisher(PoseStamped, "cmt/target", COMMAND_QOS)
        self._target_sub = self.create_subscription(PoseStamped, "fps/target", self._on_target, SENSOR_QOS)
        self._nav_sub = self.create_subscription(PoseStamped, "nav/pose", self._on_nav, SENSOR_QOS)
        self._gyro_sub = self.create_subscription(Imu, "gyro/imu", self._on_gyro, SENSOR_QOS)
        self._topics = {"position": self._nav_sub.topic_name, "attitude": self._gyro_sub.topic_name}
        self.status = StatusReporter(self, self._status_values)
        self.status.update(DiagnosticStatus.STALE, f"waiting for {self._target_sub.topic_name}")
        self.get_logger().info(
            f"correcting {self._target_sub.topic_name} -> {self._publisher.topic_name} "
            f"(correction {'enabled' if self.correction_enabled else 'disabled'})"
        )

    def _on_parameters(self, changed: dict[str, object]) -> None:
        if "correction_enabled" in changed:
            self.correction_enabled = bool(changed["correction_enabled"])
        if "sensor_timeout" in changed:
            self.sync.timeout = float(changed["sensor_timeout"])  # type: ignore[arg-type]
        if "max_extrapolation" in changed:
            self.sync.max_extrapolation = float(changed["max_extrapolation"])  # type: ignore[arg-type]

    # -- input --------------------------------------------------------------------------------

    def _reject(self, topic: str, why: str) -> None:
        self.counts["rejected input"] += 1
        self.get_logger().warning(f"{topic}: dropped: {why}", throttle_duration_sec=THROTTLE_S)
        self.status.update(DiagnosticStatus.WARN, f"rejected input on {topic}")

    def _check_frame(self, topic: str, frame_id: str, expected: str) -> bool:
        if frame_id != expected:
            self._reject(topic, f"field header.frame_id = {frame_id!r}, expected {expected!r}")
            return False
        return True

    def _on_nav(self, msg: PoseStamped) -> None:
        topic = self._nav_sub.topic_name
        pose = pose_from_msg(msg)
        if not self._check_frame(topic, pose.frame_id, self.world_frame):
            return
        bad = non_finite({"pose.position": pose.position})
        if bad:
            self._reject(topic, bad)
            return
        admission = self.sync.add_position(pose.stamp_ns, pose.position)
        if not admission.accepted:
            self._reject(topic, f"field header.stamp: {admission.reason}")

    def _on_gyro(self, msg: Imu) -> None:
        topic = self._gyro_sub.topic_name
        imu = imu_from_msg(msg)
        if not self._check_frame(topic, imu.frame_id, self.body_frame):
            return
        bad = non_finite({"orientation": imu.quaternion, "angular_velocity": imu.angular_velocity})
        if bad:
            self._reject(topic, bad)
            return
        if imu.orientation_covariance[0] == -1.0:
            self._reject(topic, "field orientation_covariance[0] = -1 (orientation not provided)")
            return
        why = check_quaternion(imu.quaternion)
        if why:
            self._reject(topic, f"field orientation: {why}")
            return
        admission = self.sync.add_attitude(imu.stamp_ns, imu.quaternion, imu.angular_velocity)
        if not admission.accepted:
            self._reject(topic, f"field header.stamp: {admission.reason}")

    def _on_target(self, msg: PoseStamped) -> None:
        topic = self._target_sub.topic_name
        target = pose_from_msg(msg)
        if not self._check_frame(topic, target.frame_id, self.world_frame):
            return
        bad = non_finite({"pose.position": target.position})
        if bad:
            self._reject(topic, bad)
            return
        if not self.correction_enabled:
            self._publish(target.stamp_ns, target.position, "correction disabled: P* = P")
            return
        result = self.sync.sample_at(target.stamp_ns)
        self._last_ages = {"position": result.position.age_s, "attitude": result.attitude.age_s}
        if result.estimate is None:
            self._not_corrected(target.stamp_ns, result.position, result.attitude)
            return
        corrected = correct(target.position, result.estimate.position, result.estimate.rotation())
        self._last_modes = (
            f"nav {result.estimate.position_mode.value}, gyro {result.estimate.attitude_mode.value}"
        )
        self._publish(target.stamp_ns, corrected, "correcting")

    # -- output -------------------------------------------------------------------------------

    def _not_corrected(self, stamp_ns: int, position: ChannelResult, attitude: ChannelResult) -> None:
        self.counts["not corrected"] += 1
        failing = [(self._topics[name], c) for name, c in (("position", position), ("attitude", attitude))]
        failing = [(topic, c) for topic, c in failing if not c.ok]
        parts = []
        for topic, c in failing:
            age = "no data" if c.age_s is None else f"age {c.age_s:.3f} s"
            parts.append(f"{topic} ({age}): {c.reason}")
        text = "; ".join(parts)
        self.get_logger().warning(
            f"no cmt/target for the target stamped {stamp_ns / NS_PER_S:.3f} s: {text}",
            throttle_duration_sec=THROTTLE_S,
        )
        stale = any(c.failure in _STALE_FAILURES for _, c in failing)
        level = DiagnosticStatus.STALE if stale else DiagnosticStatus.WARN
        topics = ", ".join(topic for topic, _ in failing)
        kind = "stale or missing" if stale else "not usable at the target stamp"
        self.status.update(level, f"{topics} {kind}: not correcting")

    def _publish(self, stamp_ns: int, position: np.ndarray, message: str) -> None:
        try:
            out = pose_to_msg(stamp_ns, self.body_frame, position, IDENTITY_QUATERNION)
        except ValueError as exc:
            self.get_logger().error(f"cmt/target not published: {exc}", throttle_duration_sec=THROTTLE_S)
            self.status.update(DiagnosticStatus.ERROR, "corrected target not finite")
            return
        self._publisher.publish(out)
        self.counts["published"] += 1
        self.status.update(DiagnosticStatus.OK, message)

    def _status_values(self) -> dict[str, str]:
        values = {k: str(v) for k, v in self.counts.items()}
        values["correction_enabled"] = str(self.correction_enabled)
        for name, topic in self._topics.items():
            age = self._last_ages[name]
            values[f"{topic} age at last target"] = "none" if age is None else f"{age:.4f} s"
        values["pairing"] = self._last_modes or "none yet"
        return values


def main(args: list[str] | None = None) -> None:
    """Console entry point ``cmt``."""
    main_entry(Cmt, args)


if __name__ == "__main__":
    main()
