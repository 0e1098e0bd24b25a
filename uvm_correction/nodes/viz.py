"""``viz``: markers of the vehicle, the arm, the path and the error, for Foxglove or RViz.

Topics
    in  ``joint_states`` (JointState, STATE QoS): the plant's q [rad], names of the arm's joints.
    in  ``truth/vehicle_pose`` (PoseStamped, ``world_frame``, SENSOR QoS): Pc and R.
    in  ``fps/target`` (PoseStamped, ``world_frame``, SENSOR QoS): P(t).
    out ``viz/markers`` (MarkerArray, ``world_frame``, STATE QoS) at ``rate``: the scene of
        :mod:`uvm_correction.core.runners.scene` (path, effector trace, target, vehicle axes,
        arm links, deviation arrow ``deviation_scale`` times its length, eps label); the
        path is sent once a second (markers persist until replaced).
    out ``/tf`` and latched ``/tf_static`` (tf2_msgs/TFMessage), only where ``tf2_msgs``
        imports and ``publish_tf`` is true: ``world_frame -> body_frame`` (the truth),
        ``body_frame ->`` the URDF root (the mount) and every link of the URDF. Without
        ``tf2_msgs`` (this project's wheels) the node says so once; ``bag_viz`` adds the
        same transforms to a recorded bag.
    out ``viz/eps`` (std_msgs/Float64) at ``rate``: |P_k - P(t)| [m] of the tick, for a plot
        (``bag_viz`` adds the same topic to a bag from every ``arm/deviation``).
    out ``status`` (DiagnosticArray): 1 Hz and on change.

Cost
    The subscriptions take the serialized messages (``raw``) and keep the newest few; only
    a tick (``rate``, 10 Hz by default) deserialises the ones it uses. The 100 Hz input
    streams therefore cost a callback each and nothing more (``bench/bench_viz.py``).

Each tick places the arm at the newest joint state, with the truth and P(t) interpolated
to its stamp (extrapolated at most ``max_extrapolation``). A tick with no joint state yet,
or a truth older than ``max_extrapolation``, publishes nothing (status WARN naming the
topic). Bad input (wrong frame, joint names, non-finite values) is refused with a
throttled warning naming topic and field; nothing non-finite is published.
"""

from __future__ import annotations

import math
import struct
from collections import deque
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, TransformStamped
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from uvm_correction.core.arm.kinematic_tree import FrameTransform, arm_transforms, frame_transform
from uvm_correction.core.rotation import matrix_from_quaternion
from uvm_correction.core.vehicle.stamp_check import FaultLog
from uvm_correction.ros.arm_params import ARM_PARAMETERS, arm_from_parameters
from uvm_correction.ros.conversions import (
    frame_problem,
    ns_to_stamp,
    pose_from_msg,
    stamp_to_ns,
)
from uvm_correction.ros.markers import (
    EPS_TOPIC,
    MARKERS_TOPIC,
    MarkerOutput,
    marker_from_shape,
    scene_from_parameters,
    scene_parameters,
)
from uvm_correction.ros.params import ParameterSpec, declare_parameters
from uvm_correction.ros.qos import LATCHED_QOS, SENSOR_QOS, STATE_QOS
from uvm_correction.ros.readiness import READY_KEY, ready_text
from uvm_correction.ros.runtime import node_main
from uvm_correction.ros.status import StatusReporter

__all__ = ["EPS_TOPIC", "MARKERS_TOPIC", "VizNode", "marker_from_shape", "pose_from_cdr", "tf_message_class"]

JOINTS, TRUTH, TARGET = "joint_states", "truth/vehicle_pose", "fps/target"
KEEP = 3
"""Newest serialized samples kept per world-side stream (they bracket the joint stamp)."""
WARN_THROTTLE = 1.0

PARAMETERS = (
    ParameterSpec(
        "rate", 10.0, "rate of viz/markers (and /tf) [Hz]", minimum=1.0, maximum=60.0, read_only=True
    ),
    *scene_parameters(),
    ParameterSpec(
        "max_extrapolation",
        0.1,
        "truth and P(t) are extrapolated at most this past their newest "
        "sample; older truth stops the markers [s]",
        minimum=1e-3,
        maximum=1.0,
        read_only=True,
    ),
    ParameterSpec(
        "publish_tf", True, "also publish /tf and /tf_static where tf2_msgs imports [-]", read_only=True
    ),
    *ARM_PARAMETERS,
    ParameterSpec.world_frame("frame id of world-frame topics [-]"),
    ParameterSpec.body_frame("frame id of the vehicle's body frame [-]"),
)


_CDR_LE = b"\x00\x01"
_POSE = struct.Struct("<7d")


