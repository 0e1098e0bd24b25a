"""Run the paper's scenario through the node graph, one process per node.

Each node is started as ``ros2 run uvm_correction <executable>`` would start
it: the executable is looked up as ``<prefix>/lib/uvm_correction/<executable>``
of the package's ament prefix (a colcon install, see ``scripts/demo.sh``), with
``--ros-args --params-file`` and per-run overrides. One run with correction and
one without, each recorded to a new MCAP bag by the ``recorder`` node, then
the ``report`` of both.

All nodes share one time origin: ``start_time`` (ROS time, seconds) is set a
few seconds after launch so that every node is up before the program starts;
before it the arm holds the path's first point.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from uvm_correction.paths import PACKAGE, config_file

PIPELINE = ("nav_gyro_sim", "fps", "cmt", "ipk", "arm_plant")
SETTLE_TIME = 4.0
"""[s] from launch to the program's start: discovery and start-up of all nodes."""
HOLD_AFTER = 0.5
"""[s] recorded after the program's end."""


class GraphRunError(RuntimeError):
    """A node failed to start, died, or did not exit cleanly."""


def find_executable(executable: str, package: str = PACKAGE) -> Path:
    """``<prefix>/lib/<package>/<executable>``, found as ``ros2 run`` finds it."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise GraphRunError(
            f"package {package!r} is not in AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH', '')!r}: "
            "build it with colcon and source install/setup.sh (scripts/demo.sh does both)"
        ) from None
    path = prefix / "lib" / package / executable
    if not os.access(path, os.X_OK):
        raise GraphRunError(f"no executable {path}")
    return path


@dataclass
class NodeProcess:
    name: str
    process: subprocess.Popen[bytes]
    log_path: Path


def start_node(
    executable: str, params_file: Path, overrides: dict[str, str], log_dir: Path, *, namespace: str = ""
) -> NodeProcess:
    """Start one node as its own process, logging to ``log_dir/<executable>.log``."""
    command = [str(find_executable(executable)), "--ros-args", "--params-file", str(params_file)]
    for key, value in overrides.items():
        command += ["-p", f"{key}:={value}"]
    if namespace:
        command += ["-r", f"__ns:={namespace}"]
    log_dir.mkdir(parents=True, exist_ok=True)
    log_path = log_dir / f"{executable}.log"
    with log_path.open("wb") as log:
        process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    return NodeProcess(executable, process, log_path)


def stop_nodes(nodes: list[NodeProcess], timeout: float = 10.0) -> dict[str, int]:
    """SIGINT every node, wait for it, and return the exit codes."""
    for node in nodes:
        if node.process.poll() is None:
            node.process.send_signal(signal.SIGINT)
    codes: dict[str, int] = {}
    deadline = time.monotonic() + timeout
    for node in nodes:
        try:
            codes[node.name] = node.process.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            node.process.kill()
            codes[node.name] = node.process.wait()
    return codes


def run_once(
    *, corrected: bool, params_file: Path, bag_path: Path, duration: float, log_dir: Path
) -> dict[str, int]:
    """One recorded run of the whole graph; returns every node's exit code."""
    if bag_path.exists():
        raise GraphRunError(f"bag {bag_path} exists already; choose another output folder")
    start_time = time.time() + SETTLE_TIME
    shared = {"start_time": f"{start_time:.6f}"}
    nodes = [start_node("recorder", params_file, {"output": str(bag_path)}, log_dir)]
    try:
        for executable in PIPELINE:
            overrides = dict(shared) if executable in ("nav_gyro_sim", "fps") else {}
            if executable == "cmt":
                overrides["correction_enabled"] = "true" if corrected else "false"
            nodes.append(start_node(executable, params_file, overrides, log_dir))
        end = start_time + duration + HOLD_AFTER
        while time.time() < end:
            for node in nodes:
                if node.process.poll() is not None:
                    raise GraphRunError(
                        f"{node.name} exited early with code {node.process.returncode}; see {node.log_path}"
                    )
            time.sleep(0.1)
    finally:
        # The recorder goes last so that it sees every message the others sent.
        codes = stop_nodes(nodes[1:])
        codes.update(stop_nodes(nodes[:1]))
    failed = {name: code for name, code in codes.items() if code != 0}
    if failed:
        raise GraphRunError(f"nodes did not exit cleanly: {failed}; logs in {log_dir}")
    return codes


