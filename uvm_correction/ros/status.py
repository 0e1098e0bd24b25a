"""The ``status`` topic every node publishes: one DiagnosticStatus named after the node.

The periodic publication runs on the steady (wall) clock, not the node's
clock: under ``use_sim_time`` a node still reports while ``/clock`` has not
started or is paused, which is when a launcher needs to know it is up. The value ``spinning`` is
``yes`` from the first periodic publication on: the node's executor runs its
callbacks (a node whose subscriptions exist may still be starting up).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.publisher import Publisher

from uvm_correction.core.vehicle.stamp_check import FaultLog
from uvm_correction.ros.conversions import worse_level
from uvm_correction.ros.qos import STATE_QOS

SPINNING_KEY = "spinning"


class StatusReporter:
    """One DiagnosticStatus (name = node name) on ``status``: every ``period`` s and on change."""

    def __init__(self, node: Node, values: Callable[[], dict[str, str]], period: float = 1.0) -> None:
        self._node = node
        self._values = values
        self._publisher = node.create_publisher(DiagnosticArray, "status", STATE_QOS)
        self.level: bytes = DiagnosticStatus.STALE
        self.message = "starting"
        self._last: tuple[bytes, str] | None = None
        self._spinning = False
        self._timer = node.create_timer(period, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _tick(self) -> None:
        self._spinning = True
        self.publish()

    def update(self, level: bytes, message: str) -> None:
        """Set the status; publish at once if the level or the message changed."""
        self.level, self.message = level, message
        if (level, message) != self._last:
            self.publish()

    def publish(self) -> None:
        """Publish the current status now."""
        status = DiagnosticStatus(level=self.level, name=self._node.get_name(), message=self.message)
        values = self._values()
        values[SPINNING_KEY] = "yes" if self._spinning else "no"
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray()
        array.header.stamp = self._node.get_clock().now().to_msg()
        array.status = [status]
        self._publisher.publish(array)
        self._last = (self.level, self.message)


def log_published_at_shutdown(node: Node, totals: Iterable[tuple[Publisher, int]]) -> None:
    """Log ``published at shutdown: <topic> <count>, ...`` (the last status may be a period old), so
    that a recording can be checked for losses."""
    text = ", ".join(f"{publisher.topic_name} {count}" for publisher, count in totals)
    node.get_logger().info(f"published at shutdown: {text}")


REJECTED = "rejected|"
"""FaultLog key prefix of a refused input message: ``rejected|<topic>|<what was wrong>``."""


class InputState:
    """A node's own state (level, message) on its status, made at least WARN while input messages
    were refused within ``window`` [s]; the refusals warned through ``faults`` (rate-limited).
    Nothing is published before the first :meth:`refresh` (the status values may need this object)."""

    def __init__(
        self, status: StatusReporter, faults: FaultLog, window: float, level: bytes, message: str
    ) -> None:
        self._status, self._faults, self._window = status, faults, window
        self.level, self.message = level, message

    def set(self, level: bytes, message: str) -> None:
        """The node's own state, published at once if that changes the status."""
        self.level, self.message = level, message
        self.refresh()

    def reject(self, topic: str, what: str, text: str) -> None:
        """Warn that a message on ``topic`` was dropped (``text`` says why), and refresh the status."""
        self._faults.warn(f"{REJECTED}{topic}|{what}", f"{text}: message dropped")
        self.refresh()

    def last_rejection(self) -> str | None:
        """The warning of the newest refusal within the window, None if there is none."""
        recent = self._faults.active(self._window, REJECTED)
        return self._faults.last_text(recent[0]) if recent else None

    def refresh(self) -> None:
        """Publish the state, at least WARN naming the topics refused within the window."""
        level, message = self.level, self.message
        recent = self._faults.active(self._window, REJECTED)
        if recent:
            topics = sorted({key[len(REJECTED) :].split("|")[0] for key in recent})
            level = worse_level(level, DiagnosticStatus.WARN)
            message = f"{message}; rejected input on {', '.join(topics)} in the last {self._window:g} s"
        self._status.update(level, message)
