"""CPU cost of the markers against the plant's, at the shipped rates (config/paper_graph.yaml).

Starts the paper graph (nav_gyro_sim, fps, cmt, ipk, arm_plant) as the installed executables,
one process each, lets it settle, then reads every process's CPU time (``/proc/<pid>/stat``)
over the same window of the running program. The target: the markers cost the plant, or
their node, less than 10 % more CPU. The machine's two cores are shared, so each figure is
taken over several runs (``--runs``), every run printed, with the load average.

Default mode, the separate ``viz`` node (the plant's markers off): ``viz CPU / arm_plant CPU``.

``--plant``, the plant drawing them itself: each run starts the graph twice, ``markers_rate``
10 and 0 (alternating which comes first), and prints arm_plant's CPU in both and their ratio
(whole-process A/B: the run-to-run spread of a shared machine is part of it), and, from the
plant's status (``markers CPU [s]``, the thread CPU time of its marker ticks), the markers'
share of the plant's CPU in the same window: the cost itself, free of that spread.

    .venv/bin/python bench/bench_viz.py --runs 3
    .venv/bin/python bench/bench_viz.py --plant --runs 5
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from uvm_correction.params_file import keyed_under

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

if TYPE_CHECKING:
    from uvm_correction.ros.readiness import GraphWatch

PIPELINE = ("nav_gyro_sim", "fps", "cmt", "ipk", "arm_plant")
NODES = (*PIPELINE, "viz")
PARAMS = REPO / "config" / "paper_graph.yaml"
MARKERS_CPU_KEY = "markers CPU [s]"
"""arm_plant's status value (uvm_correction.nodes.arm_plant.MARKERS_CPU_KEY)."""
RATE_ON = 10.0
"""[Hz] the shipped markers_rate."""


def one_run(
    settle: float, window: float, log_dir: Path, nodes: tuple[str, ...] = NODES, markers_rate: float = 0.0
) -> tuple[dict[str, float], float | None]:
    """CPU share of a core per node over ``window`` s, ``settle`` s after the start, with arm_plant's
    ``markers_rate``; and the share of arm_plant's CPU its marker ticks took (None when off)."""
    domain = domain_id()
    env = ros_env(domain)
    ns = namespace()
    params = keyed_params(PARAMS, ns, log_dir / "params.yaml")
    procs = []
    for name in nodes:
        command = [str(executable(name)), "--ros-args", "--params-file", str(params), "-r", f"__ns:={ns}"]
        if name == "arm_plant":
            command += ["-p", f"markers_rate:={markers_rate!r}"]
        procs.append(start(name, command, env, log_dir))
    os.environ["ROS_DOMAIN_ID"] = str(domain)  # the status watch below is on the run's domain
    from uvm_correction.ros.readiness import GraphWatch

    watch = GraphWatch(namespace=ns, name="bench_viz_watch")
    try:
        # The benchmark's own fixed windows: it measures, it does not wait for a state.
        watch.spin_for(settle)
        for proc in procs:
            if proc.process.poll() is not None:
                raise SystemExit(f"{proc.name} exited early; see {proc.log_path}")
        if markers_rate > 0.0:
            watch.wait(
                lambda: _markers_cpu(watch) is not None,
                30.0,
                lambda: f"arm_plant's status with {MARKERS_CPU_KEY!r}",
                lambda: None,
            )
        drawn_before = _markers_cpu(watch)
        before = {p.name: cpu_seconds(p.pid) for p in procs}
        watch.spin_for(window)
        after = {p.name: cpu_seconds(p.pid) for p in procs}
        drawn_after = _markers_cpu(watch)
    finally:
        watch.close()
        stop(procs)
    shares = {name: (after[name] - before[name]) / window for name in nodes}
    if drawn_before is None or drawn_after is None:
        if markers_rate > 0.0:
            seen = (
                sorted(watch.values.get("arm_plant", {}))
                or f"no arm_plant status, only {sorted(watch.values)}"
            )
            raise SystemExit(f"arm_plant's status has no {MARKERS_CPU_KEY!r} value with markers on: {seen}")
        return shares, None
    return shares, (drawn_after - drawn_before) / (after["arm_plant"] - before["arm_plant"])


