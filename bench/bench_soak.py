"""Soak: the whole node graph at 1 kHz input rates for minutes, every topic recorded.

Prints three figures:

* memory: the VmRSS of every process (``/proc/<pid>/status``), sampled every
  ``--sample-period`` s. For each node it gives start, after warm-up, end and
  max, and the growth from the end of the warm-up to the end, checked against
  the bound (``--bound-mb``, 20 MB);
* losses: messages published against messages in the bag, per topic.
  ``nav_gyro_sim`` and ``fps`` log their totals at shutdown, so these are
  exact. Two figures are given. "lost" is the whole run, including what was
  published before the recorder had subscribed. "steady" is the window between
  two of the publisher's recorded status messages, so it leaves out start-up
  and stop; its boundaries blur by a few messages, because topics reach the
  recorder in slightly different orders. ``cmt`` and ``ipk`` report counts only
  in their status, so their figures come from the last recorded status and are
  approximate;
* latency: for each minute, the median and p99 of ``ipk/joint_command``'s
  log time (when the recorder received it) minus its header stamp (when ``fps``
  formed the point). That is the whole fps -> cmt -> ipk -> recorder path.

The nodes run as ``python -m uvm_correction.nodes.<node>`` from the venv, that is
the working tree through the editable install, so no colcon build is needed. The
params file is generated from ``config/paper_graph.yaml``: nav, gyro, truth and
fps at ``--rate`` Hz. The fps speed is scaled so that the path's first half-wave
(0.54 m of y) spans the soak, which keeps the target reachable throughout. Every
child runs with DDS confined to this machine, in a domain of its own. This is
not a CI test: it takes ``--duration`` s plus about 30 s, and keeps both cores busy.

    .venv/bin/python bench/bench_soak.py                  # 300 s
    .venv/bin/python bench/bench_soak.py --duration 180
    .venv/bin/python bench/bench_soak.py --layout composed4   # nav, fps, cmt, ipk in one process
"""

from __future__ import annotations

import argparse
import json
import os
import re
import struct
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from common import cpu_seconds
from graph import LAYOUTS  # the latency benchmarks' layouts: one process per node, or composed groups

from uvm_correction.ros.local_dds import default_domain, local_dds_env
from uvm_correction.tools import graph_run

REPO = Path(__file__).resolve().parents[1]
PIPELINE = ("nav_gyro_sim", "fps", "cmt", "ipk", "arm_plant")
SETTLE_TIME = 8.0
"""[s] from launch to the program's start: six Python processes import and discover on two cores."""
PATH_SPAN = 0.54
"""[m] of y: the paper path's first half-wave, traversed once over the soak."""
LATENCY_TOPIC = "/ipk/joint_command"
"""Its header stamp is the fps target's, so its latency spans the whole fps -> cmt -> ipk path."""
COUNTED: dict[str, dict[str, str]] = {
    "nav_gyro_sim": {
        "/nav/pose": "nav/pose published",
        "/gyro/imu": "gyro/imu published",
        "/truth/vehicle_pose": "truth/vehicle_pose published",
        "/truth/imu": "truth/imu published",
    },
    "fps": {"/fps/target": "fps/target published"},
    "cmt": {"/cmt/target": "published"},
    "ipk": {"/ipk/joint_command": "published"},
    "arm_plant": {
        "/joint_states": "published",
        "/arm/effector_pose": "effector poses",
        "/arm/deviation": "deviations",
    },
}
"""Per node: the status value that counts each topic it publishes."""
EXACT = ("nav_gyro_sim", "fps")
"""Nodes that log their totals at shutdown and stamp their messages with their own clock when publishing.

The others' totals come from their last recorded status (up to a status period
old) and their messages carry an upstream stamp, so their figures are approximate.
"""
RATE_TOPICS = ("/nav/pose", "/fps/target", "/cmt/target", "/ipk/joint_command", "/joint_states")
NS = 1_000_000_000
LOAD: dict[str, float] = {}
"""1-minute load average of the machine before the launch, at the program's start, mid-soak and at its end."""


def child_env() -> dict[str, str]:
    """Localhost-only DDS, no static peers, a domain id of this run (101..200 unless one is set)."""
    return local_dds_env(fallback_domain=default_domain(101), PYTHONUNBUFFERED="1")


