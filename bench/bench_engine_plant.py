"""arm_plant on the MuJoCo world against the builtin plant: publish rate and CPU (issue 21).

Starts the paper graph (nav_gyro_sim, fps, cmt, ipk, arm_plant), one process per node, twice per
run: with ``config/paper_graph.yaml`` (the builtin plant) and ``config/paper_engine_graph.yaml``
(``engine: mujoco``, prescribed vehicle, paper drive), alternating which comes first. Over the
same window of each graph it reads arm_plant's CPU time (``/proc/<pid>/stat``) and the
``joint_states`` it published (received by a probe over the window; a grid that falls behind the
clock is printed). Targets: the plant on the engine
keeps its publish rate (``publish_rate`` 100 Hz) and costs at most 1.5 times the builtin plant's
CPU. The machine's two cores are shared, so every run is printed with the load average.

    .venv/bin/python bench/bench_engine_plant.py --runs 3
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_viz import PIPELINE, keyed_params, load
from common import (
    REPO,
    build,
    cpu_seconds,
    domain_id,
    executable,
    log_root,
    machine,
    namespace,
    ros_env,
    start,
    stop,
    write_json,
)
from sensor_msgs.msg import JointState

from uvm_correction.ros.conversions import stamp_to_ns
from uvm_correction.ros.qos import STATE_QOS

PARAMS = {
    "builtin": REPO / "config" / "paper_graph.yaml",
    "mujoco": REPO / "config" / "paper_engine_graph.yaml",
}
PUBLISH_RATE = 100.0
"""[Hz] arm_plant's publish_rate in both files."""
CPU_RATIO_TARGET = 1.5
RATE_TARGET = 0.98
"""Share of ``publish_rate`` the plant on the engine must keep."""


def one_run(engine: str, settle: float, window: float, log_dir: Path) -> tuple[float, float]:
    """(arm_plant's share of a core, its joint_states per second) over ``window`` s after ``settle`` s."""
    domain = domain_id()
    env = ros_env(domain)
    ns = namespace()
    params = keyed_params(PARAMS[engine], ns, log_dir / "params.yaml")
    procs = [
        start(
            name,
            [str(executable(name)), "--ros-args", "--params-file", str(params), "-r", f"__ns:={ns}"],
            env,
            log_dir,
        )
        for name in PIPELINE
    ]
    os.environ["ROS_DOMAIN_ID"] = str(domain)  # the status watch below is on the run's domain
    from uvm_correction.ros.readiness import GraphWatch

    watch = GraphWatch(namespace=ns, name="bench_engine_plant_watch")

    stamps: list[int] = []  # joint_states' stamps [ns]: the plant's grid times

    def keep(msg: JointState) -> None:
        stamps.append(stamp_to_ns(msg.header.stamp))

    watch.node.create_subscription(JointState, "joint_states", keep, STATE_QOS)
    try:
        watch.spin_for(settle)  # the benchmark's own fixed windows: it measures, it does not wait for a state
        for proc in procs:
            if proc.process.poll() is not None:
                raise SystemExit(f"{proc.name} exited early; see {proc.log_path}")
        plant = next(p for p in procs if p.name == "arm_plant")
        first, cpu_before = len(stamps), cpu_seconds(plant.pid)
        watch.spin_for(window)
        last, cpu_after = len(stamps), cpu_seconds(plant.pid)
    finally:
        watch.close()
        stop(procs)
    if last - first < 2:
        raise SystemExit(f"arm_plant published {last - first} joint_states in {window} s")
    grid = (stamps[last - 1] - stamps[first]) / 1e9
    if grid < 0.9 * window:  # the plant's grid fell behind the clock: it does not keep its rate
        print(f"  arm_plant's grid advanced {grid:.2f} s in the {window:g} s window", flush=True)
    return (cpu_after - cpu_before) / window, (last - first) / window


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--settle", type=float, default=8.0, help="[s] before the window")
    parser.add_argument("--window", type=float, default=10.0, help="[s] measured")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--no-build", action="store_true")
    args = parser.parse_args(argv)
    if not args.no_build:
        build()
    print(f"machine: {machine()}; load average {load()}")
    results = []
    with log_root("bench_engine_plant_") as logs:
        for run in range(args.runs):
            order = ("builtin", "mujoco") if run % 2 == 0 else ("mujoco", "builtin")
            cpu: dict[str, float] = {}
            rate: dict[str, float] = {}
            loads = []
            for engine in order:
                loads.append(load())
                cpu[engine], rate[engine] = one_run(
                    engine, args.settle, args.window, logs / f"run{run}_{engine}"
                )
            ratio = cpu["mujoco"] / cpu["builtin"]
            results.append({"cpu": cpu, "rate": rate, "ratio": ratio, "load": loads})
            print(
                f"run {run + 1} (load {' / '.join(loads)}): arm_plant builtin "
                f"{100 * cpu['builtin']:.1f} % of a core, {rate['builtin']:.1f} joint_states/s; mujoco "
                f"{100 * cpu['mujoco']:.1f} %, {rate['mujoco']:.1f}/s; CPU mujoco / builtin {ratio:.2f}",
                flush=True,
            )
    ratios = sorted(float(r["ratio"]) for r in results)  # type: ignore[arg-type]
    rates = sorted(float(r["rate"]["mujoco"]) for r in results)  # type: ignore[index]
    print(
        f"arm_plant on the engine over {args.runs} runs: CPU / builtin "
        + ", ".join(f"{r:.2f}" for r in ratios)
        + f" (median {statistics.median(ratios):.2f}, target <= {CPU_RATIO_TARGET}); joint_states/s "
        + ", ".join(f"{r:.1f}" for r in rates)
        + f" (target >= {RATE_TARGET * PUBLISH_RATE:.0f} of {PUBLISH_RATE:.0f})"
    )
    write_json(args.json, {"runs": results, "machine": machine()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
