"""``recorder``: write pipeline topics into a rosbag2 (version 9, MCAP storage) bag.

* Topic types are discovered from the graph (``get_topic_names_and_types``,
  polled every ``discovery_period`` s) once a publisher exists, so topics whose
  message packages are added later need no change here.
* The subscription QoS follows the publishers' offered QoS: best effort if any
  publisher is best effort (a reliable subscription would not match it),
  otherwise reliable; transient local only if every publisher is. The offered
  QoS of all publishers is stored in the bag metadata and, as YAML, in the
  ``offered_qos_profiles`` metadata of each MCAP channel.
* Messages are subscribed with ``raw=True`` and written exactly as received
  (CDR bytes, never re-encoded); header stamps remain inside the messages.
* Log time of every message = receive time [ns] on the node clock (system
  time, or ``/clock`` when ``use_sim_time`` is true).
* Messages received and written are counted per topic. The counts are in the
  ``status`` values (``<topic> received``, ``<topic> written``) and are logged
  when the bag is closed.

Stopping
    SIGINT and SIGTERM close the bag cleanly: the messages DDS has already
    delivered to the subscriptions but the executor has not yet handed over are
    taken and written too, then the last chunk, the MCAP summary and
    ``metadata.yaml`` are written. Every message received is then in the bag;
    the exit code is 1 if one was not (written != received).

SIGKILL, a crash
    Nothing runs at exit: no summary, no footer, no ``metadata.yaml``, and no
    reader opens the folder as a bag. The messages are in MCAP chunks, held in
    memory until the chunk holds more than ``chunk_size`` bytes or the
    ``flush_period`` timer fires, then written and flushed to the operating
    system at once. A killed process loses only its memory, so every closed
    chunk survives and ``bag_recover BAG`` (:mod:`uvm_correction.bags.bag_recover`)
    turns the folder back into a complete bag. Lost is at most the open chunk:
    at most ``chunk_size / (31 B + message size)`` messages (the 31 B are the
    MCAP message record's own fields), and about ``flush_period`` s of
    recording. Smaller chunks lose less; each chunk costs about 50 B plus 15 B
    per topic in the file and 75 B plus 10 B per topic in the summary. Messages
    DDS had delivered but the recorder had not yet taken are lost too. The
    file is not fsync'ed: after a power cut, what the operating system had not
    yet written is lost as well.

Message definitions are taken from the ROS 2 Jazzy type store of ``rosbags``;
a type unknown there is looked up as ``share/<pkg>/msg/<Name>.msg`` through the
ament index, so its definition lands in the MCAP schema as well.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from datetime import datetime
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Connection, Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime as RosbagsQosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from uvm_correction.ros.conversions import message_class
from uvm_correction.ros.params import ParameterError, ParameterSpec, declare_parameters
from uvm_correction.ros.qos import keep_last
from uvm_correction.ros.readiness import READY_KEY, ready_text
from uvm_correction.ros.runtime import node_main, request_shutdown
from uvm_correction.ros.status import StatusReporter

PIPELINE_TOPICS = [
    "nav/pose",
    "gyro/imu",
    "truth/vehicle_pose",
    "truth/imu",
    "fps/target",
    "cmt/target",
    "ipk/joint_command",
    "joint_states",
    "arm/effector_pose",
    "arm/deviation",
    "status",
    "fps/program_start",
]

OPTIONAL_TOPICS = ["fps/twist"]
"""Recorded when published, never waited for: a pilot's twists exist only while someone teleoperates."""

PARAMETERS = (
    ParameterSpec("topics", list(PIPELINE_TOPICS), "topics to record (relative names) [-]"),
    ParameterSpec(
        "optional_topics",
        list(OPTIONAL_TOPICS),
        "topics recorded once a publisher appears, not waited for: ready without them (relative names) [-]",
        list_type="str",
    ),
    ParameterSpec(
        "output",
        "",
        "bag directory to create [path]; empty = ./bags_recorded/<YYYYmmdd_HHMMSS>; must not exist",
    ),
    ParameterSpec("max_duration", 0.0, "stop after this recording time, 0 = unlimited [s]", minimum=0.0),
    ParameterSpec(
        "discovery_period", 0.2, "period of polling the graph for topic types [s]", minimum=0.01, maximum=10.0
    ),
    ParameterSpec(
        "queue_depth",
        1000,
        "subscription history depth: 1 s of a 1 kHz topic, so a stalled recorder loses none [messages]",
        minimum=1,
        maximum=100000,
    ),
    ParameterSpec(
        "chunk_size",
        65536,
        "MCAP chunk size before it is written to disk [bytes]",
        minimum=1024,
        maximum=2**20,
    ),
    ParameterSpec(
        "flush_period", 1.0, "write the pending MCAP chunk at least this often, 0 = off [s]", minimum=0.0
    ),
)