def write_params(path: Path, rate: float, duration: float) -> None:
    """``config/paper_graph.yaml`` with the inputs at ``rate`` and the path stretched over ``duration``."""
    params = yaml.safe_load((REPO / "config" / "paper_graph.yaml").read_text())
    nav = params["nav_gyro_sim"]["ros__parameters"]
    nav.update(nav_rate=rate, gyro_rate=rate, truth_rate=rate)
    fps = params["fps"]["ros__parameters"]
    fps.update(rate=rate, speed=min(float(fps["speed"]), PATH_SPAN / duration))
    path.write_text(yaml.safe_dump(params, sort_keys=False))


@dataclass
class NodeProcess(graph_run.NodeProcess):
    """A soaked process with its memory and CPU figures."""

    rss_kb: list[tuple[float, int]] = field(default_factory=list)
    """(time since the program's start [s], VmRSS [kB]) samples."""
    cpu_start: float = 0.0
    """CPU time [s] at the program's start."""
    cpu_share: float = float("nan")
    """CPU time over the soak / its duration (1.0 = one core)."""

    def sample_rss(self, t: float) -> None:
        rss = read_rss_kb(self.process.pid)
        if rss is not None:
            self.rss_kb.append((t, rss))


def read_rss_kb(pid: int) -> int | None:
    """VmRSS [kB] of ``pid`` (None once it is gone)."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    match = re.search(r"^VmRSS:\s+(\d+) kB", text, re.MULTILINE)
    return int(match.group(1)) if match else None


def start_node(
    name: str, params: Path, overrides: dict[str, str], log_dir: Path, group: tuple[str, ...] = ()
) -> NodeProcess:
    """One node's process, or with ``group`` a ``composed`` process of those nodes named ``name``."""
    if group:
        command = [sys.executable, "-m", "uvm_correction.nodes.composed", *group]
    else:
        command = [sys.executable, "-m", f"uvm_correction.nodes.{name}"]
    command += ["--ros-args", "--params-file", str(params)]
    for key, value in overrides.items():
        command += ["-p", f"{key}:={value}"]
    started = graph_run.start_process(name, command, log_dir, env=child_env(), cwd=REPO)
    return NodeProcess(started.name, started.process, started.log_path)


# --------------------------------------------------------------------------------------------
# Reading the results.
# --------------------------------------------------------------------------------------------


def published_totals(log: Path) -> dict[str, int]:
    """``published at shutdown: /topic N, ...`` of a node's log."""
    found: dict[str, int] = {}
    for match in re.finditer(r"published at shutdown: (.*)$", log.read_text(errors="replace"), re.MULTILINE):
        for topic, count in re.findall(r"(/\S+) (\d+)", match.group(1)):
            found[topic] = int(count)
    return found


def recorder_counts(log: Path) -> dict[str, tuple[int, int]]:
    """``/topic: received R, written W`` lines of the recorder's log."""
    text = log.read_text(errors="replace")
    return {t: (int(r), int(w)) for t, r, w in re.findall(r"(/\S+): received (\d+), written (\d+)", text)}


def _stamp_ns(raw: bytes) -> int:
    """Header stamp of a CDR message that starts with a std_msgs/Header (sec int32, nanosec uint32)."""
    endian = "<" if raw[1] == 1 else ">"
    sec, nanosec = struct.unpack_from(endian + "iI", raw, 4)
    return int(sec) * NS + int(nanosec)


@dataclass
class BagFacts:
    counts: dict[str, int]
    log_times: dict[str, np.ndarray]
    """Per topic: log times [ns] (when the recorder received each message)."""
    stamps: dict[str, np.ndarray]
    """Per topic: header stamps [ns] (when the publisher made each message)."""
    status: dict[str, list[tuple[int, dict[str, str]]]]
    """Per node: (header stamp [ns], status values) of every recorded status."""


