"""ipk's ros2_control outputs in-process, against the controller doubles of test/doubles.

The Alpha 5 class arm of config/alpha5_graph.yaml with the joint prefix ``alpha_`` and a
permuted ``controller_joints``: the forward command's values and order, the JointTrajectory's
shape, the QoS a default subscriber matches, the hold on stale targets (one message, status
STALE, then nothing until a fresh target, which resumes within the limits), the velocity
interface's zero hold, and ``ipk/effector_pose`` from measured joints given by name.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from doubles.common import SYSTEM_DEFAULT_QOS
from doubles.forward_controller import ForwardControllerDouble
from doubles.trajectory_controller import TrajectoryControllerDouble
from geometry_msgs.msg import PoseStamped
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import REPO_ROOT, make_executor, ros_context, spin_until, wait_for_subscribers
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from uvm_correction.core.arm.ik_stage import IkStage
from uvm_correction.core.arm.serial_arm import SerialArm
from uvm_correction.core.rotation import matrix_from_quaternion
from uvm_correction.nodes.ipk import PARAMETERS, Ipk
from uvm_correction.params_file import load_params_file, node_values
from uvm_correction.ros.arm_params import arm_from_parameters
from uvm_correction.ros.conversions import pose_from_msg, pose_to_msg, stamp_to_ns
from uvm_correction.ros.params import ParameterError, validate
from uvm_correction.ros.qos import COMMAND_QOS, STATE_QOS

NAMESPACE = "/ipk_outputs_test"
PREFIX = "alpha_"
CONTROLLER_JOINTS = ["alpha_axis_c", "alpha_axis_e", "alpha_axis_b", "alpha_axis_d"]
JAW = "alpha_axis_a"
FORWARD_TOPIC = "forward_position_controller/commands"
TRAJECTORY_TOPIC = "joint_trajectory_controller/joint_trajectory"
PERIOD_NS = 10_000_000  # targets at 100 Hz
Q0 = np.array([3.0, 1.2, -1.0, 0.5])  # axis_e, axis_d, axis_c, axis_b [rad]
DQ = np.array([0.3, -0.2, 0.25, 0.4])  # [rad/s] along the test path: well within 2 rad/s
IDENTITY = [0.0, 0.0, 0.0, 1.0]


def alpha5_parameters(**extra: Any) -> dict[str, Any]:
    """ipk's parameters of config/alpha5_graph.yaml, with ``extra``."""
    values: dict[str, Any] = node_values(load_params_file(REPO_ROOT / "config" / "alpha5_graph.yaml"), "ipk")
    values.update(joint_prefix=PREFIX, controller_joints=CONTROLLER_JOINTS)
    values.update(extra)
    return values


@pytest.fixture(scope="module")
def arm() -> SerialArm:
    return arm_from_parameters(validate(PARAMETERS, alpha5_parameters()))


def controller_order(arm: SerialArm) -> list[int]:
    return [arm.joint_names.index(name[len(PREFIX) :]) for name in CONTROLLER_JOINTS]


@dataclass
class Rig:
    executor: Executor
    ipk: Ipk
    probe: Node
    target_publisher: Any
    received: dict[str, list[Any]] = field(default_factory=dict)
    statuses: list[DiagnosticStatus] = field(default_factory=list)
    stamps: list[int] = field(default_factory=list)

    def send(self, stamp_ns: int, position: np.ndarray) -> None:
        self.target_publisher.publish(pose_to_msg(stamp_ns, "body", position, IDENTITY))
        self.stamps.append(stamp_ns)

    def wait(self, predicate: Callable[[], bool], what: str, timeout: float = 5.0) -> None:
        assert spin_until(self.executor, predicate, timeout), f"timed out waiting for {what}"

    def count(self, topic: str) -> int:
        return len(self.received[topic])

    def more_than(self, topic: str, count: int) -> bool:
        return self.count(topic) > count

    def stream(self, arm: SerialArm, first_stamp_ns: int, count: int, topic: str, start: int = 0) -> None:
        """Targets along Q0 + DQ t, one at a time (each waits for its message on ``topic``)."""
        for k in range(start, start + count):
            t = k * PERIOD_NS * 1e-9
            before = self.count(topic)
            self.send(first_stamp_ns + (k - start) * PERIOD_NS, arm.forward(Q0 + DQ * t))
            self.wait(partial(self.more_than, topic, before), f"the message on {topic} for target {k}")

    def ipk_status(self, predicate: Callable[[DiagnosticStatus], bool]) -> DiagnosticStatus:
        def found() -> bool:
            mine = [s for s in self.statuses if s.name == "ipk"]
            return bool(mine) and predicate(mine[-1])

        self.wait(found, "an ipk status matching the test")
        return [s for s in self.statuses if s.name == "ipk"][-1]