def keyed_params(source: Path, ns: str, path: Path) -> Path:
    """``source`` with its node sections keyed by the nodes' full names under ``ns`` (a plain
    ``arm_plant:`` key reaches only a ``/arm_plant`` node, not one in the run's namespace)."""
    sections = yaml.safe_load(source.read_text(encoding="utf-8"))
    keyed = keyed_under(sections, ns)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(keyed, sort_keys=False), encoding="utf-8")
    return path


def _markers_cpu(watch: GraphWatch) -> float | None:
    """arm_plant's newest ``markers CPU [s]`` status value (the status comes at 1 Hz)."""
    value = watch.values.get("arm_plant", {}).get(MARKERS_CPU_KEY)
    return None if value is None else float(value)


def load() -> str:
    """The machine's load average (1, 5, 15 min), as text."""
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def plant_mode(args: argparse.Namespace, logs: Path) -> list[dict[str, object]]:
    """``--plant``: arm_plant's CPU with markers_rate 10 against 0, and its marker ticks' share."""
    results: list[dict[str, Any]] = []
    for run in range(args.runs):
        order = (RATE_ON, 0.0) if run % 2 == 0 else (0.0, RATE_ON)
        plant: dict[float, float] = {}
        tick_share = 0.0
        loads = []
        for rate in order:
            loads.append(load())
            shares, share = one_run(args.settle, args.window, logs / f"run{run}_{rate:g}", PIPELINE, rate)
            plant[rate] = shares["arm_plant"]
            tick_share = share if share is not None else tick_share
        ratio = plant[RATE_ON] / plant[0.0]
        results.append(
            {"arm_plant_on": plant[RATE_ON], "arm_plant_off": plant[0.0], "ratio": ratio, "ticks": tick_share}
        )
        print(
            f"run {run + 1} (load {' / '.join(loads)}): arm_plant {100 * plant[RATE_ON]:.1f} % of a core "
            f"with markers_rate {RATE_ON:g}, {100 * plant[0.0]:.1f} % with 0: {100 * (ratio - 1):+.1f} %; "
            f"marker ticks {100 * tick_share:.2f} % of arm_plant's CPU",
            flush=True,
        )
    ratios = sorted(float(r["ratio"]) for r in results)
    ticks = sorted(float(r["ticks"]) for r in results)
    print(
        f"arm_plant CPU, markers_rate {RATE_ON:g} / 0, over {args.runs} runs: "
        + ", ".join(f"{100 * (r - 1):+.1f} %" for r in ratios)
        + f" (median {100 * (statistics.median(ratios) - 1):+.1f} %); "
        + "marker ticks' share of the plant's CPU: "
        + ", ".join(f"{100 * t:.2f} %" for t in ticks)
        + f" (median {100 * statistics.median(ticks):.2f} %); target < 10 %"
    )
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--settle", type=float, default=8.0, help="[s] before the window")
    parser.add_argument("--window", type=float, default=10.0, help="[s] measured")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--no-build", action="store_true")
    parser.add_argument(
        "--plant", action="store_true", help="arm_plant drawing the markers: markers_rate 10 against 0"
    )
    args = parser.parse_args(argv)
    if not args.no_build:
        build()
    print(f"machine: {machine()}; load average {load()}")
    if args.plant:
        with log_root("bench_viz_plant_") as logs:
            runs = plant_mode(args, logs)
        write_json(args.json, {"mode": "plant", "runs": runs, "machine": machine(), "load": load()})
        return 0
    results: list[dict[str, Any]] = []
    with log_root("bench_viz_") as logs:
        for run in range(args.runs):
            shares, _ = one_run(args.settle, args.window, logs / f"run{run}")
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
