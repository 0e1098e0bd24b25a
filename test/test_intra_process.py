"""In-process delivery between nodes of one process (:mod:`uvm_correction.ros.intra_process`).

Nodes in one private context: which subscriptions are served in-process and
which are left to DDS, delivery order, and that a message reaches DDS only
while a subscriber outside the connected nodes is matched.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.context import Context
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_helpers import make_executor, ros_context, spin_until

from uvm_correction.ros.intra_process import IntraProcessBus, check_outside_publishers, connect

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)


@pytest.fixture()
def ctx() -> Iterator[Context]:
    with ros_context() as context:
        yield context


@dataclass
class Pair:
    """Two connected nodes: ``source`` publishes ``/x``, ``sink`` collects it in ``got``."""

    source: Node
    sink: Node
    publisher: Publisher
    got: list[PoseStamped]
    bus: IntraProcessBus


@pytest.fixture()
def pair(ctx: Context) -> Iterator[Pair]:
    source = Node("source", context=ctx)
    sink = Node("sink", context=ctx)
    publisher = source.create_publisher(PoseStamped, "x", RELIABLE)
    got: list[PoseStamped] = []
    sink.create_subscription(PoseStamped, "x", got.append, RELIABLE)
    yield Pair(source, sink, publisher, got, connect([source, sink]))
    source.destroy_node()
    sink.destroy_node()


def pose(stamp_s: int) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp.sec = stamp_s
    msg.header.frame_id = "world"
    return msg


def test_subscription_served_in_process_gets_the_message_at_once(pair: Pair) -> None:
    assert list(pair.bus.routes) == ["/x"]
    assert list(pair.sink.subscriptions) == []  # its DDS reader is gone: no second copy from DDS
    msg = pose(1)
    pair.publisher.publish(msg)
    assert pair.got == [msg] and pair.got[0] is msg  # delivered inside publish(), no executor needed
    assert pair.bus.routes["/x"].written_to_dds == 0  # nobody outside listens


def test_a_message_published_from_a_delivery_waits_until_that_delivery_returns(ctx: Context) -> None:
    first, middle, last = (Node(name, context=ctx) for name in ("first", "middle", "last"))
    out_first = first.create_publisher(PoseStamped, "a", RELIABLE)
    out_middle = middle.create_publisher(PoseStamped, "b", RELIABLE)
    events: list[str] = []

    def on_a(msg: PoseStamped) -> None:
        events.append(f"middle got a{msg.header.stamp.sec}")
        out_middle.publish(pose(msg.header.stamp.sec))
        events.append(f"middle done a{msg.header.stamp.sec}")

    middle.create_subscription(PoseStamped, "a", on_a, RELIABLE)

    def on_b(msg: PoseStamped) -> None:
        events.append(f"last got b{msg.header.stamp.sec}")

    last.create_subscription(PoseStamped, "b", on_b, RELIABLE)
    connect([first, middle, last])
    out_first.publish(pose(1))
    out_first.publish(pose(2))
    assert events == [
        "middle got a1",
        "middle done a1",
        "last got b1",
        "middle got a2",
        "middle done a2",
        "last got b2",
    ]
    for node in (first, middle, last):
        node.destroy_node()


def test_left_to_dds_raw_best_effort_to_reliable_shared_topic_own_node(ctx: Context) -> None:
    # (A different type on one topic is refused too; one DDS participant cannot hold both types.)
    a = Node("a", context=ctx)
    b = Node("b", context=ctx)
    c = Node("c", context=ctx)
    a.create_publisher(PoseStamped, "raw", RELIABLE)
    b.create_subscription(PoseStamped, "raw", lambda _: None, RELIABLE, raw=True)
    a.create_publisher(PoseStamped, "lossy", BEST_EFFORT)
    b.create_subscription(PoseStamped, "lossy", lambda _: None, RELIABLE)  # DDS would not match them
    a.create_publisher(PoseStamped, "own", RELIABLE)
    a.create_publisher(PoseStamped, "shared", RELIABLE)
    c.create_publisher(PoseStamped, "shared", RELIABLE)  # two publishers in one process: like ``status``
    b.create_subscription(PoseStamped, "shared", lambda _: None, RELIABLE)
    a.create_subscription(PoseStamped, "own", lambda _: None, RELIABLE)  # a node's own topic
    a.create_publisher(PoseStamped, "best_effort_both", BEST_EFFORT)
    b.create_subscription(PoseStamped, "best_effort_both", lambda _: None, BEST_EFFORT)
    bus = connect([a, b, c])
    assert list(bus.routes) == ["/best_effort_both"]
    assert sorted(s.topic_name for s in b.subscriptions) == ["/lossy", "/raw", "/shared"]
    assert [s.topic_name for s in a.subscriptions] == ["/own"]
    for node in (a, b, c):
        node.destroy_node()


def test_written_to_dds_while_a_subscriber_outside_is_matched(ctx: Context, pair: Pair) -> None:
    publisher, route = pair.publisher, pair.bus.routes["/x"]
    publisher.publish(pose(1))
    assert route.written_to_dds == 0
    # The in-process subscription counts (readiness checks ask for "a subscriber on my output").
    assert publisher.get_subscription_count() == 1
    outside_node = Node("outside", context=ctx)  # not connected: it stands for another process
    outside: list[PoseStamped] = []
    outside_node.create_subscription(PoseStamped, "x", outside.append, RELIABLE)
    executor = make_executor(ctx, outside_node)
    try:
        assert spin_until(executor, lambda: publisher.get_subscription_count() == 2, timeout=10.0), (
            "the outside node's subscription to match"
        )
        publisher.publish(pose(2))
        assert spin_until(executor, lambda: len(outside) == 1, timeout=10.0), "the message through DDS"
    finally:
        executor.shutdown()
    assert route.written_to_dds == 1 and route.delivered == 2
    assert [m.header.stamp.sec for m in pair.got] == [1, 2]
    assert outside[0].header.stamp.sec == 2 and outside[0].header.frame_id == "world"
    outside_node.destroy_node()


def test_remapped_names_are_matched_after_resolution() -> None:
    with ros_context(["--ros-args", "-r", "sink:in:=/shared/y"]) as context:
        source = Node("source", namespace="/shared", context=context)
        sink = Node("sink", context=context)
        publisher = source.create_publisher(PoseStamped, "y", RELIABLE)
        got: list[PoseStamped] = []
        sink.create_subscription(PoseStamped, "in", got.append, RELIABLE)
        assert list(connect([source, sink]).routes) == ["/shared/y"]
        publisher.publish(pose(3))
        assert len(got) == 1
        source.destroy_node()
        sink.destroy_node()


def test_a_publisher_outside_on_a_topic_served_in_process_is_reported(ctx: Context, pair: Pair) -> None:
    source, bus = pair.source, pair.bus
    route = bus.routes["/x"]
    check_outside_publishers(source, bus)
    assert not route.outside_publishers_reported
    elsewhere = Node("elsewhere", context=ctx)  # stands for another process: its messages are not heard
    other = elsewhere.create_publisher(PoseStamped, "x", RELIABLE)
    check_outside_publishers(source, bus)
    assert route.outside_publishers_reported
    elsewhere.destroy_publisher(other)
    check_outside_publishers(source, bus)
    assert not route.outside_publishers_reported  # reported again should one come back
    elsewhere.destroy_node()