@contextmanager
def rig(parameters: dict[str, Any], topics: dict[str, type], *doubles: Callable[..., Node]) -> Iterator[Rig]:
    """ipk with ``parameters``, a probe on ``topics`` (default QoS), and the doubles built in this context."""
    with ros_context() as ctx:
        ipk = Ipk(
            context=ctx,
            namespace=NAMESPACE,
            parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()],
        )
        probe = Node("probe", context=ctx, namespace=NAMESPACE)
        received: dict[str, list[Any]] = {topic: [] for topic in topics}
        subscriptions = []
        for topic, msg_type in topics.items():
            qos = COMMAND_QOS if topic == "ipk/joint_command" else SYSTEM_DEFAULT_QOS
            subscriptions.append(probe.create_subscription(msg_type, topic, received[topic].append, qos))
        statuses: list[DiagnosticStatus] = []

        def on_status(msg: DiagnosticArray) -> None:
            statuses.extend(msg.status)

        probe.create_subscription(DiagnosticArray, "status", on_status, STATE_QOS)
        publisher = probe.create_publisher(PoseStamped, "cmt/target", COMMAND_QOS)
        nodes = [make(context=ctx, namespace=NAMESPACE) for make in doubles]
        executor = make_executor(ctx, ipk, probe, *nodes)
        r = Rig(executor, ipk, probe, publisher, received, statuses)
        try:
            assert wait_for_subscribers(executor, [publisher]), "ipk did not subscribe cmt/target"
            r.wait(
                lambda: all(s.get_publisher_count() >= 1 for s in subscriptions),
                f"publishers of {list(topics)}",
            )
            yield r
        finally:
            executor.shutdown()
            for node in (*nodes, probe, ipk):
                node.destroy_node()


def now_ns(r: Rig) -> int:
    return int(r.ipk.get_clock().now().nanoseconds)


def test_forward_command_is_the_ik_in_the_controllers_order(arm: SerialArm) -> None:
    """Values and order of Float64MultiArray against an IkStage fed the same targets; names prefixed."""
    topics = {FORWARD_TOPIC: Float64MultiArray, "ipk/joint_command": JointState}
    with rig(alpha5_parameters(outputs=["forward_command", "joint_state"]), topics) as r:
        first = now_ns(r) - 1_000_000_000
        r.stream(arm, first, 20, FORWARD_TOPIC)
        r.wait(lambda: r.count("ipk/joint_command") >= 20, "20 ipk/joint_command")
        stage = IkStage(
            arm, solver="numeric", limit_velocity=True, max_acceleration=[20.0], hold_timeout=0.25
        )
        order = controller_order(arm)
        for k, (stamp, msg) in enumerate(zip(r.stamps, r.received[FORWARD_TOPIC], strict=True)):
            target = arm.forward(Q0 + DQ * k * PERIOD_NS * 1e-9)
            expected = stage.solve(target, (stamp - first) * 1e-9).q
            np.testing.assert_allclose(msg.data, expected[order], rtol=0.0, atol=1e-12)
        command = r.received["ipk/joint_command"][-1]
        assert list(command.name) == [PREFIX + j for j in arm.joint_names]
        np.testing.assert_array_equal(np.array(command.position)[order], r.received[FORWARD_TOPIC][-1].data)


def test_joint_trajectory_shape_and_stale_targets_stop_it(arm: SerialArm) -> None:
    lead = 0.05
    topics = {TRAJECTORY_TOPIC: JointTrajectory, "ipk/joint_command": JointState}

    def jtc(**kw: Any) -> Node:
        return TrajectoryControllerDouble(
            "joint_trajectory_controller",
            CONTROLLER_JOINTS,
            initial=Q0[controller_order(arm)],
            jaw_joint=JAW,
            **kw,
        )

    params = alpha5_parameters(outputs=["joint_trajectory", "joint_state"], trajectory_lead=lead)
    with rig(params, topics, jtc) as r:
        double = next(n for n in r.executor.get_nodes() if isinstance(n, TrajectoryControllerDouble))
        r.stream(arm, now_ns(r) - 1_000_000_000, 20, TRAJECTORY_TOPIC)
        r.wait(lambda: r.count("ipk/joint_command") >= 20, "20 ipk/joint_command")
        order = controller_order(arm)
        for msg, command in zip(r.received[TRAJECTORY_TOPIC], r.received["ipk/joint_command"], strict=True):
            assert stamp_to_ns(msg.header.stamp) == 0
            assert list(msg.joint_names) == CONTROLLER_JOINTS
            assert len(msg.points) == 1
            point = msg.points[0]
            assert point.time_from_start.sec == 0 and point.time_from_start.nanosec == 50_000_000
            assert len(point.velocities) == 0  # Jazzy's JTC refuses a non-zero end velocity
            np.testing.assert_array_equal(point.positions, np.array(command.position)[order])
        last = np.array(r.received[TRAJECTORY_TOPIC][-1].points[0].positions)
        r.wait(lambda: np.max(np.abs(np.array(double.q) - last)) < 1e-9, "the JTC double at the last point")
        assert double.rejected == []
        count = r.count(TRAJECTORY_TOPIC)
        status = r.ipk_status(lambda s: s.level == DiagnosticStatus.STALE and "holding" in s.message)
        assert "joint_trajectory: nothing sent" in status.message, status.message
        published = double.published
        r.wait(lambda: double.published >= published + 30, "30 more joint_states of the JTC double")
        assert r.count(TRAJECTORY_TOPIC) == count