def read_bag_facts(bag: Path) -> BagFacts:
    """Counts, log times, header stamps and status values, decoding only the status messages."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    times: dict[str, list[int]] = {}
    stamps: dict[str, list[int]] = {}
    status: dict[str, list[tuple[int, dict[str, str]]]] = {}
    with Reader(bag) as reader:
        for connection, log_time, raw in reader.messages():
            topic = connection.topic
            times.setdefault(topic, []).append(log_time)
            stamps.setdefault(topic, []).append(_stamp_ns(raw))  # every topic here starts with a Header
            if topic == "/status":
                msg: Any = store.deserialize_cdr(raw, connection.msgtype)  # a diagnostic_msgs DiagnosticArray
                for s in msg.status:
                    values = {kv.key: kv.value for kv in s.values}
                    status.setdefault(s.name, []).append((_stamp_ns(raw), values))
    log_times = {t: np.asarray(v, dtype=np.int64) for t, v in times.items()}
    return BagFacts(
        {t: len(v) for t, v in log_times.items()},
        log_times,
        {t: np.asarray(v, dtype=np.int64) for t, v in stamps.items()},
        status,
    )


def steady_window(
    facts: BagFacts, node: str, topics: dict[str, str], after_ns: int
) -> tuple[float, dict[str, tuple[int, int]]] | None:
    """(window [s], {topic: (published, recorded)}) between two of the node's statuses.

    The window runs from the node's first recorded status stamped after
    ``after_ns`` to its last one. A node stamps its messages and its status
    with the same clock in one thread, so the messages stamped inside the
    window are exactly those published between the two counts.
    """
    statuses = [(t, v) for t, v in facts.status.get(node, []) if t >= after_ns]
    if len(statuses) < 2:
        return None
    (t_a, a), (t_b, b) = statuses[0], statuses[-1]
    result = {}
    for topic, key in topics.items():
        if key not in a or key not in b:
            return None
        stamps = facts.stamps.get(topic, np.empty(0, dtype=np.int64))
        recorded = int(np.count_nonzero((stamps > t_a) & (stamps <= t_b)))
        result[topic] = (int(b[key]) - int(a[key]), recorded)
    return (t_b - t_a) / NS, result


# --------------------------------------------------------------------------------------------
# The run.
# --------------------------------------------------------------------------------------------


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="bench_soak", description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=300.0, help="soak length after start-up [s]")
    parser.add_argument("--rate", type=float, default=1000.0, help="nav, gyro, truth and fps rate [Hz]")
    parser.add_argument("--warmup", type=float, default=60.0, help="excluded from the growth figure [s]")
    parser.add_argument("--sample-period", type=float, default=5.0, help="RSS sampling period [s]")
    parser.add_argument("--bound-mb", type=float, default=20.0, help="allowed RSS growth after warm-up [MB]")
    parser.add_argument("--output", type=Path, default=None, help="folder for the bag, logs and results")
    parser.add_argument(
        "--queue-depth", type=int, default=1000, help="the recorder's queue_depth (its default) [messages]"
    )
    parser.add_argument("--keep-bag", action="store_true", help="keep the bag (it is large)")
    parser.add_argument(
        "--layout", choices=sorted(LAYOUTS), default="processes", help="the pipeline's processes"
    )
    args = parser.parse_args(argv)
    if args.warmup >= args.duration:
        parser.error("--warmup must be shorter than --duration")
    return args


def run(args: argparse.Namespace, out: Path) -> tuple[list[NodeProcess], dict[str, int], float]:
    """Start the recorder, then the pipeline; sample RSS through the soak; stop. Returns the start time."""
    log_dir = out / "logs"
    log_dir.mkdir(parents=True)
    params = out / "soak_graph.yaml"
    write_params(params, args.rate, args.duration)
    LOAD["before"] = os.getloadavg()[0]
    start_time = time.time() + SETTLE_TIME
    recorder_overrides = {"output": str(out / "bag"), "queue_depth": str(args.queue_depth)}
    recorder = start_node("recorder", params, recorder_overrides, log_dir)
    nodes = [recorder]
    codes: dict[str, int] = {}
    try:
        for group in LAYOUTS[args.layout]:
            # -p reaches every node of a composed process that declares the name: only these two do.
            timed = any(name in ("nav_gyro_sim", "fps") for name in group)
            overrides = {"start_time": f"{start_time:.6f}"} if timed else {}
            composed = group if len(group) > 1 else ()
            nodes.append(start_node("+".join(group), params, overrides, log_dir, composed))
        time.sleep(max(0.0, start_time - time.time()))
        LOAD["start"] = os.getloadavg()[0]
        for node in nodes:
            node.cpu_start = cpu_seconds(node.process.pid)
        end = start_time + args.duration
        next_sample = time.time()
        while time.time() < end:
            if "mid" not in LOAD and time.time() >= start_time + args.duration / 2:
                LOAD["mid"] = os.getloadavg()[0]
            for node in nodes:
                if node.process.poll() is not None:
                    code = node.process.returncode
                    raise SystemExit(f"{node.name} exited early with code {code}; see {node.log_path}")
            if time.time() >= next_sample:
                t = time.time() - start_time
                for node in nodes:
                    node.sample_rss(t)
                next_sample += args.sample_period
            time.sleep(0.2)
        LOAD["end"] = os.getloadavg()[0]
        for node in nodes:
            node.sample_rss(time.time() - start_time)
            node.cpu_share = (cpu_seconds(node.process.pid) - node.cpu_start) / args.duration
    finally:
        # The recorder goes last, so that it sees every message.
        codes = graph_run.stop_nodes(nodes[1:], timeout=30.0)
        codes.update(graph_run.stop_nodes(nodes[:1], timeout=120.0))
    return nodes, codes, start_time


def rss_at(samples: list[tuple[float, int]], t: float) -> int:
    """The first sample at or after ``t`` [s] (the last one if none)."""
    return next((rss for ts, rss in samples if ts >= t), samples[-1][1])


def report(
    args: argparse.Namespace, out: Path, nodes: list[NodeProcess], codes: dict[str, int], t0: float
) -> dict[str, object]:
    """Print the figures; return them for results.json."""
    results: dict[str, object] = {"duration_s": args.duration, "rate_hz": args.rate, "exit_codes": codes}
    results["layout"] = args.layout
    results["recorder_queue_depth"] = args.queue_depth
    results["load_average"] = LOAD
    print(
        f"\nsoak of {args.duration:g} s at {args.rate:g} Hz inputs, layout {args.layout}, "
        f"recorder queue_depth {args.queue_depth}; "
        f"exit codes {codes}"
    )
    print(
        "load average (1 min) of the machine, other work included: "
        + ", ".join(f"{k} {v:.2f}" for k, v in LOAD.items())
    )

    bound_kb = args.bound_mb * 1024
    print(f"\nmemory (VmRSS, MB; growth from t = {args.warmup:g} s to the end; bound {args.bound_mb:g} MB)")
    print(
        f"{'process':36s} {'start':>8s} {'warm':>8s} {'end':>8s} {'max':>8s} {'growth':>8s} {'cpu %':>6s} met"
    )
    memory = {}
    all_met = True
    for node in nodes:
        s = node.rss_kb
        start, warm, end, peak = s[0][1], rss_at(s, args.warmup), s[-1][1], max(r for _, r in s)
        growth = end - warm
        met = growth < bound_kb
        all_met &= met
        memory[node.name] = {"start_kb": start, "warm_kb": warm, "end_kb": end, "max_kb": peak}
        print(
            f"{node.name:36s} {start / 1024:8.1f} {warm / 1024:8.1f} {end / 1024:8.1f} {peak / 1024:8.1f} "
            f"{growth / 1024:+8.1f} {100 * node.cpu_share:6.0f}  {'yes' if met else 'NO'}"
        )
    verdict = "met" if all_met else "NOT met"
    print(f"bound: RSS growth < {args.bound_mb:g} MB after warm-up for every node: {verdict}")
    results["memory"] = memory
    results["memory_bound_met"] = all_met

    from uvm_correction.bags.bag_io import BagNotClosedError

    bag = out / "bag"
    try:
        facts = read_bag_facts(bag)
    except BagNotClosedError as exc:
        print(f"\n{exc}")
        return results
    by_name = {name: n for n in nodes for name in n.name.split("+")}  # a composed process per node
    received = recorder_counts(by_name["recorder"].log_path)
    print(
        "\nmessages: published vs in the bag, the whole run and a steady window after warm-up "
        "(by header stamp, between two of the publisher's status messages); ~ = approximate"
    )
    print(
        f"{'topic':22s} {'published':>10s} {'recorded':>10s} {'lost':>7s} {'lost %':>7s}  "
        f"{'steady pub':>10s} {'lost':>6s} {'lost %':>7s} {'pub Hz':>7s}"
    )
    losses: dict[str, object] = {}
    after_ns = int((t0 + args.warmup) * NS)
    for counted, topics in COUNTED.items():
        exact = counted in EXACT
        published: dict[str, int] = published_totals(by_name[counted].log_path) if exact else {}
        if not exact and facts.status.get(counted):
            last = facts.status[counted][-1][1]
            published = {t: int(last[k]) for t, k in topics.items() if k in last}
        span, window = steady_window(facts, counted, topics, after_ns) or (float("nan"), {})
        for topic in topics:
            pub = published.get(topic)
            rec = facts.counts.get(topic, 0)
            w_pub, w_rec = window.get(topic, (0, 0))
            lost = None if pub is None else pub - rec
            losses[topic] = {
                "exact": exact,
                "published": pub,
                "recorded": rec,
                "lost": lost,
                "steady_published": w_pub,
                "steady_recorded": w_rec,
                "steady_rate_hz": w_pub / span,
            }
            mark = " " if exact else "~"
            pct = "" if not pub else f"{100 * (lost or 0) / pub:.2f}"
            w_pct = "" if not w_pub else f"{100 * (w_pub - w_rec) / w_pub:.2f}"
            print(
                f"{topic:22s} {mark}{pub if pub is not None else '?':>9} {rec:10d} "
                f"{mark}{lost if lost is not None else '?':>6} {pct:>7s}  "
                f"{mark}{w_pub:9d} {mark}{w_pub - w_rec:5d} {w_pct:>7s} {w_pub / span:7.1f}"
            )
    unequal = {t: rw for t, rw in received.items() if rw[0] != rw[1]}
    print(f"recorder: received == written for every topic: {unequal or 'yes'}")
    results["messages"] = losses

    print(f"\nrecorded rate per minute of the soak (by log time) [Hz]; wanted inputs {args.rate:g} Hz")
    print(f"{'minute':>6s} " + " ".join(f"{t:>18s}" for t in RATE_TOPICS))
    rates = []
    for m in range(int(np.ceil(args.duration / 60.0))):
        lo, hi = int((t0 + 60 * m) * NS), int((t0 + min(60 * (m + 1), args.duration)) * NS)
        span_s = (hi - lo) / NS
        row = {}
        for topic in RATE_TOPICS:
            times = facts.log_times.get(topic, np.empty(0, dtype=np.int64))
            row[topic] = int(np.count_nonzero((times >= lo) & (times < hi))) / span_s
        rates.append(row)
        print(f"{m:6d} " + " ".join(f"{row[t]:18.1f}" for t in RATE_TOPICS))
    results["rates_per_minute"] = rates

    lat_t = facts.log_times.get(LATENCY_TOPIC, np.empty(0, dtype=np.int64))
    lat = lat_t - facts.stamps.get(LATENCY_TOPIC, np.empty(0, dtype=np.int64))
    print(f"\nlatency of {LATENCY_TOPIC}: log time - header stamp, per minute of the soak [ms]")
    print(f"{'minute':>6s} {'n':>7s} {'median':>8s} {'p99':>8s} {'max':>8s}")
    minutes = []
    if lat.size:
        index = (lat_t - int(t0 * NS)) // (60 * NS)
        for m in range(int(np.ceil(args.duration / 60.0))):
            sel = lat[index == m] / 1e6
            if sel.size == 0:
                continue
            row = {"minute": m, "n": int(sel.size), "median_ms": float(np.median(sel))}
            row.update(p99_ms=float(np.percentile(sel, 99)), max_ms=float(sel.max()))
            minutes.append(row)
            print(f"{m:6d} {sel.size:7d} {row['median_ms']:8.2f} {row['p99_ms']:8.2f} {row['max_ms']:8.2f}")
        if len(minutes) >= 2:
            medians = [r["median_ms"] for r in minutes]
            p99s = [r["p99_ms"] for r in minutes]
            print(
                f"median spread over the minutes {min(medians):.2f}..{max(medians):.2f} ms; "
                f"p99 {min(p99s):.2f}..{max(p99s):.2f} ms"
            )
    results["latency_per_minute"] = minutes
    return results


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    out = args.output or REPO / "results" / "soak" / time.strftime("%Y%m%d-%H%M%S")
    if out.exists():
        raise SystemExit(f"{out} exists already")
    print(f"soak: {args.duration:g} s at {args.rate:g} Hz, output {out}", flush=True)
    nodes, codes, t0 = run(args, out)
    results = report(args, out, nodes, codes, t0)
    (out / "results.json").write_text(json.dumps(results, indent=2))
    if not args.keep_bag:
        for path in (out / "bag").glob("*"):
            path.unlink()
        (out / "bag").rmdir()
    print(f"\nlogs and results.json in {out}")
    return 0 if all(code == 0 for code in codes.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
