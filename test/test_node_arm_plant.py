"""arm_plant node in-process: convergence, effector pose, deviation, efforts, hold, bad input, status."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import make_executor, ros_context, spin_for, spin_until, wait_for_subscribers
from sensor_msgs.msg import Imu, JointState

from uvm_correction.core.arm import ArmModel, default_urdf_path
from uvm_correction.core.correction import uncorrect
from uvm_correction.core.rotation import matrix_from_quaternion, quaternion_from_angles
from uvm_correction.nodes.arm_plant import ArmPlantNode
from uvm_correction.ros.conversions import (
    imu_to_msg,
    joint_state_to_msg,
    pose_from_msg,
    pose_to_msg,
    stamp_to_ns,
)
from uvm_correction.ros.qos import COMMAND_QOS, SENSOR_QOS, STATE_QOS

NAMESPACE = "/arm_plant_test"
MOUNT = [0.1, -0.2, 0.6]
NAMES = ["joint_1", "joint_2", "joint_3"]
Q_COMMAND = np.array([0.3, 0.4, -0.9])
TARGET = np.array([0.1, 0.0, 1.0])  # P, world
VEHICLE_VELOCITY = np.array([0.01, -0.02, 0.005])  # [m/s], Pc(t) = Pc0 + v (t - t0)
VEHICLE_START = np.array([0.02, -0.01, 0.03])
QUATERNION = quaternion_from_angles(0.04, 0.1, -0.05)
ROTATION = matrix_from_quaternion(QUATERNION)
GRAVITY = 9.81


@dataclass
class Graph:
    executor: SingleThreadedExecutor
    node: ArmPlantNode
    probe: Node
    publishers: dict[str, object]
    received: dict[str, list[object]] = field(default_factory=dict)
    t0_ns: int = 0

    def vehicle_position(self, stamp_ns: int) -> np.ndarray:
        result: np.ndarray = VEHICLE_START + VEHICLE_VELOCITY * (stamp_ns - self.t0_ns) * 1e-9
        return result

    def publish_inputs(self, command: np.ndarray | None) -> None:
        now = self.probe.get_clock().now().nanoseconds
        pub = self.publishers
        if command is not None:
            pub["command"].publish(joint_state_to_msg(now, NAMES, command))  # type: ignore[attr-defined]
        pub["pose"].publish(pose_to_msg(now, "world", self.vehicle_position(now), QUATERNION))  # type: ignore[attr-defined]
        force = ROTATION.T @ np.array([0.0, 0.0, GRAVITY])
        pub["imu"].publish(imu_to_msg(now, "body", QUATERNION, np.zeros(3), force))  # type: ignore[attr-defined]
        pub["target"].publish(pose_to_msg(now, "world", TARGET, [0.0, 0.0, 0.0, 1.0]))  # type: ignore[attr-defined]

    def run(self, duration: float, command: np.ndarray | None = Q_COMMAND) -> None:
        """Publish every input at about 100 Hz for ``duration`` s while spinning."""
        timer = self.probe.create_timer(0.01, lambda: self.publish_inputs(command))
        try:
            spin_for(self.executor, duration, step=0.002)
        finally:
            self.probe.destroy_timer(timer)


def make_graph(ctx: object, overrides: list[Parameter] | None = None) -> Graph:
    node = ArmPlantNode(context=ctx, namespace=NAMESPACE, parameter_overrides=overrides or [])
    probe = Node("probe", context=ctx, namespace=NAMESPACE)  # type: ignore[arg-type]
    publishers = {
        "command": probe.create_publisher(JointState, "ipk/joint_command", COMMAND_QOS),
        "pose": probe.create_publisher(PoseStamped, "truth/vehicle_pose", SENSOR_QOS),
        "imu": probe.create_publisher(Imu, "truth/imu", SENSOR_QOS),
        "target": probe.create_publisher(PoseStamped, "fps/target", SENSOR_QOS),
    }
    graph = Graph(make_executor(ctx, node, probe), node, probe, publishers)  # type: ignore[arg-type]
    for topic, kind in (
        ("joint_states", JointState),
        ("arm/effector_pose", PoseStamped),
        ("arm/deviation", Vector3Stamped),
        ("status", DiagnosticArray),
    ):
        box: list[object] = []
        graph.received[topic] = box
        probe.create_subscription(kind, topic, box.append, STATE_QOS)
    graph.t0_ns = probe.get_clock().now().nanoseconds
    assert wait_for_subscribers(graph.executor, list(publishers.values()))
    return graph


@pytest.fixture
def graph() -> Iterator[Graph]:
    with ros_context() as ctx:
        g = make_graph(ctx)
        try:
            yield g
        finally:
            g.executor.shutdown()
            g.probe.destroy_node()
            g.node.destroy_node()


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel.from_urdf(default_urdf_path(), MOUNT)


def by_stamp(messages: list[object]) -> dict[int, object]:
    return {stamp_to_ns(m.header.stamp): m for m in messages}  # type: ignore[attr-defined]


def test_converges_and_publishes_consistent_world_state(graph: Graph, arm: ArmModel) -> None:
    # The first command sets the initial state: start elsewhere, then command Q_COMMAND.
    graph.run(0.1, command=Q_COMMAND - np.array([0.1, -0.1, 0.1]))
    graph.run(1.4)
    states = graph.received["joint_states"]
    assert len(states) > 100
    last = states[-1]
    assert list(last.name) == NAMES  # type: ignore[attr-defined]
    np.testing.assert_allclose(last.position, Q_COMMAND, atol=2e-3)  # type: ignore[attr-defined]
    assert np.max(np.abs(last.velocity)) < 0.05  # type: ignore[attr-defined]
    for s in states:
        assert len(s.effort) == 3 and all(math.isfinite(v) for v in s.effort)  # type: ignore[attr-defined]
        assert all(math.isfinite(v) for v in [*s.position, *s.velocity])  # type: ignore[attr-defined]
    # Within the URDF effort limits (60 N m): holding still in water costs little (neutral buoyancy).
    assert np.max(np.abs(last.effort)) < 60.0  # type: ignore[attr-defined]

    joints = by_stamp(states)
    poses = by_stamp(graph.received["arm/effector_pose"])
    deviations = by_stamp(graph.received["arm/deviation"])
    common = sorted(set(joints) & set(poses) & set(deviations))
    assert len(common) > 50
    for stamp in common[-50:]:
        q = np.array(joints[stamp].position)  # type: ignore[attr-defined]
        expected = uncorrect(arm.forward(q), graph.vehicle_position(stamp), ROTATION)
        pose = pose_from_msg(poses[stamp])  # type: ignore[arg-type]
        assert pose.frame_id == "world"
        np.testing.assert_allclose(pose.position, expected, atol=1e-6)
        d = deviations[stamp].vector  # type: ignore[attr-defined]
        np.testing.assert_allclose([d.x, d.y, d.z], pose.position - TARGET, atol=1e-6)
        assert deviations[stamp].header.frame_id == "world"  # type: ignore[attr-defined]
    assert spin_until(
        graph.executor,
        lambda: any(
            s.level == DiagnosticStatus.OK and s.name == "arm_plant"
            for a in graph.received["status"]
            for s in a.status  # type: ignore[attr-defined]
        ),
        3.0,
    )


def test_nothing_is_published_before_the_first_command(graph: Graph) -> None:
    graph.run(1.2, command=None)  # the status comes at 1 Hz
    assert graph.received["joint_states"] == []
    statuses = [s for a in graph.received["status"] for s in a.status]  # type: ignore[attr-defined]
    assert statuses and statuses[-1].message == "waiting for ipk/joint_command"
    assert statuses[-1].level == DiagnosticStatus.WARN


def test_initial_positions_are_held_without_commands() -> None:
    q0 = [0.2, 0.5, -1.0]
    with ros_context() as ctx:
        g = make_graph(ctx, [Parameter("initial_positions", value=q0)])
        try:
            g.run(0.3, command=None)
            states = g.received["joint_states"]
            assert len(states) > 20
            for s in states:
                np.testing.assert_array_equal(s.position, q0)  # type: ignore[attr-defined]
                np.testing.assert_array_equal(s.velocity, [0.0, 0.0, 0.0])  # type: ignore[attr-defined]
        finally:
            g.executor.shutdown()
            g.probe.destroy_node()
            g.node.destroy_node()


def test_bad_inputs_are_dropped(graph: Graph) -> None:
    now = graph.probe.get_clock().now().nanoseconds
    bad = joint_state_to_msg(now, NAMES, [0.0, 0.0, 0.0])
    bad.position = [math.nan, 0.0, 0.0]
    graph.publishers["command"].publish(bad)  # type: ignore[attr-defined]
    graph.publishers["command"].publish(joint_state_to_msg(now, ["a", "b", "c"], [0.0, 0.0, 0.0]))  # type: ignore[attr-defined]
    graph.publishers["target"].publish(pose_to_msg(now, "body", TARGET, [0.0, 0.0, 0.0, 1.0]))  # type: ignore[attr-defined]
    assert spin_until(graph.executor, lambda: graph.node.counts["dropped"] >= 3, 3.0)
    spin_for(graph.executor, 0.1)
    assert graph.received["joint_states"] == []
    assert graph.node.plant.accepted == 0