def velocity_and_acceleration(q: np.ndarray, stamps_ns: list[int]) -> tuple[np.ndarray, np.ndarray]:
    t = (np.array(stamps_ns) - stamps_ns[0]) * 1e-9  # relative: absolute stamps in float lose 0.2 us
    v = np.diff(q, axis=0) / np.diff(t)[:, None]
    a = np.diff(v, axis=0) / (0.5 * (np.diff(t)[1:] + np.diff(t)[:-1]))[:, None]
    return v, a


def test_stale_targets_give_one_forward_hold_at_the_measured_position_then_a_resume_within_limits(
    arm: SerialArm,
) -> None:
    topics = {FORWARD_TOPIC: Float64MultiArray, "joint_states": JointState}
    order = controller_order(arm)

    def controller(**kw: Any) -> Node:
        # Slow joints (0.05 rad/s) lag the commands, so the measured position differs from the last command.
        return ForwardControllerDouble(
            "forward_position_controller",
            CONTROLLER_JOINTS,
            initial=Q0[order],
            jaw_joint=JAW,
            velocity_limit=0.05,
            **kw,
        )

    with rig(alpha5_parameters(outputs=["forward_command"]), topics, controller) as r:
        double = next(n for n in r.executor.get_nodes() if isinstance(n, ForwardControllerDouble))
        r.wait(lambda: r.count("joint_states") >= 3, "joint_states of the double")
        r.stream(arm, now_ns(r) - 1_000_000_000, 40, FORWARD_TOPIC)
        streamed = r.count(FORWARD_TOPIC)
        last_command = np.array(r.received[FORWARD_TOPIC][-1].data)
        status = r.ipk_status(lambda s: s.level == DiagnosticStatus.STALE and "holding" in s.message)
        assert "forward_command: one hold command sent (the last measured position)" in status.message, (
            status.message
        )
        r.wait(lambda: r.count(FORWARD_TOPIC) == streamed + 1, "the hold command")
        hold = np.array(r.received[FORWARD_TOPIC][-1].data)
        measured = [np.array(m.position[1:]) for m in r.received["joint_states"]]  # jaw first
        assert min(float(np.max(np.abs(hold - m))) for m in measured) < 1e-12, (
            "hold is not a measured position"
        )
        # The 0.05 rad/s joints lag the stream; measured 0.097 and 0.099 rad behind the last command.
        assert np.max(np.abs(hold - last_command)) > 0.033
        published = double.published
        r.wait(lambda: double.published >= published + 30, "30 more joint_states of the double")
        assert r.count(FORWARD_TOPIC) == streamed + 1, "a command while holding"
        assert r.ipk.counts["hold commands"] == 1
        # A fresh target: the stream starts from rest at the (measured) position the arm holds.
        resume_first = now_ns(r) - 200_000_000
        r.stamps.clear()
        r.stream(arm, resume_first, 30, FORWARD_TOPIC, start=40)
        resumed = np.array([m.data for m in r.received[FORWARD_TOPIC][streamed + 1 :]])
        q = np.vstack([hold, hold, resumed])
        stamps = [resume_first - 2 * PERIOD_NS, resume_first - PERIOD_NS, *r.stamps]
        v, a = velocity_and_acceleration(q, stamps)
        assert np.max(np.abs(v)) <= 2.0 + 1e-9
        assert np.max(np.abs(a)) <= 20.0 + 1e-6, np.max(np.abs(a))
        assert np.max(np.abs(resumed[0] - hold)) <= 20.0 * 0.01**2 + 1e-12  # a_max h^2 from rest
        assert r.ipk.counts["resumed from rest"] >= 1
        assert double.rejected == []


