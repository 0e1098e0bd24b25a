"""A pilot double with a joystick: scripted ``fps/twist`` segments at program times, in any frame.

Waits for ``fps/program_start`` (latched), then publishes ``geometry_msgs/TwistStamped`` at
``--rate`` during each segment, as ``teleop_twist_joy`` does while its deadman is held, and
nothing between segments (the deadman released). A segment is
``START:DURATION:FRAME:VX,VY,VZ[:WX,WY,WZ]`` (program time [s], [s], frame id, [m/s], [rad/s]);
``FRAME`` may also be one of the bad inputs ``nan``, ``inf`` (a NaN or Inf in linear x),
``badframe`` (frame id ``base_link``), ``old`` or ``future`` (stamped 5 s behind or ahead).
Prints ``segment <index> <first ROS time [ns]> <last ROS time [ns]> <count>`` after each
segment, for the test to read from its log. ``--call TIME:SERVICE`` calls a ``std_srvs/Trigger``
service (``cmt/hold``, ``fps/teleop_engage``, ``cmt/resume``) at a program time [s] and prints
``call <service> <ROS time of the answer [ns]> <success> <message>``. Run it alone::

    python test/doubles/twist_pilot.py --segment 0:3:world:0.02,0,0 --call 4:cmt/hold
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import rclpy
from geometry_msgs.msg import TwistStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header
from std_srvs.srv import Trigger

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from doubles.common import spin

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
BAD = {"nan", "inf", "badframe", "old", "future"}


@dataclass
class Segment:
    start: float
    duration: float
    frame: str
    linear: tuple[float, float, float]
    angular: tuple[float, float, float]
    first_ns: int = 0
    last_ns: int = 0
    count: int = 0


def parse_call(text: str) -> tuple[float, str]:
    at, _, service = text.partition(":")
    if not service:
        raise argparse.ArgumentTypeError(f"call {text!r}: TIME:SERVICE")
    return float(at), service


def parse_segment(text: str) -> Segment:
    parts = text.split(":")
    if len(parts) not in (4, 5):
        raise argparse.ArgumentTypeError(f"segment {text!r}: START:DURATION:FRAME:VX,VY,VZ[:WX,WY,WZ]")
    linear = tuple(float(v) for v in parts[3].split(","))
    angular = tuple(float(v) for v in parts[4].split(",")) if len(parts) == 5 else (0.0, 0.0, 0.0)
    if len(linear) != 3 or len(angular) != 3:
        raise argparse.ArgumentTypeError(f"segment {text!r}: three values per vector")
    return Segment(float(parts[0]), float(parts[1]), parts[2], linear, angular)


class TwistPilot(Node):
    def __init__(self, segments: list[Segment], rate: float, calls: list[tuple[float, str]]) -> None:
        super().__init__("twist_pilot")
        self.segments = sorted(segments, key=lambda s: s.start)
        self.calls = sorted(calls)
        self.clients_ = {name: self.create_client(Trigger, name) for _, name in self.calls}
        self.pending: object | None = None
        self.start_ns: int | None = None
        self.index = 0
        self.publisher = self.create_publisher(TwistStamped, "fps/twist", 10)  # teleop_twist_joy's QoS
        self.create_subscription(Header, "fps/program_start", self._on_start, LATCHED)
        self.create_timer(1.0 / rate, self._tick)

    def _on_start(self, msg: Header) -> None:
        self.start_ns = msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec

    def _tick(self) -> None:
        if self.start_ns is None:
            return
        now = self.get_clock().now().nanoseconds
        t = (now - self.start_ns) / 1e9
        self._call(t)
        if self.index >= len(self.segments):
            return
        segment = self.segments[self.index]
        if t < segment.start:
            return
        if t >= segment.start + segment.duration:
            print(f"segment {self.index} {segment.first_ns} {segment.last_ns} {segment.count}", flush=True)
            self.index += 1
            return
        self.publisher.publish(self._message(segment, now))
        segment.first_ns = segment.first_ns or now
        segment.last_ns = now
        segment.count += 1

    def _call(self, t: float) -> None:
        """The next service call once its time has come (one at a time, in order)."""
        if self.pending is not None or not self.calls or t < self.calls[0][0]:
            return
        name = self.calls[0][1]
        client = self.clients_[name]
        if not client.service_is_ready():
            return
        self.calls.pop(0)
        future = client.call_async(Trigger.Request())
        self.pending = future

        def done(_: object) -> None:
            result = future.result()
            answered = self.get_clock().now().nanoseconds
            print(f"call {name} {answered} {result.success} {result.message}", flush=True)
            self.pending = None

        future.add_done_callback(done)

    def _message(self, segment: Segment, now: int) -> TwistStamped:
        msg = TwistStamped()
        frame, stamp = segment.frame, now
        linear = list(segment.linear)
        if frame == "nan":
            linear[0] = math.nan
        elif frame == "inf":
            linear[0] = math.inf
        elif frame in ("old", "future"):
            stamp += (-5 if frame == "old" else 5) * 1_000_000_000
        msg.header.frame_id = "base_link" if frame == "badframe" else ("world" if frame in BAD else frame)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = linear
        msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z = segment.angular
        return msg


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segment", type=parse_segment, action="append", default=[])
    parser.add_argument("--call", type=parse_call, action="append", default=[], help="TIME:SERVICE (Trigger)")
    parser.add_argument("--rate", type=float, default=50.0, help="[Hz] twists per second in a segment")
    options, rest = parser.parse_known_args(argv)
    rclpy.init(args=[sys.argv[0], *rest])
    spin(TwistPilot(options.segment, options.rate, options.call))


if __name__ == "__main__":
    main()
