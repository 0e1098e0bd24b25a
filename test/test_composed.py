"""``composed``: the whole pipeline in one process, with either executor, from the shipped params file.

A child process runs ``python -m uvm_correction.nodes.composed all --ros-args
--params-file <file>``; a probe in the test checks that it publishes joint
commands and the arm tracks the path (eps far below the uncorrected 115 mm),
that SIGINT ends it with exit code 0, and that each node got its own section
of the file (fps and gyro at the file's 100 Hz, not their 200 Hz defaults,
read from the nodes' start-up lines, which no load on the machine changes).
The graph runs under a namespace of its own, so that other graphs sharing
the ROS domain on this machine cannot reach the probe; the file is then
``config/paper_graph.yaml`` with its node sections keyed by the nodes' full
names. The shipped file as it is reaches each node too (a second test). Bad
node names and a bad ``UVM_EXECUTOR`` exit with code 2. The topics between
the nodes are served in-process (the probe, outside, still gets
``ipk/joint_command`` and ``arm/deviation`` from DDS), or with
``--no-intra-process`` through DDS.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import Vector3Stamped
from rclpy.node import Node
from ros_helpers import REPO_ROOT, make_executor, ros_context, spin_until, subprocess_env
from sensor_msgs.msg import JointState

from uvm_correction.nodes.composed import DEFAULT_NODES, PIPELINE, node_names
from uvm_correction.params_file import keyed_under
from uvm_correction.ros.qos import qos_for

PARAMS = REPO_ROOT / "config" / "paper_graph.yaml"
TOPICS: dict[str, type] = {"ipk/joint_command": JointState, "arm/deviation": Vector3Stamped}
COUNT = 150
"""Messages of each topic to wait for (1.5 s at the file's 100 Hz)."""
IN_PROCESS_ROUTES = {
    "/fps/program_start from fps to nav_gyro_sim",
    "/fps/target from fps to cmt, arm_plant",
    "/nav/pose from nav_gyro_sim to cmt",
    "/gyro/imu from nav_gyro_sim to cmt",
    "/ipk/effector_pose from ipk to cmt",
    "/cmt/target from cmt to ipk",
    "/joint_states from arm_plant to ipk",
    "/ipk/joint_command from ipk to arm_plant",
    "/truth/vehicle_pose from nav_gyro_sim to arm_plant",
    "/truth/imu from nav_gyro_sim to arm_plant",
}
"""Topics the pipeline's nodes serve each other in one process (namespace left out)."""
EPS_LIMIT = 0.1e-3
"""[m] limit on the median eps of the last 50 deviations: measured 0.030 and 0.034 mm (load average 2.3);
uncorrected 115 mm at worst."""


class Composed:
    """A ``composed`` child process logging to a file."""

    def __init__(self, log: Path, *names: str, executor: str = "events", params: Path = PARAMS, ns: str = ""):
        self.log = log
        ros_args = ["--ros-args", "--params-file", str(params), *(["-r", f"__ns:={ns}"] if ns else [])]
        with log.open("w") as out:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "uvm_correction.nodes.composed", *names, *ros_args],
                env=subprocess_env(UVM_EXECUTOR=executor),
                cwd=str(REPO_ROOT),
                stdout=out,
                stderr=subprocess.STDOUT,
            )

    def output(self) -> str:
        return self.log.read_text()

    def started_lines(self) -> list[str]:
        """The nodes' "publishing ... at <rate> Hz" start-up lines so far."""
        return [line for line in self.output().splitlines() if "]: publishing" in line]

    def interrupt(self) -> int:
        """SIGINT, then the exit code (killed after 20 s: -9)."""
        self.process.send_signal(signal.SIGINT)
        try:
            return self.process.wait(20)
        except subprocess.TimeoutExpired:
            self.kill()
            return -9

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()


def namespaced_params(directory: Path, namespace: str) -> Path:
    """``config/paper_graph.yaml`` with each node's section keyed ``<namespace>/<node>``."""
    params = yaml.safe_load(PARAMS.read_text())
    keyed = keyed_under(params, namespace)
    path = directory / "params.yaml"
    path.write_text(yaml.safe_dump(keyed))
    return path