def test_velocity_interface_sends_the_stream_rate_and_holds_with_zeros(arm: SerialArm) -> None:
    topic = "forward_velocity_controller/commands"
    topics = {topic: Float64MultiArray, "ipk/joint_command": JointState}
    params = alpha5_parameters(
        outputs=["forward_command", "joint_state"],
        forward_command_interface="velocity",
        forward_command_topic=topic,
    )
    with rig(params, topics) as r:
        r.stream(arm, now_ns(r) - 1_000_000_000, 15, topic)
        r.wait(lambda: r.count("ipk/joint_command") >= 15, "15 ipk/joint_command")
        order = controller_order(arm)
        q = np.array([c.position for c in r.received["ipk/joint_command"]])[:, order]
        v, _ = velocity_and_acceleration(q, r.stamps)
        sent = np.array([m.data for m in r.received[topic]])
        np.testing.assert_array_equal(sent[0], np.zeros(4))  # the first command knows no rate
        np.testing.assert_allclose(sent[1:], v, rtol=0.0, atol=1e-9)
        status = r.ipk_status(lambda s: s.level == DiagnosticStatus.STALE and "holding" in s.message)
        assert "one hold command sent (zero velocities)" in status.message, status.message
        r.wait(lambda: r.count(topic) == 16, "the hold command")
        assert list(r.received[topic][-1].data) == [0.0, 0.0, 0.0, 0.0]


def test_effector_pose_is_the_forward_kinematics_of_the_measured_joints_by_name(arm: SerialArm) -> None:
    topics = {"ipk/effector_pose": PoseStamped, "ipk/joint_command": JointState}
    with rig(alpha5_parameters(joint_state_timeout=5.0), topics) as r:
        states = r.probe.create_publisher(JointState, "joint_states", SYSTEM_DEFAULT_QOS)
        assert wait_for_subscribers(r.executor, [states])
        measured = np.array([2.9, 1.1, -0.9, 0.4])  # axis_e, axis_d, axis_c, axis_b
        msg = JointState()
        stamp = now_ns(r) - 5_000_000
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.name = [JAW, *CONTROLLER_JOINTS]
        msg.position = [0.02, *measured[controller_order(arm)].tolist()]
        msg.effort = [math.nan] * 5  # a joint_state_broadcaster's "no such interface"
        states.publish(msg)
        r.wait(lambda: r.ipk.counts["joint_states used"] >= 1, "ipk to take the joint_states")
        r.send(now_ns(r) - 1_000_000, arm.forward(Q0))
        r.wait(lambda: r.count("ipk/effector_pose") >= 1, "ipk/effector_pose")
        pose = pose_from_msg(r.received["ipk/effector_pose"][-1])
        position, rotation = arm.forward_pose(measured)
        assert r.received["ipk/effector_pose"][-1].header.frame_id == "body"
        assert pose.stamp_ns == stamp
        np.testing.assert_allclose(pose.position, position, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(matrix_from_quaternion(pose.quaternion), rotation, rtol=0.0, atol=1e-12)
        # A sample without axis_b is not used, and the warning names the joint.
        msg.name, msg.position, msg.effort = (
            [JAW, *CONTROLLER_JOINTS[:2], CONTROLLER_JOINTS[3]],
            [0.0] * 4,
            [],
        )
        states.publish(msg)
        r.wait(lambda: any("alpha_axis_b" in line for line in r.ipk.faults.recent), "a warning naming axis_b")
        assert r.ipk.counts["joint_states used"] == 1


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ({"outputs": ["joint_state", "forward_comand"]}, "forward_comand"),
        (
            {"controller_joints": ["alpha_axis_c", "alpha_axis_x", "alpha_axis_b", "alpha_axis_d"]},
            "alpha_axis_x",
        ),
    ],
)
def test_bad_output_parameters_are_start_up_errors_naming_the_value(
    override: dict[str, Any], named: str
) -> None:
    with ros_context() as ctx, pytest.raises(ParameterError, match=named):
        params = alpha5_parameters(**override)
        Ipk(
            context=ctx,
            namespace=NAMESPACE,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
        )


def test_the_forward_double_refuses_a_command_of_the_wrong_length() -> None:
    with ros_context() as ctx:
        double = ForwardControllerDouble("forward_position_controller", CONTROLLER_JOINTS, context=ctx)
        probe = Node("probe", context=ctx)
        publisher = probe.create_publisher(Float64MultiArray, "forward_position_controller/commands", 10)
        executor = make_executor(ctx, double, probe)
        try:
            assert wait_for_subscribers(executor, [publisher])
            publisher.publish(Float64MultiArray(data=[0.1, 0.2, 0.3]))
            assert spin_until(executor, lambda: bool(double.rejected), 5.0), "no refusal"
            assert "command size (3) does not match the number of joints (4)" in double.rejected[0]
            assert double.commands == []
        finally:
            executor.shutdown()
            probe.destroy_node()
            double.destroy_node()
