"""Recorder faults: SIGINT/SIGTERM keep every received message; after SIGKILL ``bag_recover`` gets back
every complete chunk.

The recorder runs as its own process (``python -m uvm_correction.nodes.recorder``)
and records three reliable topics that the test publishes. Each message's index
is its header stamp (ns), so a bag can be checked for order and gaps, not only
for counts. The MCAP files are scanned here independently of ``bag_recover``
(with ``mcap``'s stream reader) to know which messages lie in complete chunks.
"""

from __future__ import annotations

import re
import shutil
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory
from rclpy.duration import Duration
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from ros_helpers import (
    PROCESS_START,
    REPO_ROOT,
    make_executor,
    ros_context,
    spin_for,
    spin_until,
    start_node_process,
    subprocess_env,
    wait_for_subscribers,
)
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import Imu

from uvm_correction.bags import bag_recover
from uvm_correction.bags.bag_io import BagNotClosedError, bag_summary, read_bag
from uvm_correction.nodes.recorder import BagWriter, Recorder, qos_to_rosbags
from uvm_correction.ros.conversions import imu_to_msg, ns_to_stamp, pose_to_msg
from uvm_correction.ros.qos import STATE_QOS

TOPICS: dict[str, type] = {"/rf/pose": PoseStamped, "/rf/deviation": Vector3Stamped, "/rf/imu": Imu}
TYPES = {
    "/rf/pose": "geometry_msgs/msg/PoseStamped",
    "/rf/deviation": "geometry_msgs/msg/Vector3Stamped",
    "/rf/imu": "sensor_msgs/msg/Imu",
}
DEPTH = 1000
"""Publisher history and recorder queue: every message fits, so none is lost in transport."""
PUB_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
CHUNK_SIZE = 4096
"""[bytes] small chunks, so a short stream fills several."""
MCAP_MESSAGE_OVERHEAD = 9 + 2 + 4 + 8 + 8
"""[bytes] MCAP message record around the CDR data: opcode, length, channel, sequence, two times."""


def make_message(topic: str, index: int) -> object:
    """Message number ``index`` of ``topic``; its header stamp is ``index`` ns."""
    if topic == "/rf/pose":
        return pose_to_msg(index, "world", [0.001 * index, 0.0, -1.0], [0.0, 0.0, 0.0, 1.0])
    if topic == "/rf/deviation":
        msg = Vector3Stamped()
        msg.header.stamp = ns_to_stamp(index)
        msg.header.frame_id = "world"
        msg.vector.x = 1e-4 * index
        return msg
    return imu_to_msg(index, "body", [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.1], [0.0, 0.0, 9.81])


def open_chunk_bound() -> int:
    """Most messages the open chunk can hold: it is closed as soon as it exceeds CHUNK_SIZE."""
    smallest = min(len(serialize_message(make_message(t, 0))) for t in TOPICS)
    return CHUNK_SIZE // (MCAP_MESSAGE_OVERHEAD + smallest) + 1


# --------------------------------------------------------------------------------------------
# Independent view of an MCAP file: the messages of its complete chunks.
# --------------------------------------------------------------------------------------------


@dataclass
class ChunkScan:
    """Messages per topic in the complete chunks of a file, and the largest chunk's message count."""

    counts: dict[str, int] = field(default_factory=dict)
    chunks: int = 0
    most_in_a_chunk: int = 0


def scan_complete_chunks(path: Path) -> ChunkScan:
    """Read ``path`` record by record until a record is cut off; count what complete chunks hold."""
    scan = ChunkScan()
    topics: dict[int, str] = {}
    with path.open("rb") as f:
        try:
            for record in StreamReader(f, emit_chunks=True).records:
                if not isinstance(record, Chunk):
                    continue
                inner = breakup_chunk(record)
                scan.chunks += 1
                in_chunk = 0
                for item in inner:
                    if isinstance(item, Channel):
                        topics[item.id] = item.topic
                    elif isinstance(item, Message):
                        topic = topics[item.channel_id]
                        scan.counts[topic] = scan.counts.get(topic, 0) + 1
                        in_chunk += 1
                scan.most_in_a_chunk = max(scan.most_in_a_chunk, in_chunk)
        except (EndOfFile, struct.error):
            pass
    return scan


