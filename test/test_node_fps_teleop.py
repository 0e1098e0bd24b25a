"""fps in teleop, in-process: engages at the effector's world pose, follows a world twist, refuses bad
twists (naming the field, the target holding), turns a body twist with the vehicle's attitude and
hands back to the program without a jump."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import make_executor, ros_context, spin_until, wait_for_subscribers
from sensor_msgs.msg import Imu

from uvm_correction.nodes.fps import Fps
from uvm_correction.ros.conversions import imu_to_msg, pose_to_msg
from uvm_correction.ros.qos import SENSOR_QOS, STATE_QOS

VEHICLE = (1.0, 0.0, 0.0)
YAW = math.pi / 2
YAW_Q = (0.0, 0.0, math.sin(YAW / 2), math.cos(YAW / 2))
EFFECTOR_BODY = (0.0, 0.4, 0.5)
EFFECTOR_WORLD = (0.6, 0.0, 0.5)  # yawed by 90 degrees: body y is world -x
TIMEOUT = 8.0


@dataclass
class Graph:
    executor: Executor
    fps: Fps
    probe: Node
    targets: list[PoseStamped] = field(default_factory=list)
    status: list[DiagnosticArray] = field(default_factory=list)

    def now_ns(self) -> int:
        return int(self.probe.get_clock().now().nanoseconds)

    def position(self) -> np.ndarray:
        p = self.targets[-1].pose.position
        return np.array([p.x, p.y, p.z])

    def fps_status(self) -> tuple[bytes, str, dict[str, str]]:
        s = [st for array in self.status for st in array.status if st.name == "fps"][-1]
        return s.level, s.message, {v.key: v.value for v in s.values}

    def spin_until(self, predicate: object, what: str, timeout: float = TIMEOUT) -> None:
        assert spin_until(self.executor, predicate, timeout), f"timed out waiting for {what}"  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def graph() -> Iterator[Graph]:
    with ros_context() as ctx:
        overrides = {"source": "teleop", "start_time": time.time() - 0.5, "rate": 100.0}
        fps = Fps(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
        probe = Node("probe", context=ctx)
        g = Graph(make_executor(ctx, fps, probe), fps, probe)
        probe.create_subscription(PoseStamped, "fps/target", g.targets.append, SENSOR_QOS)
        probe.create_subscription(DiagnosticArray, "status", g.status.append, STATE_QOS)
        nav = probe.create_publisher(PoseStamped, "nav/pose", SENSOR_QOS)
        gyro = probe.create_publisher(Imu, "gyro/imu", SENSOR_QOS)
        effector = probe.create_publisher(PoseStamped, "ipk/effector_pose", SENSOR_QOS)
        twist = probe.create_publisher(TwistStamped, "fps/twist", 10)
        g.twist_publisher = twist  # type: ignore[attr-defined]

        def vehicle() -> None:
            now = g.now_ns()
            nav.publish(pose_to_msg(now, "world", VEHICLE, (0.0, 0.0, 0.0, 1.0)))
            gyro.publish(imu_to_msg(now, "body", YAW_Q, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81)))
            effector.publish(pose_to_msg(now, "body", EFFECTOR_BODY, (0.0, 0.0, 0.0, 1.0)))

        probe.create_timer(0.01, vehicle)
        assert wait_for_subscribers(g.executor, [nav, gyro, effector, twist], timeout=TIMEOUT)
        try:
            yield g
        finally:
            g.executor.shutdown()
            fps.destroy_node()
            probe.destroy_node()


def _send(g: Graph, frame: str, linear: tuple[float, float, float], duration: float, **header: int) -> None:
    """Publish a twist at 50 Hz for ``duration`` s (spinning meanwhile)."""
    end = time.monotonic() + duration
    while True:
        msg = TwistStamped()
        msg.header.frame_id = frame
        stamp = header.get("stamp_ns", g.now_ns())
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = linear
        g.twist_publisher.publish(msg)  # type: ignore[attr-defined]
        deadline = time.monotonic() + 0.02
        while time.monotonic() < deadline:
            g.executor.spin_once(timeout_sec=0.005)
        if time.monotonic() >= end:
            return


def _at_rest(g: Graph) -> bool:
    return bool(g.status) and g.fps_status()[2].get("teleop velocity [m/s]") == "(0.0000, 0.0000, 0.0000)"


def test_engages_at_the_effector_in_the_world(graph: Graph) -> None:
    graph.spin_until(lambda: len(graph.targets) > 20 and bool(graph.status), "fps/target")
    graph.spin_until(lambda: "engaged at [m]" in graph.fps_status()[2], "engagement in fps's status")
    np.testing.assert_allclose(graph.position(), EFFECTOR_WORLD, atol=1e-9)
    assert graph.fps_status()[2]["source"] == "teleop"


def test_a_world_twist_moves_the_target_along_world_x(graph: Graph) -> None:
    before = graph.position()
    _send(graph, "world", (0.05, 0.0, 0.0), 0.5)
    graph.spin_until(lambda: _at_rest(graph), "the target at rest")
    moved = graph.position() - before
    # 0.5 s of twists (+ the 0.1 s time-out); spin jitter decides the exact count: measured 27-30 mm
    assert 0.02 < moved[0] < 0.04 and abs(moved[1]) < 1e-9 and abs(moved[2]) < 1e-9


def test_a_body_twist_follows_the_vehicle_axes(graph: Graph) -> None:
    before = graph.position()
    _send(graph, "body", (0.05, 0.0, 0.0), 0.3)
    graph.spin_until(lambda: _at_rest(graph), "the target at rest")
    moved = graph.position() - before
    assert moved[1] > 0.01 and abs(moved[0]) < 1e-9  # body x is world y at 90 degrees of yaw


@pytest.mark.parametrize(
    ("frame", "linear", "stamp_offset", "field_name"),
    [
        ("world", (math.nan, 0.0, 0.0), 0.0, "twist.linear.x"),
        ("world", (0.0, math.inf, 0.0), 0.0, "twist.linear.y"),
        ("base_link", (0.05, 0.0, 0.0), 0.0, "header.frame_id"),
        ("world", (0.05, 0.0, 0.0), -5.0, "behind this node's clock"),
        ("world", (0.05, 0.0, 0.0), 5.0, "ahead of this node's clock"),
    ],
)
def test_bad_twists_are_refused_naming_the_field_and_the_target_holds(
    graph: Graph, frame: str, linear: tuple[float, float, float], stamp_offset: float, field_name: str
) -> None:
    graph.spin_until(lambda: _at_rest(graph), "the target at rest")
    before = graph.position()
    refused = int(graph.fps_status()[2]["twists refused"])
    stamp = graph.now_ns() + int(stamp_offset * 1e9)
    _send(graph, frame, linear, 0.2, stamp_ns=stamp)
    graph.spin_until(lambda: int(graph.fps_status()[2]["twists refused"]) > refused, "the refusal counted")
    level, message, values = graph.fps_status()
    assert level == b"\x01" and "twists refused" in message, message
    assert field_name in values["last refused twist"], values
    np.testing.assert_array_equal(graph.position(), before)


def test_switching_to_the_program_blends_without_a_jump(graph: Graph) -> None:
    start = len(graph.targets)
    graph.fps.set_parameters([Parameter("source", value="program")])
    graph.spin_until(lambda: len(graph.targets) > start + 150, "targets after the switch")
    points = np.array(
        [[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in graph.targets[start:]]
    )
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    # the blend keeps within max_linear_speed (0.1 m/s; 1 mm a tick at 100 Hz) plus the path's speed
    # (0.1 m/s): measured at most 1.6 mm a tick
    assert steps.max() < 2.5e-3, steps.max()
    assert graph.fps_status()[2]["source"] == "program"