class SmallChunkMcapWriter(McapWriter):
    """rosbags' MCAP storage with a configurable chunk size and an explicit flush.

    rosbags 0.11.9 keeps a chunk in memory until it exceeds a fixed 1 MiB and
    offers no setting for it; this subclass closes chunks earlier.
    """

    chunk_size: int = 65536

    @property
    def chunks_written(self) -> int:
        """Chunks closed and written to the file so far."""
        return len(self.chunks)

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """Write one message; close the chunk once it exceeds ``chunk_size``.

        A closed chunk is flushed to the operating system at once, so that a
        killed process loses no more than its open chunk.
        """
        chunks_before = len(self.chunks)
        super().write(connection, timestamp, data)  # closes a chunk itself beyond 1 MiB
        if self.chunk.msgs and self.chunk.bio.tell() > self.chunk_size:
            self.close_chunk()
        if len(self.chunks) != chunks_before:
            self.bio.flush()

    def flush(self) -> None:
        """Close the pending chunk (if it holds messages) and flush the file."""
        if self.chunk.msgs:
            self.close_chunk()
        self.bio.flush()


class BagWriter(Writer):
    """rosbags ``Writer`` using :class:`SmallChunkMcapWriter` for MCAP storage."""

    STORAGE_PLUGINS: Mapping[StoragePlugin, Any] = {
        **Writer.STORAGE_PLUGINS,
        StoragePlugin.MCAP: SmallChunkMcapWriter,
    }

    def __init__(self, path: Path | str, chunk_size: int = 65536) -> None:
        super().__init__(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._chunk_size = chunk_size

    def open(self) -> None:
        """Create the bag directory and MCAP file."""
        super().open()
        storage = self.storage
        assert isinstance(storage, SmallChunkMcapWriter)
        storage.chunk_size = self._chunk_size

    def flush(self) -> None:
        """Write the pending chunk to disk."""
        storage = self.storage
        if isinstance(storage, SmallChunkMcapWriter):
            storage.flush()

    @property
    def chunks_written(self) -> int:
        """Chunks written to the file so far (0 once closed)."""
        storage = self.storage
        return storage.chunks_written if isinstance(storage, SmallChunkMcapWriter) else 0


def default_output(now: datetime | None = None) -> Path:
    """``./bags_recorded/<YYYYmmdd_HHMMSS>`` (with a suffix if that exists)."""
    stamp = (now or datetime.now()).strftime("%Y%m%d_%H%M%S")
    base = Path("bags_recorded") / stamp
    candidate, i = base, 1
    while candidate.exists():
        candidate = base.with_name(f"{stamp}_{i}")
        i += 1
    return candidate


def _duration_to_qostime(duration: Any) -> RosbagsQosTime:
    sec, nsec = divmod(int(duration.nanoseconds), 1_000_000_000)
    return RosbagsQosTime(sec, nsec)


def _enum_by_name(enum_cls: Any, value: Any) -> Any:
    name = getattr(value, "name", str(value)).upper()
    return enum_cls.__members__.get(name, enum_cls.UNKNOWN)


def qos_to_rosbags(profile: QoSProfile) -> Qos:
    """rclpy ``QoSProfile`` -> rosbags ``Qos`` (for the bag metadata)."""
    return Qos(
        _enum_by_name(QosHistory, profile.history),
        int(profile.depth),
        _enum_by_name(QosReliability, profile.reliability),
        _enum_by_name(QosDurability, profile.durability),
        _duration_to_qostime(profile.deadline),
        _duration_to_qostime(profile.lifespan),
        _enum_by_name(QosLiveliness, profile.liveliness),
        _duration_to_qostime(profile.liveliness_lease_duration),
        bool(profile.avoid_ros_namespace_conventions),
    )


def subscription_qos(offered: list[QoSProfile], depth: int) -> QoSProfile:
    """QoS that matches every offered profile and loses as little as they allow."""
    best_effort = any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in offered)
    transient = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return keep_last(depth, best_effort=best_effort, transient_local=transient)