REPLAYED_TOPICS = ("/nav/pose", "/gyro/imu", "/fps/target", "/truth/vehicle_pose", "/truth/imu")
"""The sensor, program and ground-truth streams a replay feeds to live CMT, IPK and plant."""
LIVE_STAGES = ("cmt", "ipk", "arm_plant")


def replay_once(*, source_bag: Path, params_file: Path, bag_path: Path, log_dir: Path) -> dict[str, int]:
    """Replay a recorded run's inputs into live CMT, IPK and plant nodes on sim time; record the result."""
    if bag_path.exists():
        raise GraphRunError(f"bag {bag_path} exists already; choose another output folder")
    sim_time = {"use_sim_time": "true"}
    nodes = [start_node("recorder", params_file, {"output": str(bag_path), **sim_time}, log_dir)]
    replay: NodeProcess | None = None
    try:
        nodes += [start_node(stage, params_file, sim_time, log_dir) for stage in LIVE_STAGES]
        time.sleep(SETTLE_TIME)
        topics = "[" + ", ".join(REPLAYED_TOPICS) + "]"
        replay = start_node(
            "replay",
            params_file,
            {"bag": str(source_bag), "topics": topics, "clock_frequency": "500.0", "start_delay": "3.0"},
            log_dir,
        )
        code = replay.process.wait()
        if code != 0:
            raise GraphRunError(f"replay exited with code {code}; see {replay.log_path}")
        time.sleep(HOLD_AFTER)
    finally:
        codes = stop_nodes(nodes[1:] + ([replay] if replay is not None else []))
        codes.update(stop_nodes(nodes[:1]))
    failed = {name: code for name, code in codes.items() if code != 0}
    if failed:
        raise GraphRunError(f"nodes did not exit cleanly: {failed}; logs in {log_dir}")
    return codes


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="graph_run", description=__doc__.splitlines()[0])
    parser.add_argument("--params-file", type=Path, default=config_file("paper_graph.yaml"))
    parser.add_argument("--output", type=Path, default=Path("results/graph"), help="bags, logs and plots")
    parser.add_argument("--duration", type=float, default=10.0, help="program length [s]")
    parser.add_argument("--scenario", default=None, help="scenario YAML for the report's path curve")
    parser.add_argument(
        "--replay",
        type=Path,
        default=None,
        help="instead of simulating: replay this bag's sensor, program and truth streams into live cmt, ipk "
        "and arm_plant (sim time), record, and report against the original",
    )
    return parser.parse_args(argv)


def replay_main(args: argparse.Namespace, out: Path) -> int:
    """``--replay BAG``: the recorded inputs through live correction, IK and plant, then both reports."""
    assert args.replay is not None
    bag = out / "replayed"
    print(f"replaying {args.replay} into live {', '.join(LIVE_STAGES)} -> {bag}", flush=True)
    try:
        replay_once(source_bag=args.replay, params_file=args.params_file, bag_path=bag, log_dir=out / "logs")
    except GraphRunError as error:
        print(f"graph_run: {error}", file=sys.stderr)
        return 1
    code = 0
    for label, path in (("recorded", args.replay), ("replayed", bag)):
        print(f"\n{label}: {path}", flush=True)
        command = [str(find_executable("report")), "--corrected", str(path), "--duration", str(args.duration)]
        command += ["--no-plots"] if label == "recorded" else ["--output", str(out / "plots")]
        code = code or subprocess.call(command)
    return code


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = args.output / stamp
    if args.replay is not None:
        return replay_main(args, out)
    bags = {"corrected": out / "paper_corrected", "uncorrected": out / "paper_uncorrected"}
    try:
        for label, bag in bags.items():
            print(f"running the graph {label} ({args.duration:.0f} s program) -> {bag}", flush=True)
            run_once(
                corrected=label == "corrected",
                params_file=args.params_file,
                bag_path=bag,
                duration=args.duration,
                log_dir=out / "logs" / label,
            )
    except GraphRunError as error:
        print(f"graph_run: {error}", file=sys.stderr)
        return 1
    report = [
        str(find_executable("report")),
        "--corrected",
        str(bags["corrected"]),
        "--uncorrected",
        str(bags["uncorrected"]),
        "--output",
        str(out / "plots"),
        "--duration",
        str(args.duration),
    ]
    if args.scenario:
        report += ["--scenario", args.scenario]
    code = subprocess.call(report)
    print(f"bags: {bags['corrected']} {bags['uncorrected']}\nlogs: {out / 'logs'}")
    return code


if __name__ == "__main__":
    sys.exit(main())
