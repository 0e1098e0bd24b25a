"""Baseline: one-way latency of a bare rclpy publisher -> subscriber hop between two processes.

This is what one hop of the graph costs at least on this machine: two Python
processes, rclpy with Fast DDS, the pipeline's message types on their own
topics and QoS (:mod:`uvm_correction.ros.qos`), nothing computed. The
publisher stamps each message with ``time.time_ns()`` right before
``publish``; the subscriber (``probe.py listen``) takes ``time.time_ns()``
first thing in its callback. Latency = arrival - stamp, both on this
machine's wall clock. Run from the repository root::

    .venv/bin/python bench/bench_hop.py [--rate 500] [--duration 3]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

from common import (
    PYTHON,
    Stats,
    domain_id,
    log_root,
    namespace,
    ros_env,
    start,
    start_probe,
    stats,
    stop,
    write_json,
)
from probe import load_listen

HOPS = (
    ("fps/target", "PoseStamped"),
    ("gyro/imu", "Imu"),
    ("cmt/target", "PoseStamped"),
    ("ipk/joint_command", "JointState"),
)
"""Topic (and so QoS: sensor, sensor, command, command) and message type of each baseline hop."""
PATH_HOPS = ("fps/target", "cmt/target", "ipk/joint_command")
"""The hops of the graph's path from an fps target to the IPK's joint command."""


@dataclass(frozen=True)
class HopResult:
    """One baseline hop: latency statistics, messages sent and received."""

    topic: str
    type: str
    latency: Stats
    sent: int
    received: int


def measure_hop(topic: str, type_name: str, rate: float, duration: float, log_dir: Path) -> HopResult:
    """One publisher and one subscriber process on ``topic`` at ``rate`` Hz for ``duration`` s."""
    env = ros_env(domain_id())
    ns = namespace()
    name = topic.replace("/", "_")
    out = log_dir / f"hop_{name}.npz"
    listener = start(
        f"hop_listen_{name}",
        [PYTHON, "bench/probe.py", "--namespace", ns, "listen", f"{topic}:{type_name}", "--out", str(out)],
        env,
        log_dir,
    )
    publish = ["publish", "--topic", topic, "--type", type_name]
    publisher = start_probe(f"hop_publish_{name}", ns, publish, rate, duration, env, log_dir)
    try:
        output, _ = publisher.process.communicate(timeout=duration + 60.0)
        time.sleep(0.3)  # the last messages in flight
    finally:
        codes = stop([publisher, listener])
    if any(codes.values()):
        raise RuntimeError(f"baseline hop {topic}: exit codes {codes}; logs in {log_dir}")
    report = json.loads(output.decode().strip().splitlines()[-1])
    stamps, arrivals = load_listen(out, topic)
    return HopResult(topic, type_name, stats((arrivals - stamps) / 1e9), int(report["sent"]), len(stamps))


def measure_hops(rate: float, duration: float, log_dir: Path) -> dict[str, HopResult]:
    """Every hop of :data:`HOPS`, one after the other."""
    return {topic: measure_hop(topic, type_name, rate, duration, log_dir) for topic, type_name in HOPS}


def path_median(hops: dict[str, HopResult]) -> float:
    """Mean of the baseline medians [s] over the hops of :data:`PATH_HOPS`: "the bare hop median"."""
    return sum(hops[t].latency.median for t in PATH_HOPS) / len(PATH_HOPS)


def print_hops(hops: dict[str, HopResult]) -> None:
    for hop in hops.values():
        print(
            f"bare hop {hop.topic:18s} {hop.type:12s} median / p99 / max {hop.latency.ms()}  "
            f"({hop.received}/{hop.sent} received)"
        )
    print(f"bare hop median along the graph's path {', '.join(PATH_HOPS)}: {path_median(hops) * 1e3:.3f} ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=500.0, help="[Hz]")
    parser.add_argument("--duration", type=float, default=3.0, help="[s] per hop")
    parser.add_argument("--json", type=Path, default=None, help="write the results here")
    args = parser.parse_args()
    with log_root("bench_hop_") as tmp:
        hops = measure_hops(args.rate, args.duration, tmp)
    print_hops(hops)
    write_json(args.json, {"rate": args.rate, "hops": hops, "path_median": path_median(hops)})


if __name__ == "__main__":
    main()