def mcap_counts(bag: Path) -> dict[str, list[int]]:
    """Header stamps per topic, decoded with mcap + mcap_ros2; the file must have its summary."""
    files = list(bag.glob("*.mcap"))
    assert len(files) == 1, files
    stamps: dict[str, list[int]] = {}
    with files[0].open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        for schema, channel, _message, decoded in reader.iter_decoded_messages():
            assert schema is not None and schema.name == TYPES[channel.topic]
            stamps.setdefault(channel.topic, []).append(decoded.header.stamp.nanosec)
        assert summary.statistics.message_count == sum(len(v) for v in stamps.values())
    return stamps


def rosbags_stamps(bag: Path) -> dict[str, list[int]]:
    """Header stamps per topic, read with rosbags (through bag_io)."""
    return {t: [_nanosec(m) for m in s.messages] for t, s in read_bag(bag).items()}


def _nanosec(msg: Any) -> int:
    """The nanosec field of a deserialised message's header stamp."""
    return int(msg.header.stamp.nanosec)


def check_metadata_qos(bag: Path) -> None:
    """metadata.yaml: version 9, MCAP, and the publishers' offered QoS (reliable, volatile).

    Discovery does not carry a remote publisher's history depth, so it is not compared.
    """
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert {e["topic_metadata"]["name"] for e in meta["topics_with_message_count"]} == set(TOPICS)
    for entry in meta["topics_with_message_count"]:
        (qos,) = entry["topic_metadata"]["offered_qos_profiles"]
        assert (qos["reliability"], qos["durability"]) == ("reliable", "volatile"), entry


# --------------------------------------------------------------------------------------------
# A recorder process and a publisher in the test.
# --------------------------------------------------------------------------------------------


def recorder_values(msg: DiagnosticArray) -> list[dict[str, str]]:
    """The recorder's status values in a ``status`` message (none if another node sent it)."""
    return [{kv.key: kv.value for kv in s.values} for s in msg.status if s.name == "recorder"]


@dataclass
class Harness:
    node: Node
    executor: Executor
    publishers: dict[str, Publisher]
    recorder_status: list[dict[str, str]]
    sent: dict[str, int] = field(default_factory=lambda: dict.fromkeys(TOPICS, 0))

    def spin(self, duration: float) -> None:
        spin_for(self.executor, duration)

    def spin_until(self, predicate: Callable[[], bool], timeout: float) -> bool:
        return spin_until(self.executor, predicate, timeout)

    def publish_round(self) -> None:
        """One message on every topic."""
        for topic, publisher in self.publishers.items():
            publisher.publish(make_message(topic, self.sent[topic]))
            self.sent[topic] += 1

    def publish_burst(self, n: int) -> None:
        """``n`` messages on every topic, serialized beforehand and published as fast as possible."""
        data = {t: [serialize_message(make_message(t, self.sent[t] + i)) for i in range(n)] for t in TOPICS}
        for i in range(n):
            for topic, publisher in self.publishers.items():
                publisher.publish(data[topic][i])
        for topic in TOPICS:
            self.sent[topic] += n

    def all_acked(self, timeout: float = 20.0) -> bool:
        return all(p.wait_for_all_acked(Duration(seconds=timeout)) for p in self.publishers.values())


@contextmanager
def recorder_and_publisher(bag: Path, *extra: str) -> Iterator[tuple[subprocess.Popen[str], Harness]]:
    """A recorder process on TOPICS into ``bag``; a test node publishing TOPICS and hearing ``/status``."""
    proc = start_node_process(
        "uvm_correction.nodes.recorder",
        [
            *("-p", f"output:={bag}"),
            *("-p", f"topics:=[{','.join(TOPICS)}]"),
            *("-p", "discovery_period:=0.05"),
            *("-p", f"queue_depth:={DEPTH}"),
            *("-p", f"chunk_size:={CHUNK_SIZE}"),
            *extra,
        ],
    )
    try:
        with ros_context() as ctx:
            node = Node("rf_test_pub", context=ctx)
            publishers = {t: node.create_publisher(cls, t, PUB_QOS) for t, cls in TOPICS.items()}
            status: list[dict[str, str]] = []
            node.create_subscription(
                DiagnosticArray, "/status", lambda m: status.extend(recorder_values(m)), STATE_QOS
            )
            executor = make_executor(ctx, node)
            try:
                assert wait_for_subscribers(executor, list(publishers.values()), timeout=PROCESS_START), (
                    "recorder did not subscribe"
                )
                yield proc, Harness(node, executor, publishers, status)
            finally:
                executor.shutdown()
                node.destroy_node()
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()


