"""Recorder: raw CDR into rosbag2 v9 / MCAP, QoS-following, clean stop on SIGINT/SIGTERM."""

from __future__ import annotations

import signal
from collections.abc import Callable
from functools import partial
from pathlib import Path

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import ReliabilityPolicy
from ros_helpers import (
    PROCESS_START,
    make_executor,
    ros_context,
    spin_for,
    spin_until,
    start_node_process,
    wait_for_subscribers,
)
from sensor_msgs.msg import JointState

from uvm_correction.bags.bag_io import bag_summary, joint_series, pose_series, read_bag
from uvm_correction.nodes.recorder import Recorder, subscription_qos
from uvm_correction.ros.conversions import joint_state_to_msg, pose_to_msg
from uvm_correction.ros.qos import SENSOR_QOS, STATE_QOS

N = 40
POSE_TOPIC = "/rec_test/nav/pose"
JOINT_TOPIC = "/rec_test/joint_states"
NAMES = ["waist", "shoulder", "elbow"]
EXPECTED = {POSE_TOPIC: ("geometry_msgs/msg/PoseStamped", N), JOINT_TOPIC: ("sensor_msgs/msg/JointState", N)}


def _keep_recorder_status(into: dict[str, str], msg: DiagnosticArray) -> None:
    """``into`` := the values of the recorder's status in ``msg`` (if it is there)."""
    for status in msg.status:
        if status.name == "recorder":
            into.clear()
            into.update({kv.key: kv.value for kv in status.values})


def _publish_all(pub_pose: Publisher, pub_joint: Publisher, spin: Callable[[], None]) -> None:
    for i in range(N):
        pub_pose.publish(pose_to_msg(1_000_000 * i, "world", [0.01 * i, 0.0, -1.0], [0, 0, 0, 1]))
        pub_joint.publish(joint_state_to_msg(1_000_000 * i, NAMES, [0.1 * i, 0.2, 0.3], [0.0, 0.0, 0.0]))
        spin()


def _check_bag(bag: Path, expected: dict[str, tuple[str, int]]) -> None:
    # metadata.yaml: version 9, MCAP, offered QoS of the publishers.
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9
    assert meta["storage_identifier"] == "mcap"
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert {k: (v["topic_metadata"]["type"], v["message_count"]) for k, v in topics.items()} == expected
    qos = {k: v["topic_metadata"]["offered_qos_profiles"] for k, v in topics.items()}
    assert qos[POSE_TOPIC][0]["reliability"] == "best_effort"
    assert qos[JOINT_TOPIC][0]["reliability"] == "reliable"

    # rosbags.
    assert bag_summary(bag) == expected
    series = read_bag(bag)
    _, positions, quats = pose_series(series[POSE_TOPIC])
    assert positions[:, 0].tolist() == pytest.approx([0.01 * i for i in range(N)])
    assert quats[:, 3].tolist() == [1.0] * N
    stamps, names, jpos, _, _efforts = joint_series(series[JOINT_TOPIC])
    assert names == NAMES and jpos.shape == (N, 3)
    assert stamps.tolist() == [1_000_000 * i for i in range(N)]
    assert (series[POSE_TOPIC].log_times_ns[1:] >= series[POSE_TOPIC].log_times_ns[:-1]).all()

    # mcap + mcap_ros2, independently of rosbags (schemas carry the msg definitions).
    files = list(bag.glob("*.mcap"))
    assert len(files) == 1
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    with files[0].open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, _message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert schema is not None
            types[channel.topic] = schema.name
            if channel.topic == JOINT_TOPIC:
                assert list(decoded.name) == NAMES
    assert {t: (types[t], counts[t]) for t in counts} == expected


def test_subscription_qos_follows_publishers() -> None:
    assert subscription_qos([SENSOR_QOS], 10).reliability == ReliabilityPolicy.BEST_EFFORT
    assert subscription_qos([STATE_QOS], 10).reliability == ReliabilityPolicy.RELIABLE
    assert subscription_qos([STATE_QOS, SENSOR_QOS], 10).reliability == ReliabilityPolicy.BEST_EFFORT