def pose_from_cdr(raw: bytes) -> tuple[int, str, np.ndarray, np.ndarray]:
    """(stamp [ns], frame id, position, quaternion xyzw) of a serialized PoseStamped.

    Little-endian CDR (what every DDS of this project writes) is read directly, about 50 times
    faster than rclpy's deserialisation of the message; anything else goes through rclpy."""
    if raw[:2] != _CDR_LE:
        pose = pose_from_msg(deserialize_message(raw, PoseStamped))
        return pose.stamp_ns, "", pose.position, pose.quaternion  # frame checked by the caller's fallback
    sec, nanosec, length = struct.unpack_from("<iII", raw, 4)
    frame = raw[16 : 16 + length - 1].decode("utf-8", "replace")
    offset = 16 + length
    offset += -(offset - 4) % 8  # the doubles are 8-aligned from the start of the payload
    values = np.array(_POSE.unpack_from(raw, offset))
    return sec * 1_000_000_000 + nanosec, frame, values[:3], values[3:]


def tf_message_class() -> Any | None:
    """``tf2_msgs.msg.TFMessage`` where it imports, else None."""
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:
        return None
    return TFMessage


def transform_msg(edge: FrameTransform, stamp_ns: int) -> TransformStamped:
    msg = TransformStamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = edge.parent
    msg.child_frame_id = edge.child
    t, q = edge.translation, edge.quaternion
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = (
        float(v) for v in t
    )
    r = msg.transform.rotation
    r.x, r.y, r.z, r.w = (float(v) for v in q)
    return msg