def run_bag_recover(*args: str) -> subprocess.CompletedProcess[str]:
    """The shipped command ``bag_recover`` (its module, if the venv predates the entry point)."""
    script = Path(sys.executable).with_name("bag_recover")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "uvm_correction.bags.bag_recover"]
    return subprocess.run(
        [*command, *args],
        env=subprocess_env(),
        cwd=str(REPO_ROOT),
        capture_output=True,
        text=True,
        timeout=60,
    )


# --------------------------------------------------------------------------------------------
# SIGINT / SIGTERM: 100 % of what was received is in the bag.
# --------------------------------------------------------------------------------------------

N = DEPTH


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_stop_signal_keeps_every_received_message(tmp_path: Path, sig: signal.Signals) -> None:
    """A burst of N messages per topic, the signal right after the last acknowledgement: all N in the bag.

    The burst is published faster than the recorder writes, so it is usually
    still working through its queues when the signal comes: the messages it
    takes at the stop are part of what is checked.
    """
    bag = tmp_path / "bag"
    with recorder_and_publisher(bag) as (proc, h):
        h.publish_burst(N)
        assert h.all_acked(), "the recorder did not acknowledge every message"
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=20.0)
    assert proc.returncode == 0, err
    log = out + err
    for topic in TOPICS:
        assert f"{topic}: received {N}, written {N}" in log, log
    drained = re.search(r"taken from the queues at the stop: (\d+)", log)
    assert drained is not None, log
    print(f"{sig.name}: {drained.group(1)} message(s) taken from the queues at the stop")
    expected = {t: list(range(N)) for t in TOPICS}
    assert bag_summary(bag) == {t: (TYPES[t], N) for t in TOPICS}
    assert rosbags_stamps(bag) == expected
    assert mcap_counts(bag) == expected
    check_metadata_qos(bag)


def test_status_counts_received_and_written(tmp_path: Path) -> None:
    """The recorder's status values carry the per-topic counts and the chunks written."""
    bag = tmp_path / "bag"
    with ros_context() as ctx:
        node = Node("rf_status_pub", context=ctx)
        pub = node.create_publisher(PoseStamped, "/rf/pose", PUB_QOS)
        status: list[dict[str, str]] = []
        node.create_subscription(
            DiagnosticArray, "/status", lambda m: status.extend(recorder_values(m)), STATE_QOS
        )
        recorder = Recorder(
            context=ctx,
            parameter_overrides=[
                Parameter("output", value=str(bag)),
                Parameter("topics", value=["/rf/pose", "/rf/absent"]),
                Parameter("chunk_size", value=1024),
            ],
        )
        executor = make_executor(ctx, node, recorder)
        try:
            assert wait_for_subscribers(executor, [pub], timeout=10.0)
            for i in range(30):
                pub.publish(make_message("/rf/pose", i))
            assert spin_until(executor, lambda: recorder.received_counts["/rf/pose"] == 30, 5.0), (
                f"the recorder to receive the 30 messages; it has {recorder.received_counts}"
            )
            recorder.status.publish()

            def said() -> bool:
                return any(s.get("/rf/pose received") == "30" for s in status)

            assert spin_until(executor, said, 5.0), "a recorder status saying /rf/pose received 30"
        finally:
            executor.shutdown()
            recorder.destroy_node()
            node.destroy_node()
    last = next(s for s in reversed(status) if s.get("/rf/pose received") == "30")
    assert last["/rf/pose written"] == "30"
    assert last["/rf/absent received"] == "0" and last["waiting for"] == "/rf/absent"
    assert int(last["chunks written"]) >= 2  # 30 poses of ~100 B in chunks of 1 KiB
    assert bag_summary(bag) == {"/rf/pose": (TYPES["/rf/pose"], 30)}


# --------------------------------------------------------------------------------------------
# SIGKILL: every complete chunk comes back with bag_recover.
# --------------------------------------------------------------------------------------------


def _mcap_file(bag: Path) -> Path:
    (path,) = bag.glob("*.mcap")
    return path


