"""viz node in-process: the markers follow joint_states, truth and P(t); bad input publishes nothing."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import make_executor, ros_context, spin_until, wait_for_subscribers
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from uvm_correction.core.correction.transform import uncorrect
from uvm_correction.core.rotation import matrix_from_quaternion, quaternion_from_angles
from uvm_correction.nodes.viz import MARKERS_TOPIC, VizNode, tf_message_class
from uvm_correction.ros.arm_params import load_arm
from uvm_correction.ros.conversions import joint_state_to_msg, pose_to_msg
from uvm_correction.ros.qos import SENSOR_QOS, STATE_QOS

NAMESPACE = "/viz_test"
MOUNT = [0.1, -0.2, 0.6]
NAMES = ["joint_1", "joint_2", "joint_3"]
Q = np.array([0.3, 0.4, -0.9])
VEHICLE = np.array([0.05, -0.02, 0.01])
ATTITUDE = quaternion_from_angles(0.02, -0.01, 0.03)
SCALE = 100.0


class Probe:
    def __init__(self, ctx: Context) -> None:
        self.node = Node("viz_probe", namespace=NAMESPACE, context=ctx)
        self.joints = self.node.create_publisher(JointState, "joint_states", STATE_QOS)
        self.truth = self.node.create_publisher(PoseStamped, "truth/vehicle_pose", SENSOR_QOS)
        self.target = self.node.create_publisher(PoseStamped, "fps/target", SENSOR_QOS)
        self.arrays: list[MarkerArray] = []
        self.node.create_subscription(MarkerArray, MARKERS_TOPIC, self.arrays.append, STATE_QOS)

    def publish(self, stamp_ns: int, q: np.ndarray, target: np.ndarray) -> None:
        for dt in (-10_000_000, 0):  # two truth samples bracket-or-end at the joint stamp
            self.truth.publish(pose_to_msg(stamp_ns + dt, "world", VEHICLE, ATTITUDE))
            self.target.publish(pose_to_msg(stamp_ns + dt, "world", target, [0.0, 0.0, 0.0, 1.0]))
        self.joints.publish(joint_state_to_msg(stamp_ns, NAMES, q, np.zeros(3), None))


@pytest.fixture
def graph() -> Iterator[tuple[VizNode, Probe, Executor]]:
    with ros_context() as ctx:
        node = VizNode(
            context=ctx,
            namespace=NAMESPACE,
            parameter_overrides=[
                Parameter("rate", value=20.0),
                Parameter("deviation_scale", value=SCALE),
                Parameter("mount_position", value=MOUNT),
            ],
        )
        probe = Probe(ctx)
        executor = make_executor(ctx, node, probe.node)
        assert wait_for_subscribers(executor, [probe.joints, probe.truth, probe.target], timeout=10.0), (
            "viz did not subscribe to joint_states, truth/vehicle_pose and fps/target"
        )
        yield node, probe, executor
        node.destroy_node()
        probe.node.destroy_node()


def _by_namespace(array: MarkerArray) -> dict[str, Marker]:
    return {m.ns: m for m in array.markers}


def _points(marker: Marker) -> np.ndarray:
    return np.array([(p.x, p.y, p.z) for p in marker.points])


def test_markers_place_the_arm_target_and_scaled_deviation(graph: tuple[VizNode, Probe, Executor]) -> None:
    node, probe, executor = graph
    arm = load_arm("", MOUNT)
    rotation = matrix_from_quaternion(ATTITUDE)
    effector = uncorrect(arm.forward(Q), VEHICLE, rotation)
    target = effector - np.array([0.001, -0.002, 0.0005])  # eps 2.29 mm
    stamp = node.get_clock().now().nanoseconds
    probe.publish(stamp, Q, target)
    assert spin_until(executor, lambda: any("deviation" in _by_namespace(a) for a in probe.arrays), 10.0), (
        f"no viz/markers with a deviation arrow; got {len(probe.arrays)} arrays"
    )
    markers = _by_namespace(next(a for a in probe.arrays if "deviation" in _by_namespace(a)))
    assert {"path", "trace", "effector", "vehicle", "arm", "target", "deviation", "label"} <= set(markers)
    for marker in markers.values():
        assert marker.header.frame_id == "world"
        values = [*(c for p in marker.points for c in (p.x, p.y, p.z)), marker.pose.position.x]
        assert all(math.isfinite(v) for v in values)
    sphere = markers["effector"].pose.position
    assert np.linalg.norm(np.array([sphere.x, sphere.y, sphere.z]) - effector) < 1e-9
    # the arm's line list ends at the effector link: its last segment's end is the tool point
    arm_points = _points(markers["arm"])
    assert np.min(np.linalg.norm(arm_points - effector, axis=1)) < 1e-9
    tail, head = _points(markers["deviation"])
    assert np.linalg.norm(tail - target) < 1e-9
    deviation = effector - target
    assert np.linalg.norm(head - tail) == pytest.approx(SCALE * np.linalg.norm(deviation), rel=1e-9)
    assert "x100" in markers["label"].text and "2.291 mm" in markers["label"].text
    origin = _points(markers["vehicle"])[0]
    assert np.linalg.norm(origin - VEHICLE) < 1e-12
    # the path marker runs along the program curve x = 0.3 sin(7y) + 0.1, z = 1
    path = _points(markers["path"])
    assert np.max(np.abs(path[:, 0] - (0.3 * np.sin(7 * path[:, 1]) + 0.1))) < 1e-12
    assert np.all(path[:, 2] == 1.0)


def test_non_finite_joints_publish_nothing_and_are_counted(graph: tuple[VizNode, Probe, Executor]) -> None:
    node, probe, executor = graph
    stamp = node.get_clock().now().nanoseconds
    msg = joint_state_to_msg(stamp, NAMES, Q, np.zeros(3), None)
    msg.position[1] = float("nan")
    for dt in (-10_000_000, 0):
        probe.truth.publish(pose_to_msg(stamp + dt, "world", VEHICLE, ATTITUDE))
    probe.joints.publish(msg)
    assert spin_until(executor, lambda: node.counts["refused"] > 0, 10.0), "NaN joint state not refused"
    assert node.counts["marker arrays"] == 0 and not probe.arrays


def test_tf_is_published_where_tf2_msgs_imports(graph: tuple[VizNode, Probe, Executor]) -> None:
    tf_class = tf_message_class()
    if tf_class is None:
        pytest.skip("tf2_msgs does not import here (no wheel): bag_viz covers /tf (test_bag_viz.py)")
    node, probe, executor = graph
    received: list[Any] = []  # tf2_msgs TFMessage, imported at run time
    probe.node.create_subscription(tf_class, "/tf", received.append, 100)
    stamp = node.get_clock().now().nanoseconds
    probe.publish(stamp, Q, np.zeros(3))
    assert spin_until(executor, lambda: bool(received), 10.0), "no /tf from viz"
    frames = {(t.header.frame_id, t.child_frame_id) for t in received[0].transforms}
    assert ("world", "body") in frames and ("arm_base", "link_1") in frames
