"""CPU cost of the ``viz`` node against the plant's, at the shipped rates (config/paper_graph.yaml).

Starts the paper graph (nav_gyro_sim, fps, cmt, ipk, arm_plant) and ``viz`` as the installed
executables, one process each, lets them settle, then reads every process's CPU time
(``/proc/<pid>/stat``) over the same window of the running program. The figure is
``viz CPU / arm_plant CPU``; the target is below 10 %. The machine's two cores are shared, so
the run is repeated (``--runs``) and every ratio printed.

    .venv/bin/python bench/bench_viz.py --runs 3
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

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

NODES = ("nav_gyro_sim", "fps", "cmt", "ipk", "arm_plant", "viz")
PARAMS = REPO / "config" / "paper_graph.yaml"


def one_run(settle: float, window: float, log_dir: Path) -> dict[str, float]:
    """CPU seconds per node over ``window`` s, ``settle`` s after the start."""
    env = ros_env(domain_id())
    ns = namespace()
    procs = [
        start(
            name,
            [str(executable(name)), "--ros-args", "--params-file", str(PARAMS), "-r", f"__ns:={ns}"],
            env,
            log_dir,
        )
        for name in NODES
    ]
    try:
        time.sleep(settle)  # the benchmark's own fixed window: it measures, it does not wait for a state
        for proc in procs:
            if proc.popen.poll() is not None:
                raise SystemExit(f"{proc.name} exited early; see {proc.log}")
        before = {p.name: cpu_seconds(p.pid) for p in procs}
        time.sleep(window)
        after = {p.name: cpu_seconds(p.pid) for p in procs}
    finally:
        stop(procs)
    return {name: (after[name] - before[name]) / window for name in NODES}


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
    print(f"machine: {machine()}")
    results = []
    with log_root("bench_viz_") as logs:
        for run in range(args.runs):
            shares = one_run(args.settle, args.window, logs / f"run{run}")
            ratio = shares["viz"] / shares["arm_plant"]
            results.append({"shares": shares, "ratio": ratio})
            cores = ", ".join(f"{n} {100 * s:.1f} %" for n, s in shares.items())
            print(f"run {run + 1}: CPU of one core: {cores}; viz / arm_plant {100 * ratio:.1f} %", flush=True)
    ratios = sorted(r["ratio"] for r in results)
    shown = ", ".join(f"{100 * r:.1f} %" for r in ratios)
    print(f"viz / arm_plant CPU over {args.runs} runs: {shown} (target < 10 %)")
    write_json(args.json, {"runs": results, "machine": machine()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