def _check_recovered(recovered: Path, complete: ChunkScan, printed: str) -> dict[str, list[int]]:
    """The recovered bag opens with rosbags and with mcap, and holds exactly the complete chunks."""
    stamps = rosbags_stamps(recovered)
    assert {t: len(v) for t, v in stamps.items()} == complete.counts
    for topic, values in stamps.items():
        assert values == list(range(len(values))), f"{topic}: not the first messages in order"
        assert re.search(rf"^  {re.escape(topic)} +{len(values)}$", printed, re.MULTILINE), printed
    assert mcap_counts(recovered) == stamps
    check_metadata_qos(recovered)
    return stamps


def test_sigkill_while_streaming_then_bag_recover(tmp_path: Path) -> None:
    """SIGKILL in the middle of a steady stream, after several chunks: the complete chunks come back."""
    bag = tmp_path / "bag"
    with recorder_and_publisher(bag, "-p", "flush_period:=0.0") as (proc, h):
        deadline = time.monotonic() + 15.0
        while time.monotonic() < deadline:
            h.publish_round()
            h.spin(0.002)  # paced: a steady stream, not a burst
            if _mcap_file(bag).stat().st_size > 6 * CHUNK_SIZE:
                break
        else:
            raise AssertionError(f"the bag to pass 6 chunks ({6 * CHUNK_SIZE} bytes) in 15 s of streaming")
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10.0)
        for _ in range(20):  # the stream goes on a little after the kill
            h.publish_round()
    assert proc.returncode == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()
    with pytest.raises(BagNotClosedError, match="bag_recover"):
        read_bag(bag)

    complete = scan_complete_chunks(_mcap_file(bag))
    assert complete.chunks >= 5 and set(complete.counts) == set(TOPICS), complete
    result = run_bag_recover(str(bag), "--output", str(tmp_path / "recovered"))
    assert result.returncode == 0, result.stderr
    stamps = _check_recovered(tmp_path / "recovered", complete, result.stdout)
    recovered = sum(len(v) for v in stamps.values())
    print(f"sent {sum(h.sent.values())}, recovered {recovered} in {complete.chunks} chunks")
    assert recovered < sum(h.sent.values())


def test_sigkill_loses_at_most_the_open_chunk(tmp_path: Path) -> None:
    """Everything sent was received (the status says so), then SIGKILL: at most the open chunk is lost."""
    bag = tmp_path / "bag"
    with recorder_and_publisher(bag, "-p", "flush_period:=0.0") as (proc, h):
        for _ in range(150):
            h.publish_round()
            h.spin(0.001)  # paced: a steady stream, not a burst
        assert h.all_acked(), "the recorder to acknowledge every message"

        def all_received() -> bool:
            return bool(h.recorder_status) and all(
                h.recorder_status[-1].get(f"{t} written") == str(h.sent[t]) for t in TOPICS
            )

        assert h.spin_until(all_received, 5.0), f"a recorder status, all written: {h.recorder_status[-1:]}"
        chunks_in_status = int(h.recorder_status[-1]["chunks written"])
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10.0)

    complete = scan_complete_chunks(_mcap_file(bag))
    assert complete.chunks == chunks_in_status
    result = run_bag_recover(str(bag), "--output", str(tmp_path / "recovered"))
    assert result.returncode == 0, result.stderr
    stamps = _check_recovered(tmp_path / "recovered", complete, result.stdout)
    lost = sum(h.sent.values()) - sum(len(v) for v in stamps.values())
    print(f"sent {sum(h.sent.values())}, lost {lost}, bound {open_chunk_bound()}")
    assert 0 <= lost <= open_chunk_bound(), (lost, open_chunk_bound())
    assert lost <= complete.most_in_a_chunk


# --------------------------------------------------------------------------------------------
# bag_recover on files cut at chosen places, in place, and on folders that are not bags.
# --------------------------------------------------------------------------------------------


