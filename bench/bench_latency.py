"""End-to-end latency through the node graph, against a bare hop measured in the same run.

First the baseline (:mod:`bench_hop`: bare publisher -> subscriber between
two processes). Then, for each layout (default: separate processes, one
installed executable per node, and all five nodes in one ``composed``
process with in-process topics) and each input rate, the graph with
nav/pose, gyro/imu and fps/target at that rate on the events executor; a
probe measures each joint target's arrival on ``ipk/joint_command`` minus
its header stamp, which is the stamp of the fps target and of the nav/gyro state that CMT paired with it (see
:mod:`graph`). The plant's own receipt is not observable without a change
to ``arm_plant`` (no per-command stamp leaves it), so the figure is the IPK
hop; the plant's command counter shows whether it received them all.

Target: median <= 2 x (3 hops x bare hop median), and p99 <= 3 ms at 500 Hz.
Run from the repository root (after ``bash scripts/build_ws.sh``)::

    .venv/bin/python bench/bench_latency.py [--quick] [--rates 100 500 1000] [--layouts processes composed5]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bench_hop import measure_hops, path_median, print_hops
from common import log_root, write_json
from graph import HOPS, GraphConfig, GraphResult, try_run_graph

P99_TARGET = 3e-3
"""[s] at 500 Hz."""
MEDIAN_FACTOR = 2.0
"""The median may be this many times the bare hops' sum."""


def verdict(result: GraphResult, bare: float) -> str:
    """The latency line with its ratios to the bare hop median and the targets."""
    lat = result.latency
    budget = MEDIAN_FACTOR * HOPS * bare
    text = (
        f"{result.config.label:28s} median / p99 / max {lat.ms()} = "
        f"{lat.median / bare:.1f} / {lat.p99 / bare:.1f} / {lat.max / bare:.1f} bare hops; "
        f"median target <= {budget * 1e3:.2f} ms: {'met' if lat.median <= budget else 'not met'}"
    )
    if result.config.rate == 500:
        text += f"; p99 target <= 3 ms: {'met' if lat.p99 <= P99_TARGET else 'not met'}"
    return text + f" ({result.received}/{result.expected} received, plant got {result.plant_received:.1%})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short runs (about a minute)")
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 500.0, 1000.0], help="[Hz]")
    parser.add_argument("--duration", type=float, default=None, help="[s] window per rate (8, quick 3)")
    parser.add_argument(
        "--layouts",
        nargs="+",
        default=["processes", "composed5"],
        help="of graph.LAYOUTS (composed ones in-process), or with -dds (composed through DDS)",
    )
    parser.add_argument("--executor", default="events", help="events (the nodes' default) or single")
    parser.add_argument("--stages", action="store_true", help="also probe fps/target and cmt/target")
    parser.add_argument("--json", type=Path, default=None, help="write the results here")
    args = parser.parse_args()
    duration = args.duration or (3.0 if args.quick else 8.0)
    with log_root("bench_latency_") as tmp:
        hops = measure_hops(500.0, 1.5 if args.quick else 3.0, tmp / "hops")
        print_hops(hops)
        bare = path_median(hops)
        runs = []
        for layout in args.layouts:
            for rate in args.rates:
                config = GraphConfig(rate, duration, layout, args.executor, stages=args.stages)
                result = try_run_graph(config, tmp / f"graph_{layout}_{rate:g}")
                runs.append(result)
                print(verdict(result, bare), flush=True)
                for topic, s in result.stages.items():
                    print(f"    stage {topic}: {s.ms()}")
    write_json(args.json, {"hops": hops, "bare_hop_median": bare, "runs": [run_json(r) for r in runs]})


def run_json(result: GraphResult) -> dict[str, object]:
    """A run with its derived figures, for run_all."""
    return {
        **result.__dict__,
        "bad_fraction": result.bad_fraction,
        "cpu_total": result.cpu_total,
        "clean_exit": result.clean_exit,
    }


if __name__ == "__main__":
    main()