class Recorder(Node):
    """Records the configured topics into an MCAP rosbag2 directory."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("recorder", **node_kwargs)
        self.open_files = True
        """The bag is open until destroy_node has closed it: the runtime never ends the process then."""
        self.exit_code = 0
        self._writer: BagWriter | None = None
        p = declare_parameters(self, PARAMETERS)
        self._topics = [self.resolve_topic_name(t) for t in p.strings("topics")]
        if not self._topics:
            raise ParameterError("parameter 'topics' = []: nothing to record (allowed: a non-empty list)")
        out = p.str("output")
        self.output = Path(out) if out else default_output()
        if self.output.exists():
            raise ParameterError(
                f"parameter 'output' = {out!r}: {self.output} exists already; "
                "the recorder never overwrites a bag (choose a new directory)"
            )
        self._max_duration = p.float("max_duration")
        self._depth = p.int("queue_depth")
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        required = set(self._topics)
        self._optional = {self.resolve_topic_name(t) for t in p.strings("optional_topics")} - required
        self._pending = list(dict.fromkeys([*self._topics, *sorted(self._optional)]))
        self._connections: dict[str, Connection] = {}
        self._received: dict[str, int] = {t: 0 for t in self._pending}
        self._written: dict[str, int] = {t: 0 for t in self._pending}
        self._chunks = 0
        self._raw_subs: dict[str, Any] = {}
        self._failed: set[str] = set()

        self._writer = BagWriter(self.output, chunk_size=p.int("chunk_size"))
        self._writer.open()
        self._started = time.monotonic()
        self.get_logger().info(f"recording {self._pending} into {self.output}")
        self.status = StatusReporter(self, self._status_values)

        # Discovery and flushing run on the steady clock: under use_sim_time they must not wait for /clock.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(
            p.float("discovery_period"),
            self._discover,
            clock=steady,
        )
        self._discover()
        flush_period = p.float("flush_period")
        if flush_period > 0.0:
            self.create_timer(flush_period, self._flush, clock=steady)
        if self._max_duration > 0.0:
            self.create_timer(min(0.05, self._max_duration), self._check_duration)

    # ------------------------------------------------------------------ discovery

    def _msgdef_known(self, msgtype: str) -> bool:
        if msgtype in self._typestore.fielddefs:
            return True
        try:
            from ament_index_python.packages import get_package_share_directory

            pkg, sub, name = msgtype.split("/")
            path = Path(get_package_share_directory(pkg)) / sub / f"{name}.msg"
            self._typestore.register(get_types_from_msg(path.read_text(), msgtype))
            self._typestore.generate_msgdef(msgtype, ros_version=2)
            return True
        except Exception as exc:
            self.get_logger().error(f"no message definition for {msgtype}: {exc}")
            return False

    def _discover(self) -> None:
        if not self._pending or self._writer is None:
            return
        graph = dict(self.get_topic_names_and_types())
        for topic in list(self._pending):
            types = graph.get(topic)
            if not types:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # only subscribers so far: no offered QoS to follow yet
            msgtype = types[0]
            if len(types) > 1:
                self.get_logger().warning(f"{topic} has several types {types}; recording {msgtype}")
            self._pending.remove(topic)
            try:
                msg_class = message_class(msgtype)
            except (ImportError, AttributeError, ValueError) as exc:
                self.get_logger().error(f"cannot record {topic}: type {msgtype} not importable: {exc}")
                self._failed.add(topic)
                continue
            if not self._msgdef_known(msgtype):
                self._failed.add(topic)
                continue
            offered = [info.qos_profile for info in publishers]
            self._connections[topic] = self._writer.add_connection(
                topic,
                msgtype,
                typestore=self._typestore,
                offered_qos_profiles=[qos_to_rosbags(q) for q in offered],
            )
            qos = subscription_qos(offered, self._depth)
            self._raw_subs[topic] = self.create_subscription(
                msg_class, topic, self._make_callback(topic), qos, raw=True
            )
            self.get_logger().info(
                f"recording {topic} [{msgtype}] ({qos.reliability.name.lower()}, "
                f"{len(publishers)} publisher(s))"
            )
        if not self._pending:
            self._discovery_timer.cancel()
        self._update_status()

    def _make_callback(self, topic: str) -> Any:
        connection = self._connections[topic]

        def _callback(data: bytes) -> None:
            self._received[topic] += 1
            writer = self._writer
            if writer is not None:
                writer.write(connection, self.get_clock().now().nanoseconds, data)
                self._written[topic] += 1

        return _callback

    def _drain(self) -> int:
        """Take and write what DDS delivered but the executor has not handed over yet.

        At a stop the spin loop ends between callbacks; without this, messages
        already in a subscription's queue would be lost although they arrived.
        """
        taken_total = 0
        for topic, sub in self._raw_subs.items():
            callback = sub.callback
            for _ in range(10 * self._depth):
                try:
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, sub.raw)
                except Exception as exc:  # a subscription already torn down: nothing to take
                    self._log(f"{topic}: could not take queued messages: {exc}")
                    break
                if taken is None:
                    break
                callback(taken[0])
                taken_total += 1
        return taken_total

    # ------------------------------------------------------------------ status

    def _update_status(self) -> None:
        recording = len(self._connections)
        if recording == 0:
            self.status.update(DiagnosticStatus.STALE, "waiting for publishers")
        elif self._failed:
            self.status.update(DiagnosticStatus.WARN, f"recording {recording} topic(s), some not recordable")
        else:
            self.status.update(DiagnosticStatus.OK, f"recording {recording} topic(s)")

    def _status_values(self) -> dict[str, str]:
        values = {"bag": str(self.output)}
        for topic in self._received:
            values[f"{topic} received"] = str(self._received[topic])
            values[f"{topic} written"] = str(self._written[topic])
        writer = self._writer
        values["chunks written"] = str(writer.chunks_written if writer is not None else self._chunks)
        required = [t for t in self._pending if t not in self._optional]
        if required:
            values["waiting for"] = ", ".join(required)
        values[READY_KEY] = ready_text(f"waiting for {', '.join(required)}" if required else None)
        if self._failed:
            values["not recordable"] = ", ".join(sorted(self._failed))
        return values

    # ------------------------------------------------------------------ housekeeping

    def _flush(self) -> None:
        if self._writer is not None:
            self._writer.flush()

    def _check_duration(self) -> None:
        if time.monotonic() - self._started >= self._max_duration:
            self.get_logger().info(f"max_duration {self._max_duration:g} s reached")
            request_shutdown(self)

    @property
    def received_counts(self) -> dict[str, int]:
        """Messages received per topic."""
        return dict(self._received)

    def close_bag(self) -> dict[str, tuple[int, int]]:
        """Stop recording and close the bag (idempotent); return ``{topic: (received, written)}``."""
        writer = self._writer
        if writer is None:
            return {}
        drained = self._drain()
        for sub in self._raw_subs.values():
            self.destroy_subscription(sub)
        self._raw_subs.clear()
        written = {c.topic: writer.counts[c.id] for c in writer.connections}
        recorded = [*self._topics, *sorted(self._optional)]
        summary = {t: (self._received.get(t, 0), written.get(t, 0)) for t in recorded}
        self._writer = None
        storage = writer.storage
        writer.close()
        if isinstance(storage, SmallChunkMcapWriter):
            self._chunks = storage.chunks_written
        lines = [f"  {t}: received {r}, written {w}" for t, (r, w) in summary.items()]
        lines.append(f"  taken from the queues at the stop: {drained}")
        never = [t for t in self._pending if t not in self._failed and t not in self._optional]
        text = f"bag closed: {self.output}\n" + "\n".join(lines)
        if never:
            text += f"\n  never published: {never}"
        if self._failed:
            text += f"\n  not recordable: {sorted(self._failed)}"
        lost = sum(r - w for r, w in summary.values())
        self._log(text if lost == 0 else text + f"\n  LOST {lost} message(s)")
        if lost:
            self.exit_code = 1
        return summary

    def _log(self, text: str) -> None:
        try:
            self.get_logger().info(text)
        except Exception:
            print(text, flush=True)

    def destroy_node(self) -> None:
        """Close the bag (metadata.yaml written), then destroy the node."""
        self.close_bag()
        self.open_files = False  # the process may now end even if rclpy's teardown hangs (runtime)
        super().destroy_node()


main = node_main(Recorder, "recorder")


if __name__ == "__main__":
    main()
