"""``replay``: play a recorded rosbag2 bag back into the graph.

* Messages are published as the serialized CDR bytes stored in the bag
  (``Publisher.publish(bytes)`` publishes raw), never re-encoded.
* Timing follows the recorded log times: message k is published at wall time
  ``t0 + (log_time_k - log_time_first) / rate`` (checked every ``tick`` s, so
  the timing resolution is one tick).
* QoS per topic comes from the offered QoS stored in the bag: best effort if
  every recorded publisher was best effort, otherwise reliable; transient
  local if every one was; keep last max(depth, 10). Without stored QoS the
  table of :mod:`uvm_correction.ros.qos` is used.
* ``/clock`` (``rosgraph_msgs/Clock``) carries the playback time on the
  recorded time base, at ``clock_frequency`` Hz and right before each message,
  so nodes can run with ``use_sim_time:=true``. On ``loop`` the clock jumps
  back to the start of the bag.
* The process exits 0 at the end of the bag (unless ``loop``), after
  ``end_linger`` s and the acknowledgement of every reliable message, so the
  last messages are not lost when the process ends.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rosbags.interfaces import Connection, ConnectionExtRosbag2, QosDurability, QosReliability
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock

from uvm_correction.ros.conversions import message_class, ns_to_stamp
from uvm_correction.ros.params import ParameterError, ParameterSpec, declare_parameters
from uvm_correction.ros.qos import CLOCK_QOS, keep_last, qos_for
from uvm_correction.ros.runtime import node_main, request_shutdown

PARAMETERS = (
    ParameterSpec("bag", "", "rosbag2 directory to play [path]"),
    ParameterSpec("topics", [], "topics to play (absolute or relative names), empty = all [-]"),
    ParameterSpec("rate", 1.0, "playback speed factor [-]", minimum=1e-3, maximum=1000.0),
    ParameterSpec("publish_clock", True, "publish /clock with the recorded time [-]"),
    ParameterSpec("clock_frequency", 100.0, "/clock publication rate [Hz]", minimum=1.0, maximum=1000.0),
    ParameterSpec("start_offset", 0.0, "skip this much of the bag's beginning [s]", minimum=0.0),
    ParameterSpec("loop", False, "restart at the end of the bag [-]"),
    ParameterSpec("start_delay", 0.0, "wait before the first message [s]", minimum=0.0, maximum=60.0),
    ParameterSpec(
        "wait_for_subscribers",
        False,
        "before starting, wait (at most wait_timeout) until every topic has a subscriber [-]",
    ),
    ParameterSpec(
        "wait_for",
        [],
        "before starting, wait (at most wait_timeout) until each of these nodes subscribes to a played "
        "topic and every discovered subscriber is matched [-]",
    ),
    ParameterSpec("wait_timeout", 10.0, "longest wait for subscribers [s]", minimum=0.0, maximum=600.0),
    ParameterSpec(
        "end_linger",
        0.3,
        "after the last message, wait for reliable acknowledgements and this long before ending [s]",
        minimum=0.0,
        maximum=60.0,
    ),
    ParameterSpec("tick", 0.002, "scheduling period, the timing resolution [s]", minimum=1e-4, maximum=0.1),
)


def _norm(topic: str) -> str:
    return topic if topic.startswith("/") else "/" + topic


def replay_qos(connection: Connection) -> QoSProfile:
    """Publisher QoS for a recorded connection (see module doc)."""
    ext = connection.ext
    offered = list(ext.offered_qos_profiles) if isinstance(ext, ConnectionExtRosbag2) else []
    if not offered:
        return qos_for(connection.topic)
    best_effort = all(q.reliability == QosReliability.BEST_EFFORT for q in offered)
    transient = all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
    depth = max([10, *(int(q.depth) for q in offered)])
    return keep_last(depth, best_effort=best_effort, transient_local=transient)


class Replay(Node):
    """Publishes a bag's messages with their recorded timing."""

    def __init__(self, on_finished: Callable[[], None] | None = None, **node_kwargs: Any) -> None:
        super().__init__("replay", **node_kwargs)
        self.exit_code = 0
        self._reader: Reader | None = None
        p = declare_parameters(self, PARAMETERS)
        bag = p.str("bag")
        if not bag:
            raise ParameterError("parameter 'bag' = '': a bag directory is required")
        self.bag = Path(bag)
        if not (self.bag / "metadata.yaml").is_file():
            raise ParameterError(f"parameter 'bag' = {bag!r}: no rosbag2 directory (metadata.yaml missing)")
        self._rate = p.float("rate")
        self._publish_clock = p.bool("publish_clock")
        self._clock_period_ns = int(1e9 / p.float("clock_frequency"))
        self._loop = p.bool("loop")
        self._on_finished = on_finished if on_finished is not None else (lambda: request_shutdown(self))
        self.finished = False
        self.published: dict[str, int] = {}

        self._reader = Reader(self.bag)
        self._reader.open()
        wanted = {_norm(t) for t in p.strings("topics")}
        conns = [c for c in self._reader.connections if not wanted or c.topic in wanted]
        missing = sorted(wanted - {c.topic for c in conns})
        if missing:
            self.get_logger().warning(f"topics not in {self.bag}: {missing}")
        self._raw_pubs: dict[int, Publisher] = {}
        for c in conns:
            try:
                cls = message_class(c.msgtype)
            except (ImportError, AttributeError, ValueError) as exc:
                self.get_logger().error(f"skipping {c.topic}: type {c.msgtype} not importable: {exc}")
                continue
            self._raw_pubs[c.id] = self.create_publisher(cls, c.topic, replay_qos(c))
            self.published.setdefault(c.topic, 0)
        self._conns = [c for c in conns if c.id in self._raw_pubs]
        self._clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS) if self._publish_clock else None

        self._empty = sum(c.msgcount for c in self._conns) == 0
        if self._empty:
            self.get_logger().warning(f"nothing to play in {self.bag} for the chosen topics")
        self._bag_start = 0 if self._empty else self._reader.start_time
        self._play_start = self._bag_start + int(p.float("start_offset") * 1e9)
        self._iter: Iterator[tuple[Connection, int, bytes]] | None = None
        self._next: tuple[Connection, int, bytes] | None = None
        self._wall_start_ns = 0
        self._last_clock_wall = -(2**62)
        self._wait_subs = p.bool("wait_for_subscribers")
        self._wait_nodes = p.strings("wait_for")
        self._wait_deadline = time.monotonic() + p.float("wait_timeout")
        self._not_before = time.monotonic() + p.float("start_delay")
        self._started = False
        self._end_linger = p.float("end_linger")
        self._ended_at: float | None = None
        self.get_logger().info(
            f"playing {len(self._conns)} topic(s) of {self.bag} at rate {self._rate:g}"
            f"{' (loop)' if self._loop else ''}"
        )
        self._timer = self.create_timer(p.float("tick"), self._on_tick)

    # ------------------------------------------------------------------ playback

    def _restart(self) -> None:
        assert self._reader is not None
        self._iter = self._reader.messages(connections=self._conns, start=self._play_start)
        self._next = next(self._iter, None)
        self._wall_start_ns = time.monotonic_ns()

    def _ready(self) -> bool:
        now = time.monotonic()
        if now < self._not_before:
            return False
        if now >= self._wait_deadline:
            missing = self.missing_subscribers()
            if missing:
                self.get_logger().error(
                    f"starting after wait_timeout although not subscribed yet: {', '.join(missing)}"
                )
            return True
        if self._wait_subs and not all(pub.get_subscription_count() > 0 for pub in self._raw_pubs.values()):
            return False
        return not self.missing_subscribers()

    def missing_subscribers(self) -> list[str]:
        """The wait_for nodes not yet subscribed to any played topic, or ``unmatched <topic>``."""
        if not self._wait_nodes:
            return []
        seen: set[str] = set()
        missing = []
        for pub in self._raw_pubs.values():
            infos = self.get_subscriptions_info_by_topic(pub.topic_name)
            seen.update(info.node_name for info in infos)
            if pub.get_subscription_count() < len(infos):
                missing.append(f"unmatched {pub.topic_name}")
        return [n for n in self._wait_nodes if n not in seen] + missing

    def playback_time_ns(self) -> int:
        """Current playback time on the recorded time base [ns]."""
        return self._play_start + int((time.monotonic_ns() - self._wall_start_ns) * self._rate)

    def _send_clock(self, bag_time_ns: int, force: bool = False) -> None:
        if self._clock_pub is None or self._empty:
            return
        wall = time.monotonic_ns()
        if force or wall - self._last_clock_wall >= self._clock_period_ns:
            self._clock_pub.publish(Clock(clock=ns_to_stamp(max(0, bag_time_ns))))
            self._last_clock_wall = wall

    def _on_tick(self) -> None:
        if self.finished:
            return
        if self._ended_at is not None:
            self._linger()
            return
        if not self._started:
            if not self._ready():
                return
            self._started = True
            self._restart()
        now_bag = self.playback_time_ns()
        if self._next is not None and self._next[1] <= now_bag:
            self._send_clock(now_bag, force=True)
        else:
            self._send_clock(now_bag)
        while self._next is not None and self._next[1] <= now_bag:
            conn, _, raw = self._next
            self._raw_pubs[conn.id].publish(bytes(raw))
            self.published[conn.topic] += 1
            assert self._iter is not None
            self._next = next(self._iter, None)
        if self._next is None:
            if self._loop:
                self._restart()
                return
            self._ended_at = time.monotonic()
            self.get_logger().info(f"end of bag: published {self.published}")
            self._linger()

    def _linger(self) -> None:
        """Give the last messages time to arrive (subscribers still matching) before finishing."""
        assert self._ended_at is not None
        if time.monotonic() - self._ended_at < self._end_linger:
            return
        for pub in self._raw_pubs.values():
            pub.wait_for_all_acked(Duration(seconds=1.0))
        self.finished = True
        self._timer.cancel()
        self._on_finished()

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None
        super().destroy_node()


main = node_main(Replay, "replay")


if __name__ == "__main__":
    main()