def assert_file_rates(lines: list[str]) -> None:
    """fps and the gyro run at the file's 100 Hz (their defaults are 200 Hz)."""
    fps = next(line for line in lines if "[fps]" in line or ".fps]" in line)
    sim = next(line for line in lines if "nav_gyro_sim]" in line)
    assert "fps/target at 100 Hz" in fps, fps
    assert "gyro/imu at 100 Hz" in sim, sim


@pytest.mark.parametrize(
    ("executor", "intra_process"), [("single", True), ("events", True), ("events", False)]
)
def test_whole_pipeline_in_one_process_tracks_and_stops_on_sigint(
    executor: str, intra_process: bool, tmp_path: Path
) -> None:
    namespace = f"/composed_test_{os.getpid()}"
    params = namespaced_params(tmp_path, namespace)
    options = () if intra_process else ("--no-intra-process",)
    graph = Composed(
        tmp_path / "composed.log", "all", *options, executor=executor, params=params, ns=namespace
    )
    try:
        with ros_context() as ctx:
            probe = Node("composed_probe", namespace=namespace, context=ctx)
            received: dict[str, list[object]] = {topic: [] for topic in TOPICS}
            for topic, msg_type in TOPICS.items():
                probe.create_subscription(msg_type, topic, received[topic].append, qos_for(topic))
            spinner = make_executor(ctx, probe)
            try:
                ok = spin_until(
                    spinner, lambda: all(len(v) >= COUNT for v in received.values()), timeout=40.0
                )
            finally:
                spinner.shutdown()
                probe.destroy_node()
        assert ok, ({topic: len(v) for topic, v in received.items()}, graph.output()[-3000:])
        assert graph.process.poll() is None, graph.output()[-3000:]
        for command in received["ipk/joint_command"]:
            assert isinstance(command, JointState)
            assert len(command.position) == 3 and all(map(math.isfinite, command.position))
        eps = [
            math.sqrt(m.vector.x**2 + m.vector.y**2 + m.vector.z**2)
            for m in received["arm/deviation"]
            if isinstance(m, Vector3Stamped)
        ]
        assert float(np.median(eps[-50:])) < EPS_LIMIT
        assert graph.interrupt() == 0, graph.output()[-3000:]
        assert_file_rates(graph.started_lines())
        routes = {
            line.split("in-process: ", 1)[1].split(" (", 1)[0].replace(namespace, "")
            for line in graph.output().splitlines()
            if "in-process:" in line
        }
        assert routes == (IN_PROCESS_ROUTES if intra_process else set()), routes
    finally:
        graph.kill()


def test_shipped_params_file_reaches_each_node_by_name(tmp_path: Path) -> None:
    graph = Composed(tmp_path / "composed.log", "fps", "nav_gyro_sim")
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and len(graph.started_lines()) < 2:
            time.sleep(0.1)  # poll interval of a condition wait on the log, not a fixed delay
        missing = "no start-up lines of fps and nav_gyro_sim within 30 s"
        assert len(graph.started_lines()) >= 2, f"{missing}: {graph.output()[-3000:]}"
        assert graph.interrupt() == 0, graph.output()[-3000:]
    finally:
        graph.kill()
    assert_file_rates(graph.started_lines())


def test_unknown_node_and_unknown_executor_exit_with_code_2(tmp_path: Path) -> None:
    bad_name = Composed(tmp_path / "name.log", "cmt", "nope")
    assert bad_name.process.wait(60) == 2
    assert "nope" in bad_name.output()
    bad_executor = Composed(tmp_path / "executor.log", "cmt", executor="turbo")
    assert bad_executor.process.wait(60) == 2
    assert "UVM_EXECUTOR" in bad_executor.output()


def test_node_names_default_all_and_duplicates() -> None:
    assert node_names(["composed"]) == list(DEFAULT_NODES)
    assert node_names(["composed", "all", "--ros-args", "-p", "rate:=50.0"]) == list(PIPELINE)
    assert node_names(["composed", "fps", "recorder"]) == ["fps", "recorder"]
    with pytest.raises(ValueError, match="twice"):
        node_names(["composed", "all", "cmt"])
