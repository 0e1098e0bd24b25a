"""Measuring nodes of the benchmarks; each runs as its own process (started by the bench scripts).

``publish``  a bare rclpy publisher: one topic, one of the pipeline's message
             types, the project's QoS for that topic (``qos_for``); ``header.stamp`` is
             ``time.time_ns()`` taken right before each ``publish``. This is the
             baseline hop the graph's latency is compared with.
``listen``   subscribes to topics (the project's QoS) and keeps, for every
             message, its header stamp and its wall-clock arrival time [ns],
             read first thing in the callback; writes them to an ``.npz`` file
             at exit. With ``--plant-status`` it also keeps the joint-command
             counter of ``arm_plant``'s status (how many commands the plant got).
``flood``    publishes the pipeline's message types round robin at a total
             rate [messages/s], for the recorder benchmark.

Topics are relative to ``--namespace`` (the bench runs each graph under its
own). All three spin a ``SingleThreadedExecutor`` (the same instrument whatever the
graph under test uses) and end cleanly on SIGINT. DDS settings come from the
environment (:func:`common.ros_env`).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import Imu, JointState

from uvm_correction.ros.qos import qos_for

TYPES: dict[str, type] = {"PoseStamped": PoseStamped, "Imu": Imu, "JointState": JointState}
FLOOD_TOPICS = (("nav/pose", "PoseStamped"), ("gyro/imu", "Imu"), ("ipk/joint_command", "JointState"))
"""Topics of the recorder benchmark, one of each pipeline message type, in publishing order."""


def sample_message(type_name: str) -> Any:
    """A filled message of the type, as the pipeline sends it (frame, values, covariances, names)."""
    if type_name == "PoseStamped":
        msg = PoseStamped()
        msg.header.frame_id = "world"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 0.12, 0.34, 1.0
        msg.pose.orientation.w = 1.0
        return msg
    if type_name == "Imu":
        msg = Imu()
        msg.header.frame_id = "body"
        msg.orientation.x, msg.orientation.w = 0.01, 0.99995
        msg.angular_velocity.x, msg.angular_velocity.z = 0.02, -0.01
        msg.linear_acceleration.z = 9.81
        for cov in (
            msg.orientation_covariance,
            msg.angular_velocity_covariance,
            msg.linear_acceleration_covariance,
        ):
            cov[0] = cov[4] = cov[8] = 1e-12
        return msg
    msg = JointState()
    msg.name = ["joint_1", "joint_2", "joint_3"]
    msg.position = [0.2, 0.4, -0.9]
    return msg


def is_command_counter(key: str) -> bool:
    """The plant's status value counting joint commands received (named either way by its versions)."""
    return key == "commands" or key.endswith("ipk/joint_command received")


def stamp(msg: Any, ns: int) -> None:
    """Set ``msg.header.stamp`` to ``ns`` [ns since the epoch]."""
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)


def stamp_ns(msg: Any) -> int:
    """``msg.header.stamp`` in ns."""
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


class Spinner:
    """rclpy context + node + executor, spun until SIGINT/SIGTERM or :meth:`stop`."""

    def __init__(self, name: str, namespace: str) -> None:
        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        self.stopped = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: self.stopped.set())
        self.node = Node(name, namespace=namespace)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def spin_until(self, done: Callable[[], bool], timeout: float = float("inf")) -> bool:
        """Spin until ``done()``, a stop request or ``timeout`` [s]; return ``done()``."""
        deadline = time.monotonic() + timeout
        while not done() and not self.stopped.is_set() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)
        return done()

    def stop(self) -> None:
        self.stopped.set()

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown()


def wait_matched(spinner: Spinner, publishers: list[Any], timeout: float) -> bool:
    """Spin until every publisher has a subscription, then a little longer so both ends have matched."""
    ok = spinner.spin_until(lambda: all(p.get_subscription_count() > 0 for p in publishers), timeout)
    settle = time.monotonic() + 0.5
    spinner.spin_until(lambda: time.monotonic() > settle)
    return ok


def publish_main(args: argparse.Namespace) -> int:
    """Bare publisher: ``rate`` Hz for ``duration`` s once a subscriber matched; prints the count sent."""
    spinner = Spinner("bench_hop_publisher", args.namespace)
    publisher = spinner.node.create_publisher(TYPES[args.type], args.topic, qos_for(args.topic))
    msg = sample_message(args.type)
    if not wait_matched(spinner, [publisher], 20.0):
        print(json.dumps({"error": "no subscriber matched"}), flush=True)
        spinner.close()
        return 1
    sent = 0

    def tick() -> None:
        nonlocal sent
        stamp(msg, time.time_ns())
        publisher.publish(msg)
        sent += 1

    started = time.monotonic()
    spinner.node.create_timer(1.0 / args.rate, tick)
    spinner.spin_until(lambda: time.monotonic() - started >= args.duration)
    spinner.close()
    print(json.dumps({"sent": sent, "duration": args.duration}), flush=True)
    return 0


