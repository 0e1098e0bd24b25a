"""ipk node in-process: DK round trip, URDF names, unreachable targets, dropped bad input, status."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.publisher import Publisher
from ros_helpers import make_executor, ros_context, spin_for, spin_until, wait_for_subscribers
from sensor_msgs.msg import JointState

from uvm_correction.core.arm.closed_form import ArmModel, default_urdf_path
from uvm_correction.nodes.ipk import Ipk
from uvm_correction.ros.conversions import pose_to_msg, stamp_to_ns
from uvm_correction.ros.qos import COMMAND_QOS, STATE_QOS

NAMESPACE = "/ipk_test"
MOUNT = [0.1, -0.2, 0.6]
IDENTITY = [0.0, 0.0, 0.0, 1.0]


@dataclass
class Graph:
    executor: Executor
    node: Ipk
    publisher: Publisher
    commands: list[JointState]
    statuses: list[DiagnosticStatus]

    def send(self, stamp_ns: int, position: list[float], frame: str = "body") -> None:
        msg = PoseStamped()
        msg.header.frame_id = frame
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = position
        msg.pose.orientation.w = 1.0
        self.publisher.publish(msg)

    def wait_commands(self, count: int) -> bool:
        """Spin until ``count`` ipk/joint_command arrived; fails naming them after 5 s."""
        assert spin_until(self.executor, lambda: len(self.commands) >= count, timeout=5.0), (
            f"{count} ipk/joint_command; got {len(self.commands)}"
        )
        return True


@pytest.fixture
def graph() -> Iterator[Graph]:
    with ros_context() as ctx:
        node = Ipk(context=ctx, namespace=NAMESPACE)
        probe = Node("probe", context=ctx, namespace=NAMESPACE)
        commands: list[JointState] = []
        statuses: list[DiagnosticStatus] = []
        probe.create_subscription(JointState, "ipk/joint_command", commands.append, COMMAND_QOS)

        def on_status(msg: DiagnosticArray) -> None:
            statuses.extend(msg.status)

        probe.create_subscription(DiagnosticArray, "status", on_status, STATE_QOS)
        publisher = probe.create_publisher(PoseStamped, "cmt/target", COMMAND_QOS)
        executor = make_executor(ctx, node, probe)
        assert wait_for_subscribers(executor, [publisher])
        try:
            yield Graph(executor, node, publisher, commands, statuses)
        finally:
            executor.shutdown()
            probe.destroy_node()
            node.destroy_node()


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel.from_urdf(default_urdf_path(), MOUNT)


def test_target_of_a_known_configuration_gives_it_back(graph: Graph, arm: ArmModel) -> None:
    q = np.array([0.3, 0.4, -0.9])
    stamp = 1_234_567_890_123
    graph.send(stamp, arm.forward(q).tolist())
    assert graph.wait_commands(1)
    command = graph.commands[0]
    assert list(command.name) == list(arm.joint_names)
    assert stamp_to_ns(command.header.stamp) == stamp
    assert len(command.velocity) == 0 and len(command.effort) == 0
    np.testing.assert_allclose(arm.forward(np.array(command.position)), arm.forward(q), atol=1e-9)
    np.testing.assert_allclose(command.position, q, atol=1e-9)


def test_unreachable_target_gives_a_finite_nearest_solution(graph: Graph, arm: ArmModel) -> None:
    far = (arm.shoulder_position + np.array([0.0, 3.0, 0.0])).tolist()
    graph.send(1_000, far)
    assert graph.wait_commands(1)
    q = np.array(graph.commands[0].position)
    assert np.all(np.isfinite(q))
    miss = float(np.linalg.norm(arm.forward(q) - np.array(far)))
    assert math.isclose(miss, 3.0 - arm.outer_radius, abs_tol=1e-9)
    assert graph.node.counts["unreachable"] == 1
    assert spin_until(
        graph.executor, lambda: any(s.level == DiagnosticStatus.WARN for s in graph.statuses), 5.0
    ), "an ipk status at WARN for the unreachable target"


def test_nan_and_wrong_frame_targets_are_dropped(graph: Graph, arm: ArmModel) -> None:
    good = arm.forward(np.array([0.1, 0.2, -0.5])).tolist()
    graph.send(1_000, [math.nan, good[1], good[2]])
    graph.send(2_000, good, frame="world")
    graph.send(3_000, good)
    assert graph.wait_commands(1)
    # The two bad targets went first; 0.2 s more (in-process delivery takes ~1 ms): no command for them.
    spin_for(graph.executor, 0.2)
    assert len(graph.commands) == 1
    assert stamp_to_ns(graph.commands[0].header.stamp) == 3_000
    assert graph.node.counts["dropped"] == 2
    assert all(math.isfinite(v) for v in graph.commands[0].position)


def test_branch_continuity_over_a_stream(graph: Graph, arm: ArmModel) -> None:
    qs = [np.array([0.2, 0.3, -0.8]) + s * np.array([0.2, -0.1, 0.3]) for s in np.linspace(0, 1, 20)]
    for i, q in enumerate(qs):  # one at a time: COMMAND_QOS keeps the last 10 only
        stamp = 1_000_000_000 + 100_000_000 * i  # 10 Hz: at most 0.16 rad/s, within every limit
        graph.publisher.publish(pose_to_msg(stamp, "body", arm.forward(q), IDENTITY))
        assert graph.wait_commands(i + 1)
    received = np.array([c.position for c in graph.commands])
    np.testing.assert_allclose(received, np.array(qs), atol=1e-9)
