"""In-process delivery between nodes that share a process (``composed``).

rclpy has no intra-process transport: a message from one node to another in
the same process is serialised, written to DDS and taken back, at about the
cost of a hop between two processes. :func:`connect` wires such pairs
directly instead, as rclcpp's intra-process communication does:

* A subscription is served in-process when a node of the process publishes
  on the same resolved topic name (remaps and namespaces applied) with the
  same message type, the subscription takes typed messages (not ``raw``) and
  the two QoS would match in DDS (a reliable subscription does not take a
  best-effort publisher). Its DDS reader is then destroyed, so it never gets
  a second copy from DDS.
* The publisher's ``publish`` hands each message to those subscriptions'
  callbacks and writes it to DDS only while some subscriber outside the
  process is matched (a recorder, a plot, another node), so nothing outside
  changes. Its ``get_subscription_count`` counts the in-process subscriptions
  too, so a node's readiness check ("a subscriber on my output") holds in
  ``composed`` as across processes.
* Deliveries run in the publishing thread, in publish order, breadth first:
  a message published from inside a delivered callback is queued and
  delivered after that callback returns, never from within it. The receiver
  gets the publisher's message object itself, not a copy: every node of the
  package builds a new message per publish and never changes a received one.
* A topic served in-process takes messages from its in-process publisher
  only. A publisher of the same topic in another process is not heard; a
  check every :data:`CHECK_PERIOD` warns about one.

Not used with the multi-threaded executor: it would run a node's callbacks
beside its callback group's others.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import ReliabilityPolicy
from rclpy.subscription import Subscription

CHECK_PERIOD = 2.0
"""[s] between checks for a publisher outside the process on a topic served in-process."""
LOGGER = get_logger("intra_process")


@dataclass
class Route:
    """One topic served in-process: its publisher and the callbacks it feeds."""

    topic: str
    publisher: Publisher
    publisher_node: str
    subscriber_nodes: list[str] = field(default_factory=list)
    callbacks: list[Callable[[Any], None]] = field(default_factory=list)
    delivered: int = 0
    written_to_dds: int = 0
    outside_publishers_reported: bool = False
    dds_subscription_count: Callable[[], int] | None = None
    """The publisher's own ``get_subscription_count`` (DDS readers only), before :func:`connect`."""


class IntraProcessBus:
    """The routes of one process, and the publish that replaces each route's DDS publish."""

    def __init__(self) -> None:
        self.routes: dict[str, Route] = {}
        # One thread publishes (the executor's; never the multi-threaded executor, see the module).
        self._queue: deque[tuple[Route, Any]] = deque()
        self._draining = False

    def publish(self, route: Route, dds_publish: Callable[[Any], None], msg: Any) -> None:
        """Write ``msg`` to DDS if anyone outside listens, then deliver it to the in-process callbacks."""
        dds_count = route.dds_subscription_count or route.publisher.get_subscription_count
        if dds_count() > 0:
            dds_publish(msg)
            route.written_to_dds += 1
        queue = self._queue
        queue.append((route, msg))
        if self._draining:
            return
        self._draining = True
        try:
            while queue:
                pending, message = queue.popleft()
                pending.delivered += 1
                for callback in pending.callbacks:
                    callback(message)
        finally:
            self._draining = False
            queue.clear()


def _qos_compatible(publisher: Publisher, subscription: Subscription) -> bool:
    """DDS's rule for reliability: a reliable reader needs a reliable writer."""
    wants_reliable = subscription.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    return not wants_reliable or publisher.qos_profile.reliability == ReliabilityPolicy.RELIABLE


def _takes_message_only(subscription: Subscription) -> bool:
    return not subscription.raw and subscription._callback_type == Subscription.CallbackType.MessageOnly


def connect(nodes: Sequence[Node]) -> IntraProcessBus:
    """Serve in-process every subscription of ``nodes`` that one of ``nodes`` publishes; see the module."""
    bus = IntraProcessBus()
    publishers: dict[str, tuple[Node, Publisher]] = {}
    shared: set[str] = set()  # published by two nodes of the process (``status``): left to DDS
    for node in nodes:
        for publisher in node.publishers:
            topic = publisher.topic_name
            if topic in publishers:
                shared.add(topic)
            publishers[topic] = (node, publisher)
    for node in nodes:
        for subscription in list(node.subscriptions):
            topic = subscription.topic_name
            source = publishers.get(topic)
            if source is None or topic in shared or source[0] is node:
                continue
            publisher_node, publisher = source
            if (
                publisher.msg_type is not subscription.msg_type
                or not _takes_message_only(subscription)
                or not _qos_compatible(publisher, subscription)
            ):
                continue
            route = bus.routes.get(topic)
            if route is None:
                route = bus.routes[topic] = Route(topic, publisher, publisher_node.get_name())
            route.callbacks.append(subscription.callback)
            route.subscriber_nodes.append(node.get_name())
            node.destroy_subscription(subscription)
    for route in bus.routes.values():
        dds_publish = route.publisher.publish
        # Instance attributes shadow Publisher.publish and get_subscription_count: the node's own calls
        # now go through the bus. Replacing a method is deliberate here, hence the two ignores.
        route.publisher.publish = _bound_publish(bus, route, dds_publish)  # type: ignore[method-assign,assignment]
        route.dds_subscription_count = route.publisher.get_subscription_count
        route.publisher.get_subscription_count = _counting_in_process(route)  # type: ignore[method-assign]
    if bus.routes:
        for route in bus.routes.values():
            subscribers = ", ".join(route.subscriber_nodes)
            LOGGER.info(
                f"in-process: {route.topic} from {route.publisher_node} to {subscribers} "
                "(written to DDS only while a subscriber outside this process is matched)"
            )
        host = nodes[0]
        host.create_timer(CHECK_PERIOD, lambda: check_outside_publishers(host, bus))
    return bus


def _bound_publish(
    bus: IntraProcessBus, route: Route, dds_publish: Callable[[Any], None]
) -> Callable[[Any], None]:
    def publish(msg: Any) -> None:
        bus.publish(route, dds_publish, msg)

    return publish


def _counting_in_process(route: Route) -> Callable[[], int]:
    dds_count = route.dds_subscription_count
    assert dds_count is not None

    def get_subscription_count() -> int:
        return dds_count() + len(route.callbacks)

    return get_subscription_count


def check_outside_publishers(host: Node, bus: IntraProcessBus) -> None:
    """Warn (once per episode) about a publisher elsewhere on a topic this process serves itself."""
    for route in bus.routes.values():
        outside = host.count_publishers(route.topic) - 1
        if outside > 0 and not route.outside_publishers_reported:
            subscribers = ", ".join(route.subscriber_nodes)
            LOGGER.warning(
                f"{outside} publisher(s) of {route.topic} outside this process are not heard: "
                f"{subscribers} take {route.topic} from {route.publisher_node} in-process "
                "(start composed with --no-intra-process to take it from DDS)"
            )
        route.outside_publishers_reported = outside > 0
