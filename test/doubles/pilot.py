"""A pilot double: after the program starts, ``cmt/hold`` at one time and ``cmt/release`` at another.

Waits for ``fps/program_start`` (latched), then calls the services at the given program times
[s] and prints one line per answer, ``<service> <ROS time of the answer [ns]> <success>
<message>``, which a test reads from its log. Run it alone::

    python test/doubles/pilot.py --hold-at 1.5 --release-at 4.0
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import rclpy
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
SERVICE_WAIT = 30.0
"""[s] longest wait for a service to be offered."""


class Pilot(Node):
    def __init__(self, hold_at: float, release_at: float) -> None:
        super().__init__("pilot")
        self.start_ns: int | None = None
        self.plan = [(hold_at, "cmt/hold"), (release_at, "cmt/release")]
        self.clients_ = {name: self.create_client(Trigger, name) for _, name in self.plan}
        self.create_subscription(Header, "fps/program_start", self._on_start, LATCHED)
        self.create_timer(0.01, self._tick)
        self.pending: object | None = None

    def _on_start(self, msg: Header) -> None:
        self.start_ns = msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec

    def _tick(self) -> None:
        if self.start_ns is None or self.pending is not None or not self.plan:
            return
        at, name = self.plan[0]
        now = self.get_clock().now().nanoseconds
        if now < self.start_ns + at * 1e9:
            return
        client = self.clients_[name]
        if not client.service_is_ready():
            return
        self.plan.pop(0)
        future = client.call_async(Trigger.Request())
        self.pending = future

        def done(f: object, name: str = name) -> None:
            result = future.result()
            answered = self.get_clock().now().nanoseconds
            print(f"{name} {answered} {result.success} {result.message}", flush=True)
            self.pending = None

        future.add_done_callback(done)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hold-at", type=float, required=True, help="[s] program time of cmt/hold")
    parser.add_argument("--release-at", type=float, required=True, help="[s] program time of cmt/release")
    options, rest = parser.parse_known_args(argv)
    rclpy.init(args=[sys.argv[0], *rest])
    spin(Pilot(options.hold_at, options.release_at))


if __name__ == "__main__":
    main()