def _write_clean_bag(path: Path, n: int = 120) -> None:
    """A closed bag with small chunks, written as the recorder writes (no ROS needed)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    writer = BagWriter(path, chunk_size=1024)
    writer.open()
    connections = {
        t: writer.add_connection(t, TYPES[t], typestore=store, offered_qos_profiles=[qos_to_rosbags(PUB_QOS)])
        for t in TOPICS
    }
    for i in range(n):
        for topic, connection in connections.items():
            writer.write(connection, 1_000 + i, serialize_message(make_message(topic, i)))
    writer.close()


def test_bag_recover_cut_files(tmp_path: Path) -> None:
    """Cut inside a chunk, right after one, inside its message index, at the header: complete chunks only."""
    clean = tmp_path / "clean"
    _write_clean_bag(clean)
    data = _mcap_file(clean).read_bytes()
    with _mcap_file(clean).open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) >= 6
    chunks = summary.chunk_indexes
    k = len(chunks) // 2
    end_k = chunks[k].chunk_start_offset + chunks[k].chunk_length
    before_k = scan_of(data[: chunks[k].chunk_start_offset], tmp_path)
    through_k = scan_of(data[:end_k], tmp_path)
    assert sum(through_k.values()) > sum(before_k.values()) > 0
    cuts = {
        "inside chunk k": (end_k - chunks[k].chunk_length // 2, before_k),
        "right after chunk k": (end_k, through_k),
        "inside the message index of chunk k": (end_k + 5, through_k),
        "header only": (chunks[0].chunk_start_offset, {}),
        "half the magic": (4, {}),
        "nothing": (0, {}),
    }
    for i, (label, (cut, expected)) in enumerate(cuts.items()):
        bag = tmp_path / f"cut{i}"
        bag.mkdir()
        (bag / "cut.mcap").write_bytes(data[:cut])
        result = bag_recover.recover(bag, tmp_path / f"out{i}")
        got = {t: n for t, n in result.counts.items() if n}
        assert got == expected, label
        recovered = bag_summary(tmp_path / f"out{i}")
        assert recovered == {t: (TYPES[t], n) for t, n in result.counts.items()}, label
    # A complete file comes back whole, with its QoS.
    result = bag_recover.recover(clean, tmp_path / "copy")
    assert result.counts == dict.fromkeys(sorted(TOPICS), 120) and not result.files[0].stop_reason
    check_metadata_qos(tmp_path / "copy")


def scan_of(data: bytes, folder: Path) -> dict[str, int]:
    """:func:`scan_complete_chunks` of some bytes."""
    path = folder / "scan.tmp"
    path.write_bytes(data)
    try:
        return scan_complete_chunks(path).counts
    finally:
        path.unlink()


def test_bag_recover_in_place_keeps_the_original(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    clean = tmp_path / "clean"
    _write_clean_bag(clean)
    data = _mcap_file(clean).read_bytes()
    bag = tmp_path / "killed"
    bag.mkdir()
    cut = data[: len(data) * 2 // 3]
    (bag / "killed.mcap").write_bytes(cut)
    expected = scan_of(cut, tmp_path)

    assert bag_recover.main([str(bag)]) == 0
    assert (bag / "killed.mcap.truncated").read_bytes() == cut
    assert {t: n for t, (_, n) in bag_summary(bag).items()} == expected
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no staging left
    printed = capsys.readouterr().out
    assert "killed.mcap.truncated" in printed and str(sum(expected.values())) in printed

    # A second run leaves the now complete bag alone.
    assert bag_recover.main([str(bag)]) == 2
    assert "metadata.yaml" in capsys.readouterr().err


def test_bag_recover_refuses_what_is_not_a_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "empty").mkdir()
    (tmp_path / "text").mkdir()
    (tmp_path / "text" / "notes.mcap").write_text("not an mcap file\n")
    (tmp_path / "file.mcap").write_bytes(b"\x89MCAP0\r\n")
    clean = tmp_path / "clean"
    _write_clean_bag(clean, n=5)
    cases = {
        "empty": ("no .mcap file",),
        "text": ("not an MCAP file",),
        "file.mcap": ("not a bag folder",),
        "missing": ("no such file",),
    }
    for name, (message,) in cases.items():
        assert bag_recover.main([str(tmp_path / name), "--output", str(tmp_path / f"out_{name}")]) == 2, name
        assert message in capsys.readouterr().err, name
        assert not (tmp_path / f"out_{name}").exists()
    assert bag_recover.main([str(clean), "--output", str(clean)]) == 2
    assert "exists already" in capsys.readouterr().err
    # The command itself exits non-zero with the message on stderr.
    result = run_bag_recover(str(tmp_path / "empty"))
    assert result.returncode == 2 and "no .mcap file" in result.stderr
    shutil.rmtree(clean)
