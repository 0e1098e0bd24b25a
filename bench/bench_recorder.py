"""Recorder throughput without loss, and the bag size per minute of a 1 kHz run.

1. Throughput: a separate process (``probe.py flood``) publishes the
   pipeline's message types (PoseStamped on nav/pose, Imu on gyro/imu,
   JointState on ipk/joint_command, each with its pipeline QoS) round robin
   at a rising total rate; the installed ``recorder`` records them. The bag
   is read back with rosbags and its message count compared with the count
   published. The figure is the highest rate with nothing lost (a step that
   loses messages is repeated once, both runs shown), for the
   shipped single-threaded executor and for ``UVM_EXECUTOR=events`` (the
   recorder's own work per message is small; rclpy's executor is most of it).
   Target: >= 20,000 messages/s.
2. Bag size: the graph (separate processes) at 1 kHz input with the recorder
   on its default topics, for a short window; size per minute of recording,
   as recorded (the rates the graph achieved) and scaled to the nominal rates
   with the recorded bytes per message of each topic.

Run from the repository root (after ``bash scripts/build_ws.sh``)::

    .venv/bin/python bench/bench_recorder.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from common import (
    cpu_seconds,
    domain_id,
    executable,
    log_root,
    namespace,
    ros_env,
    start,
    start_probe,
    stop,
    without_namespace,
    write_json,
)
from graph import GraphConfig, try_run_graph
from probe import FLOOD_TOPICS
from rosbags.highlevel import AnyReader

TARGET = 20_000.0
"""[messages/s]"""
RATES = (2_000.0, 5_000.0, 10_000.0, 20_000.0, 30_000.0, 40_000.0)
QUICK_RATES = (5_000.0, 20_000.0)
REACHED = 0.99
"""A step counts at its requested rate when the publisher reached this share of it."""
BAG_RATE = 1000.0
"""[Hz] input rate of the graph run whose bag size is measured."""
NOMINAL_RATES = {
    "/nav/pose": BAG_RATE,
    "/gyro/imu": BAG_RATE,
    "/fps/target": BAG_RATE,
    "/cmt/target": BAG_RATE,
    "/ipk/joint_command": BAG_RATE,
    "/truth/vehicle_pose": 100.0,
    "/truth/imu": 100.0,
    "/joint_states": 100.0,
    "/arm/effector_pose": 100.0,
    "/arm/deviation": 100.0,
}
"""[messages/s] per topic at 1 kHz input (truth and plant outputs at the shipped 100 Hz; status left out)."""


@dataclass(frozen=True)
class FloodResult:
    """One throughput step."""

    executor: str
    rate: float
    sent: int
    in_bag: int
    achieved: float
    """[messages/s] the publisher reached."""
    recorder_cpu: float
    """[cores] over the flood."""
    recorder_exit: int

    @property
    def lost(self) -> int:
        return self.sent - self.in_bag


def bag_counts(path: Path) -> tuple[Counter[str], Counter[str], float]:
    """Messages and raw bytes per topic (namespace left out) in the bag, and its span [s].

    Every message is read back, not only the counts in the bag's metadata.
    """
    counts: Counter[str] = Counter()
    sizes: Counter[str] = Counter()
    with AnyReader([path]) as reader:
        for connection, _, raw in reader.messages():
            topic = without_namespace(connection.topic)
            counts[topic] += 1
            sizes[topic] += len(raw)
        span = reader.duration / 1e9
    return counts, sizes, span


def flood(executor: str, rate: float, duration: float, log_dir: Path) -> FloodResult:
    """One step: recorder + flooding publisher at ``rate`` for ``duration`` s; counts compared."""
    env = ros_env(domain_id(), UVM_EXECUTOR=executor)
    ns = namespace()
    bag = log_dir / f"bag_{executor}_{rate:.0f}"
    topics = "[" + ", ".join(t for t, _ in FLOOD_TOPICS) + "]"
    recorder = start(
        f"recorder_{executor}_{rate:.0f}",
        [str(executable("recorder")), "--ros-args", "-p", f"output:={bag}", "-p", f"topics:={topics}"]
        + ["-r", f"__ns:={ns}"],
        env,
        log_dir,
    )
    publisher = start_probe(f"flood_{executor}_{rate:.0f}", ns, ["flood"], rate, duration, env, log_dir)
    try:
        cpu0, t0 = cpu_seconds(recorder.pid), time.monotonic()
        output, _ = publisher.process.communicate(timeout=duration * 4 + 60.0)
        cpu1, t1 = cpu_seconds(recorder.pid), time.monotonic()
        time.sleep(1.0)  # let the recorder drain its queues
    finally:
        codes = stop([publisher, recorder])
    report = json.loads(output.decode().strip().splitlines()[-1])
    if "sent" not in report:
        raise RuntimeError(f"flood at {rate:g}/s: {report}; logs in {log_dir}")
    sent = sum(report["sent"].values())
    counts, _, _ = bag_counts(bag)
    return FloodResult(
        executor=executor,
        rate=rate,
        sent=sent,
        in_bag=sum(counts.values()),
        achieved=sent / float(report["elapsed"]),
        recorder_cpu=(cpu1 - cpu0) / (t1 - t0),
        recorder_exit=codes[recorder.name],
    )


def bag_size(duration: float, log_dir: Path) -> dict[str, float]:
    """Bag bytes per minute of the graph at 1 kHz: as recorded, and scaled to :data:`NOMINAL_RATES`."""
    bag = log_dir / "bag_graph"
    result = try_run_graph(GraphConfig(BAG_RATE, duration, record=bag), log_dir / "graph")
    if not (bag / "metadata.yaml").exists():
        raise SystemExit(f"the 1 kHz graph run left no complete bag at {bag}; exit codes {result.exit_codes}")
    counts, sizes, span = bag_counts(bag)
    total = result.bag_bytes
    overhead = (total - sum(sizes.values())) / max(1, sum(counts.values()))
    nominal = sum(rate * (sizes[t] / counts[t] + overhead) for t, rate in NOMINAL_RATES.items() if counts[t])
    return {
        "bytes": total,
        "span": span,
        "per_minute_recorded": total / span * 60.0,
        "per_minute_nominal": nominal * 60.0,
        "overhead_per_message": overhead,
        "messages_per_second": sum(counts.values()) / span,
        "fps_target_per_second": counts["/fps/target"] / span,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short runs (about half a minute)")
    parser.add_argument("--duration", type=float, default=None, help="[s] per throughput step (4, quick 2)")
    parser.add_argument("--executors", nargs="+", default=None, help="single and/or events (quick: single)")
    parser.add_argument("--json", type=Path, default=None, help="write the results here")
    args = parser.parse_args()
    duration = args.duration or (2.0 if args.quick else 4.0)
    executors = args.executors or (["single"] if args.quick else ["single", "events"])
    steps: list[FloodResult] = []
    lossless: dict[str, float] = {}
    with log_root("bench_recorder_") as tmp:
        for executor in executors:
            lossless[executor] = ladder(executor, QUICK_RATES if args.quick else RATES, duration, tmp, steps)
            best = lossless[executor]
            print(f"{executor}: highest rate without loss {best:.0f} msg/s (target >= {TARGET:.0f})")
        size = bag_size(4.0 if args.quick else 10.0, tmp)
    print(
        f"bag of the graph at {BAG_RATE:g} Hz input: "
        f"{size['per_minute_recorded'] / 1e6:.1f} MB/min as recorded "
        f"({size['messages_per_second']:.0f} msg/s, fps/target {size['fps_target_per_second']:.0f}/s); "
        f"{size['per_minute_nominal'] / 1e6:.1f} MB/min at the nominal rates"
    )
    write_json(args.json, {"steps": steps, "lossless": lossless, "bag": size})


def ladder(
    executor: str, rates: tuple[float, ...], duration: float, log_dir: Path, steps: list[FloodResult]
) -> float:
    """Rising rates until one loses messages twice; the highest rate with a run without loss (0 if none).

    A step that loses messages is run once more (both runs are kept in ``steps`` and in the table):
    a few best-effort samples lost while another process holds the CPU are not the recorder's limit.
    """
    best = 0.0
    for rate in rates:
        for attempt in (1, 2):
            try:
                step = flood(executor, rate, duration, log_dir)
            except RuntimeError as exc:  # no recorder subscribed, or the flood failed: the ladder ends here
                print(f"recorder ({executor}) at {rate:8.0f} msg/s: {exc}", flush=True)
                return best
            steps.append(step)
            print(
                f"recorder ({executor}) at {step.rate:8.0f} msg/s (publisher reached {step.achieved:8.0f}): "
                f"{step.in_bag}/{step.sent} in the bag, lost {step.lost}, "
                f"recorder CPU {step.recorder_cpu:.0%}, exit {step.recorder_exit}"
                + (" (repeat)" if attempt == 2 else ""),
                flush=True,
            )
            if step.lost == 0 and step.recorder_exit == 0:
                break
        else:
            break
        best = max(best, step.rate if step.achieved >= REACHED * step.rate else step.achieved)
    return best


if __name__ == "__main__":
    main()