def test_record_in_process(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    with ros_context() as ctx:
        pub_node = Node("rec_test_pub", context=ctx)
        pub_pose = pub_node.create_publisher(PoseStamped, POSE_TOPIC, SENSOR_QOS)
        pub_joint = pub_node.create_publisher(JointState, JOINT_TOPIC, STATE_QOS)
        recorder = Recorder(
            context=ctx,
            parameter_overrides=[
                Parameter("output", value=str(bag)),
                Parameter("topics", value=[POSE_TOPIC, JOINT_TOPIC, "/rec_test/never_published"]),
                Parameter("chunk_size", value=2048),
            ],
        )
        executor = make_executor(ctx, pub_node, recorder)
        try:
            assert wait_for_subscribers(executor, [pub_pose, pub_joint], timeout=10.0)
            _publish_all(pub_pose, pub_joint, lambda: executor.spin_once(timeout_sec=0.002))
            assert spin_until(executor, lambda: sum(recorder.received_counts.values()) >= 2 * N, 5.0), (
                f"the recorder to receive the {2 * N} messages sent; it has {recorder.received_counts}"
            )
            # 0.1 s more, 50 times an in-process delivery here (about 2 ms): no message beyond the
            # N sent per topic arrives (a duplicate would show in the counts below).
            spin_for(executor, 0.1)
            summary = recorder.close_bag()
        finally:
            executor.shutdown()
            recorder.destroy_node()
            pub_node.destroy_node()
    assert summary[POSE_TOPIC] == (N, N)
    assert summary[JOINT_TOPIC] == (N, N)
    assert summary["/rec_test/never_published"] == (0, 0)
    assert recorder.exit_code == 0
    _check_bag(bag, EXPECTED)
    # Small chunks: more than one chunk in the file.
    with next(bag.glob("*.mcap")).open("rb") as f:
        summary_rec = make_reader(f).get_summary()
        assert summary_rec is not None and summary_rec.statistics is not None
        assert summary_rec.statistics.chunk_count > 1


def test_refuses_existing_output(tmp_path: Path) -> None:
    from uvm_correction.ros.params import ParameterError

    (tmp_path / "exists").mkdir()
    with ros_context() as ctx, pytest.raises(ParameterError, match="exists already"):
        Recorder(context=ctx, parameter_overrides=[Parameter("output", value=str(tmp_path / "exists"))])


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_record_subprocess_stops_cleanly(tmp_path: Path, sig: signal.Signals) -> None:
    bag = tmp_path / "bag"
    proc = start_node_process(
        "uvm_correction.nodes.recorder",
        [
            *("-p", f"output:={bag}"),
            *("-p", f"topics:=[{POSE_TOPIC},{JOINT_TOPIC}]"),
            *("-p", "discovery_period:=0.05"),
        ],
    )
    try:
        with ros_context() as ctx:
            pub_node = Node("rec_test_pub_sub", context=ctx)
            pub_pose = pub_node.create_publisher(PoseStamped, POSE_TOPIC, SENSOR_QOS)
            pub_joint = pub_node.create_publisher(JointState, JOINT_TOPIC, STATE_QOS)
            status: dict[str, str] = {}
            pub_node.create_subscription(
                DiagnosticArray, "/status", partial(_keep_recorder_status, status), STATE_QOS
            )
            executor = make_executor(ctx, pub_node)
            try:
                matched = wait_for_subscribers(executor, [pub_pose, pub_joint], timeout=PROCESS_START)
                assert matched, "recorder did not subscribe"
                _publish_all(pub_pose, pub_joint, lambda: spin_for(executor, 0.003))  # ~300 Hz
                # The recorder's status comes every 1 s: 10 s for it to count every message sent.
                received = {f"{POSE_TOPIC} received": str(N), f"{JOINT_TOPIC} received": str(N)}
                assert spin_until(executor, lambda: received.items() <= status.items(), 10.0), (
                    f"a recorder status with {received}; the last: {status}"
                )
            finally:
                executor.shutdown()
                pub_node.destroy_node()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=15.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert f"{POSE_TOPIC}: received {N}, written {N}" in err + out
    assert f"{JOINT_TOPIC}: received {N}, written {N}" in err + out
    _check_bag(bag, EXPECTED)


def test_optional_topics_are_recorded_when_published_and_not_waited_for(tmp_path: Path) -> None:
    """A pilot's fps/twist exists only while someone teleoperates: the recorder is ready without it
    and records it once it is published."""
    from uvm_correction.ros.readiness import READY_KEY

    with ros_context() as ctx:
        pub_node = Node("rec_test_pub", context=ctx)
        pub_pose = pub_node.create_publisher(PoseStamped, POSE_TOPIC, SENSOR_QOS)
        recorder = Recorder(
            context=ctx,
            parameter_overrides=[
                Parameter("output", value=str(tmp_path / "bag")),
                Parameter("topics", value=[POSE_TOPIC]),
                Parameter("optional_topics", value=[JOINT_TOPIC]),
            ],
        )
        executor = make_executor(ctx, pub_node, recorder)
        try:
            assert wait_for_subscribers(executor, [pub_pose], timeout=10.0)
            assert recorder._status_values()[READY_KEY] == "yes"
            pub_joint = pub_node.create_publisher(JointState, JOINT_TOPIC, STATE_QOS)
            assert wait_for_subscribers(executor, [pub_joint], timeout=10.0), "optional topic not subscribed"
            pub_joint.publish(JointState(name=["j"], position=[0.5]))
            assert spin_until(executor, lambda: recorder.received_counts[JOINT_TOPIC] >= 1, 5.0)
            summary = recorder.close_bag()
        finally:
            executor.shutdown()
            recorder.destroy_node()
            pub_node.destroy_node()
    assert summary[JOINT_TOPIC] == (1, 1)