class VizNode(Node):
    """Builds the scene at ``rate`` from the newest joint state, truth and target (module text)."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("viz", **node_kwargs)
        p = declare_parameters(self, PARAMETERS)
        arm = arm_from_parameters(p)
        self.warnings = FaultLog(self.get_logger().warning, throttle=WARN_THROTTLE)
        self.output = MarkerOutput(
            self, scene_from_parameters(p, arm), p.str("world_frame"), self.warnings.warn
        )
        self.scene = self.output.scene
        tree, mount = self.scene.tree, self.scene.root_in_body
        self.joint_names = list(arm.joint_names)
        self.world_frame, self.body_frame = p.str("world_frame"), p.str("body_frame")
        self.max_extrapolation = p.float("max_extrapolation")
        self._joints: bytes | None = None
        self._truth: deque[bytes] = deque(maxlen=KEEP)
        self._target: deque[bytes] = deque(maxlen=KEEP)
        self.counts = {"ticks": 0, "marker arrays": 0, "transforms": 0, "refused": 0}
        self._waiting = f"waiting for {JOINTS}"
        self.create_subscription(JointState, JOINTS, self._on_joints, STATE_QOS, raw=True)
        self.create_subscription(PoseStamped, TRUTH, self._on_truth, SENSOR_QOS, raw=True)
        self.create_subscription(PoseStamped, TARGET, self._on_target, SENSOR_QOS, raw=True)
        self._tf_class = tf_message_class() if p.bool("publish_tf") else None
        self._static, self._moving = arm_transforms(tree, self.body_frame, mount, set(self.joint_names))
        if self._tf_class is not None:
            self._tf = self.create_publisher(self._tf_class, "/tf", 100)
            static_pub = self.create_publisher(self._tf_class, "/tf_static", LATCHED_QOS)
            now = self.get_clock().now().nanoseconds
            static_pub.publish(self._tf_class(transforms=[transform_msg(e, now) for e in self._static]))
            self._static_pub = static_pub  # kept alive: latched for late subscribers
        elif p.bool("publish_tf"):
            self.get_logger().info("tf2_msgs does not import here: no /tf (bag_viz adds it to recorded bags)")
        self.status = StatusReporter(self, self._status_values)
        self.create_timer(1.0 / p.float("rate"), self._on_timer)
        scale = self.scene.settings.deviation_scale
        self.get_logger().info(
            f"{MARKERS_TOPIC} at {p.float('rate'):g} Hz, deviation arrow x{scale:g}, "
            f"arm {arm.urdf_path} joints {self.joint_names}"
        )

    def _on_joints(self, raw: bytes) -> None:
        self._joints = raw

    def _on_truth(self, raw: bytes) -> None:
        self._truth.append(raw)

    def _on_target(self, raw: bytes) -> None:
        self._target.append(raw)

    # -- input ----------------------------------------------------------------------------------

    def _refuse(self, topic: str, field: str, text: str) -> None:
        self.counts["refused"] += 1
        self.warnings.warn(f"{topic} {field}", f"rejected {topic}: {text}")

    def _samples(self, raws: deque[bytes], topic: str) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """The kept samples of a pose stream as (t [s], position, unit quaternion), oldest first;
        a wrong frame, a non-finite value or a quaternion far from unit norm is refused."""
        out = []
        for raw in list(raws):
            stamp_ns, frame, position, quaternion = pose_from_cdr(raw)
            if raw[:2] != _CDR_LE:
                frame = deserialize_message(raw, PoseStamped).header.frame_id
            problem = frame_problem(frame, self.world_frame)
            if problem is not None:
                self._refuse(topic, problem.field, problem.text(topic))
                continue
            norm = float(np.linalg.norm(quaternion))
            if not (np.all(np.isfinite(position)) and 0.5 < norm < 1.5):
                values = [*position.tolist(), *quaternion.tolist()]
                self._refuse(topic, "pose", f"{values} is not finite or not a rotation")
                continue
            out.append((stamp_ns * 1e-9, position, quaternion / norm))
        out.sort(key=lambda sample: sample[0])
        return out

    def _at(
        self, samples: list[tuple[float, np.ndarray, np.ndarray]], t: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Position and quaternion at ``t``: linear between the bracketing samples (normalised
        quaternion blend: 10 ms apart the difference to slerp is far below a drawn pixel),
        extrapolated from the newest two at most ``max_extrapolation``."""
        if len(samples) == 1 or t <= samples[0][0]:
            return samples[0][1], samples[0][2]
        j = next((i for i, sample in enumerate(samples) if sample[0] >= t), len(samples) - 1)
        (ta, pa, qa), (tb, pb, qb) = samples[max(0, j - 1)], samples[j]
        if tb <= ta:
            return pb, qb
        f = (min(t, tb + self.max_extrapolation) - ta) / (tb - ta)
        qb = qb if float(np.dot(qa, qb)) >= 0.0 else -qb
        q = qa + f * (qb - qa)
        return pa + f * (pb - pa), q / np.linalg.norm(q)

    def _positions(self, msg: JointState) -> dict[str, float] | None:
        names, values = list(msg.name), [float(v) for v in msg.position]
        if not names and len(values) == len(self.joint_names):
            names = self.joint_names
        missing = [j for j in self.joint_names if j not in names]
        if missing or len(values) != len(names):
            self._refuse(
                JOINTS, "name", f"names {names} with {len(values)} positions lack {missing or 'values'}"
            )
            return None
        if not all(map(math.isfinite, values)):
            self._refuse(JOINTS, "position", f"non-finite positions {values}")
            return None
        return dict(zip(names, values, strict=True))

    # -- output ---------------------------------------------------------------------------------

    def _on_timer(self) -> None:
        self.counts["ticks"] += 1
        if self._joints is None:
            self._set_waiting(f"waiting for {JOINTS}")
            return
        joint_msg = deserialize_message(self._joints, JointState)
        positions = self._positions(joint_msg)
        truth = self._samples(self._truth, TRUTH)
        stamp_ns = stamp_to_ns(joint_msg.header.stamp)
        t = stamp_ns * 1e-9
        if positions is None:
            return
        if not truth or t - truth[-1][0] > self.max_extrapolation:
            self._set_waiting(f"{TRUTH} {'stale' if truth else 'not received'}: no markers")
            return
        position, quaternion = self._at(truth, t)
        targets = self._samples(self._target, TARGET)
        fresh = bool(targets) and t - targets[-1][0] <= self.max_extrapolation
        target = self._at(targets, t)[0] if fresh else None
        sample = self.output.draw(stamp_ns, positions, position, matrix_from_quaternion(quaternion), target)
        if sample is None:
            return
        self.counts["marker arrays"] += 1
        if self._tf_class is not None:
            edges = [frame_transform(self.world_frame, self.body_frame, sample.body_pose)]
            edges += [
                frame_transform(j.parent, j.child, j.transform(positions[j.name])) for j in self._moving
            ]
            self._tf.publish(self._tf_class(transforms=[transform_msg(e, stamp_ns) for e in edges]))
            self.counts["transforms"] += 1
        self._set_waiting("" if target is not None else f"{TARGET} stale or not received: no deviation")

    def _set_waiting(self, why: str) -> None:
        self._waiting = why
        level = DiagnosticStatus.WARN if why else DiagnosticStatus.OK
        self.status.update(level, why or "drawing")

    def _status_values(self) -> dict[str, str]:
        values = {k: str(v) for k, v in self.counts.items()}
        values["tf"] = "published" if self._tf_class is not None else "off (no tf2_msgs or publish_tf false)"
        values["suppressed warnings"] = str(self.warnings.suppressed)
        values[READY_KEY] = ready_text(None)
        return values


main = node_main(VizNode, "viz")


if __name__ == "__main__":
    main()
