"""Replay: recorded bytes with recorded timing (scaled by rate), QoS from the bag, /clock."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from ros_helpers import PROCESS_START, make_executor, ros_context, spin_for, spin_until, start_node_process
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from uvm_correction.nodes.recorder import qos_to_rosbags
from uvm_correction.nodes.replay import Replay
from uvm_correction.ros.conversions import joint_state_to_msg, pose_to_msg, stamp_to_ns
from uvm_correction.ros.qos import CLOCK_QOS, SENSOR_QOS, STATE_QOS

N = 10
PERIOD_NS = 100_000_000  # 0.1 s between recorded messages
T0_NS = 1_000_000_000_000
POSE_TOPIC = "/rp_test/nav/pose"
JOINT_TOPIC = "/rp_test/joint_states"
RATE = 2.0


def replay_node(ctx: Context, bag: Path, finished: list[bool], **parameters: Any) -> Replay:
    """A Replay of ``bag`` with ``parameters`` that appends True to ``finished`` when it is done."""
    return Replay(
        on_finished=lambda: finished.append(True),
        context=ctx,
        parameter_overrides=[
            Parameter("bag", value=str(bag)),
            *(Parameter(name, value=value) for name, value in parameters.items()),
        ],
    )


@pytest.fixture
def bag(tmp_path: Path) -> Path:
    """A bag written directly with rosbags: N poses (best effort) + N joint states (reliable)."""
    path = tmp_path / "bag"
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        pose = writer.add_connection(
            POSE_TOPIC,
            "geometry_msgs/msg/PoseStamped",
            typestore=store,
            offered_qos_profiles=[qos_to_rosbags(SENSOR_QOS)],
        )
        joint = writer.add_connection(
            JOINT_TOPIC,
            "sensor_msgs/msg/JointState",
            typestore=store,
            offered_qos_profiles=[qos_to_rosbags(STATE_QOS)],
        )
        for i in range(N):
            t = T0_NS + i * PERIOD_NS
            writer.write(pose, t, serialize_message(pose_to_msg(t, "world", [float(i), 0, 0], [0, 0, 0, 1])))
            writer.write(joint, t + 1000, serialize_message(joint_state_to_msg(t, ["j"], [float(i)])))
    return path


class Probe:
    """Subscribes to the replayed topics and /clock, noting wall arrival times."""

    def __init__(self, node: Node) -> None:
        self.poses: list[tuple[float, float]] = []  # (arrival [s], x)
        self.joints: list[tuple[float, float]] = []
        self.clock: list[int] = []
        node.create_subscription(PoseStamped, POSE_TOPIC, self._on_pose, SENSOR_QOS)
        node.create_subscription(JointState, JOINT_TOPIC, self._on_joint, STATE_QOS)
        node.create_subscription(Clock, "/clock", self._on_clock, CLOCK_QOS)

    def _on_pose(self, msg: PoseStamped) -> None:
        self.poses.append((time.monotonic(), msg.pose.position.x))

    def _on_joint(self, msg: JointState) -> None:
        self.joints.append((time.monotonic(), msg.position[0]))

    def _on_clock(self, msg: Clock) -> None:
        self.clock.append(stamp_to_ns(msg.clock))

    def check(self, expected_count: int = N, first: int = 0) -> None:
        for series in (self.poses, self.joints):
            values = [v for _, v in series]
            assert values == [float(i) for i in range(first, first + expected_count)]  # count and order
            gaps = np.diff([t for t, _ in series])
            expected_gap = PERIOD_NS / 1e9 / RATE
            assert np.median(gaps) == pytest.approx(expected_gap, abs=0.02)
            span = series[-1][0] - series[0][0]
            assert span == pytest.approx((expected_count - 1) * expected_gap, abs=0.1)


def test_replay_in_process(bag: Path) -> None:
    finished: list[bool] = []
    with ros_context() as ctx:
        probe_node = Node("rp_probe", context=ctx)
        probe = Probe(probe_node)
        replay = replay_node(ctx, bag, finished, rate=RATE, wait_for_subscribers=True, start_delay=0.2)
        executor = make_executor(ctx, probe_node, replay)
        try:
            # 0.9 s of bag at RATE 2 after a 0.2 s start delay: about 2 s
            assert spin_until(executor, lambda: bool(finished), 20.0), "the replay to finish"
            assert spin_until(executor, lambda: len(probe.poses) >= N and len(probe.joints) >= N, 5.0), (
                f"{N} replayed poses and joint states; got {len(probe.poses)} and {len(probe.joints)}"
            )
            # 50 ms more, many in-process deliveries: nothing beyond the N per topic arrives (check()).
            spin_for(executor, 0.05)
        finally:
            executor.shutdown()
            replay.destroy_node()
            probe_node.destroy_node()
    assert replay.published == {POSE_TOPIC: N, JOINT_TOPIC: N}
    probe.check()
    # /clock: recorded time base, monotonic, covering the bag.
    assert len(probe.clock) >= 10
    assert all(b >= a for a, b in zip(probe.clock, probe.clock[1:], strict=False))
    assert T0_NS <= probe.clock[0] <= T0_NS + PERIOD_NS
    assert probe.clock[-1] >= T0_NS + (N - 1) * PERIOD_NS


def test_replay_topic_filter_and_start_offset(bag: Path) -> None:
    finished: list[bool] = []
    with ros_context() as ctx:
        replay = replay_node(
            ctx,
            bag,
            finished,
            topics=[JOINT_TOPIC.lstrip("/")],
            start_offset=0.5,
            rate=10.0,
            publish_clock=False,
        )
        executor = make_executor(ctx, replay)
        try:
            assert spin_until(executor, lambda: bool(finished), 5.0), "the replay to finish"
        finally:
            executor.shutdown()
            replay.destroy_node()
    # messages at 0.5 s .. 0.9 s (+1 us) of the joint topic only
    assert replay.published == {JOINT_TOPIC: 5}


def test_replay_refuses_bad_parameters(bag: Path, tmp_path: Path) -> None:
    from uvm_correction.ros.params import ParameterError

    with ros_context() as ctx:
        with pytest.raises(ParameterError, match="rate"):
            Replay(
                context=ctx,
                parameter_overrides=[Parameter("bag", value=str(bag)), Parameter("rate", value=0.0)],
            )
        with pytest.raises(ParameterError, match=r"metadata\.yaml"):
            Replay(context=ctx, parameter_overrides=[Parameter("bag", value=str(tmp_path / "none"))])


def test_replay_subprocess_exits_zero_at_end(bag: Path) -> None:
    with ros_context() as ctx:
        probe_node = Node("rp_probe_sub", context=ctx)
        probe = Probe(probe_node)
        executor = make_executor(ctx, probe_node)
        proc = start_node_process(
            "uvm_correction.nodes.replay",
            [
                *("-p", f"bag:={bag}"),
                *("-p", f"rate:={RATE}"),
                *("-p", "wait_for_subscribers:=true"),
                *("-p", "start_delay:=0.3"),
            ],
        )
        try:
            # a process start and 2.1 s of replay
            assert spin_until(executor, lambda: proc.poll() is not None, PROCESS_START + 10.0), (
                "replay did not end"
            )
            assert spin_until(executor, lambda: len(probe.poses) >= N and len(probe.joints) >= N, 5.0), (
                f"{N} replayed poses and joint states; got {len(probe.poses)} and {len(probe.joints)}"
            )
        finally:
            executor.shutdown()
            probe_node.destroy_node()
            if proc.poll() is None:
                proc.kill()
            _out, err = proc.communicate(timeout=10.0)
    assert proc.returncode == 0, err
    probe.check()
    assert probe.clock and probe.clock[-1] >= T0_NS + (N - 1) * PERIOD_NS


def test_record_then_replay_bytes_unchanged(tmp_path: Path) -> None:
    """Bytes published by replay are those the recorder received (never re-encoded)."""
    from uvm_correction.nodes.recorder import Recorder

    bag_dir = tmp_path / "rec"
    topic = "/rp_test/round_trip"
    sent = [
        serialize_message(joint_state_to_msg(i, ["a", "b"], [0.5 * i, -1.0], [1e-3, 2.0])) for i in range(8)
    ]
    with ros_context() as ctx:
        node = Node("rp_round_trip", context=ctx)
        pub = node.create_publisher(JointState, topic, STATE_QOS)
        recorder = Recorder(
            context=ctx,
            parameter_overrides=[Parameter("output", value=str(bag_dir)), Parameter("topics", value=[topic])],
        )
        executor = make_executor(ctx, node, recorder)
        try:
            assert spin_until(executor, lambda: pub.get_subscription_count() > 0, 10.0), (
                "the recorder's subscription"
            )
            for data in sent:
                pub.publish(data)  # raw publish
                spin_for(executor, 0.01)  # paced at 100 Hz, as a publisher would
            assert spin_until(executor, lambda: recorder.received_counts[topic] == len(sent), 5.0), (
                f"the recorder to receive the {len(sent)} messages sent"
            )
            recorder.close_bag()
        finally:
            executor.remove_node(recorder)
            recorder.destroy_node()

        received: list[bytes] = []
        node.create_subscription(JointState, topic, received.append, STATE_QOS, raw=True)
        finished: list[bool] = []
        replay = replay_node(ctx, bag_dir, finished, wait_for_subscribers=True)
        executor.add_node(replay)
        try:
            assert spin_until(executor, lambda: bool(finished) and len(received) >= len(sent), 10.0), (
                f"the replay to finish and {len(sent)} messages back; got {len(received)}"
            )
        finally:
            executor.shutdown()
            replay.destroy_node()
            node.destroy_node()
    assert received == sent