def flood_main(args: argparse.Namespace) -> int:
    """Publish FLOOD_TOPICS round robin at ``rate`` messages/s in total for ``duration`` s."""
    spinner = Spinner("bench_flood", args.namespace)
    pubs = [spinner.node.create_publisher(TYPES[t], topic, qos_for(topic)) for topic, t in FLOOD_TOPICS]
    msgs = [sample_message(t) for _, t in FLOOD_TOPICS]
    if not wait_matched(spinner, pubs, 30.0):
        print(json.dumps({"error": "recorder did not subscribe"}), flush=True)
        spinner.close()
        return 1
    settle = time.monotonic() + 1.0  # the recorder subscribes topic by topic
    spinner.spin_until(lambda: time.monotonic() > settle)
    sent = [0] * len(pubs)
    total = 0
    started = time.monotonic()

    def tick() -> None:
        nonlocal total
        due = min(int((time.monotonic() - started) * args.rate), round(args.duration * args.rate))
        while total < due:
            i = total % len(pubs)
            stamp(msgs[i], time.time_ns())
            pubs[i].publish(msgs[i])
            sent[i] += 1
            total += 1

    spinner.node.create_timer(1e-3, tick)  # catches up on late ticks: the mean rate is exact
    spinner.spin_until(lambda: total >= round(args.duration * args.rate), args.duration * 3 + 5.0)
    elapsed = time.monotonic() - started
    spinner.close()
    counts = {topic: n for (topic, _), n in zip(FLOOD_TOPICS, sent, strict=True)}
    print(json.dumps({"sent": counts, "elapsed": elapsed}), flush=True)
    return 0


def listen_main(args: argparse.Namespace) -> int:
    """Record (stamp, arrival) of every message of the topics until SIGINT; write them to ``--out``."""
    spinner = Spinner("bench_probe", args.namespace)
    records: dict[str, tuple[list[int], list[int]]] = {}
    for spec in args.topics:
        topic, _, type_name = spec.partition(":")
        stamps: list[int] = []
        arrivals: list[int] = []
        records[topic] = (stamps, arrivals)

        def callback(
            msg: Any, topic: str = topic, stamps: list[int] = stamps, arrivals: list[int] = arrivals
        ) -> None:
            arrivals.append(time.time_ns())
            stamps.append(stamp_ns(msg))
            if len(stamps) == 1:
                print(f"first {topic}", flush=True)

        spinner.node.create_subscription(TYPES[type_name], topic, callback, qos_for(topic))
    plant: tuple[list[int], list[int]] = ([], [])
    if args.plant_status:

        def on_status(msg: DiagnosticArray) -> None:
            for status in msg.status:
                if status.name.endswith("arm_plant"):
                    counters = [kv.value for kv in status.values if is_command_counter(kv.key)]
                    if counters:
                        plant[0].append(stamp_ns(msg))
                        plant[1].append(int(counters[0]))

        spinner.node.create_subscription(DiagnosticArray, "status", on_status, qos_for("status"))
    print("ready", flush=True)
    spinner.spin_until(lambda: False)
    spinner.close()
    arrays: dict[str, np.ndarray] = {}
    for topic, (stamps, arrivals) in records.items():
        key = topic.replace("/", "__")
        arrays[f"{key}.stamp"] = np.asarray(stamps, dtype=np.int64)
        arrays[f"{key}.arrival"] = np.asarray(arrivals, dtype=np.int64)
    arrays["plant_status.stamp"] = np.asarray(plant[0], dtype=np.int64)
    arrays["plant_status.commands"] = np.asarray(plant[1], dtype=np.int64)
    np.savez(args.out, **arrays)  # type: ignore[arg-type]  # array names, never savez's allow_pickle
    return 0


def load_listen(path: Path, topic: str) -> tuple[np.ndarray, np.ndarray]:
    """(stamps, arrivals) [ns] of ``topic`` from a ``listen`` output file."""
    key = topic.replace("/", "__")
    with np.load(path) as data:
        return data[f"{key}.stamp"], data[f"{key}.arrival"]


def load_plant_status(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(status stamps [ns], plant's ``commands`` counter) from a ``listen --plant-status`` file."""
    with np.load(path) as data:
        return data["plant_status.stamp"], data["plant_status.commands"]


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="probe", description=__doc__.splitlines()[0])
    parser.add_argument("--namespace", default="/", help="of the node, so of its relative topics")
    sub = parser.add_subparsers(dest="role", required=True)
    pub = sub.add_parser("publish")
    pub.add_argument("--topic", required=True)
    pub.add_argument("--type", choices=TYPES, required=True)
    pub.add_argument("--rate", type=float, required=True, help="[Hz]")
    pub.add_argument("--duration", type=float, required=True, help="[s]")
    flood = sub.add_parser("flood")
    flood.add_argument("--rate", type=float, required=True, help="[messages/s] all topics together")
    flood.add_argument("--duration", type=float, required=True, help="[s]")
    listen = sub.add_parser("listen")
    listen.add_argument("topics", nargs="+", help="topic:Type, Type one of " + ", ".join(TYPES))
    listen.add_argument("--out", type=Path, required=True, help=".npz file written at exit")
    listen.add_argument("--plant-status", action="store_true")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    roles = {"publish": publish_main, "flood": flood_main, "listen": listen_main}
    return roles[args.role](args)


if __name__ == "__main__":
    sys.exit(main())
