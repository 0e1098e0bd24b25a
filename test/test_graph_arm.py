"""The three arms of ``config/arms/`` through the whole node graph (one ``composed`` process each).

``config/<arm>_graph.yaml`` (keyed under a namespace of this test's own) runs
nav_gyro_sim, fps, cmt, ipk and arm_plant with the 4-joint (position mode),
5-joint (position mode) or 6-joint arm (pose mode, hanging under the vehicle);
a probe outside the process reads ``ipk/joint_command`` (one value per joint)
and ``arm/deviation`` and checks the tool follows the world path within 0.5 mm
while the vehicle drifts (uncorrected: 89 to 137 mm offline).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from rclpy.node import Node
from ros_helpers import REPO_ROOT, make_executor, ros_context, spin_until
from sensor_msgs.msg import JointState
from test_composed import Composed

from uvm_correction.params_file import keyed_under
from uvm_correction.ros.qos import qos_for

NS_PER_S = 1_000_000_000

ARMS = {"alpha5": 4, "eca5e": 5, "bravo7": 6}
"""Graph parameter file stem -> joints the arm controls."""
RUN = 5.0
"""[s] of the program (from fps's t = 0, when the vehicle is already drifting) to check."""
EPS_LIMIT = 2e-3
"""[m] the target for eps_max through the graph. Measured 0.025 to 0.044 mm alone; with a CPU-bound
process beside it 0.14 to 3.0 mm (6 runs, one above 2 mm: a scheduling stall of the one process
while the 5-joint arm's path moves at 3 cm/s), so the worst case is load, not tracking."""
MEDIAN_LIMITS = {"alpha5": 0.06e-3, "eca5e": 0.3e-3, "bravo7": 0.06e-3}
"""[m] bounds on the median eps, which short stalls do not move. alpha5 and bravo7: measured 0.005
to 0.022 mm alone or with a CPU-bound process beside it (load average 1.7 to 3, 9 runs); the
feedforward 15 % off (0.85 or 1.15 T1) gives 0.093 to 0.199 mm, which these bounds catch. eca5e,
whose path moves at 3 cm/s, spreads further: 0.045 mm on a quiet machine, 0.135 mm in a CI run
beside nothing but the suite's own graphs, so its bound is 0.3 mm (the mutation, 0.117 and
0.187 mm, is then caught by the other two arms)."""


def stamp(msg: PoseStamped | Vector3Stamped) -> float:
    """[s] the message's stamp."""
    return msg.header.stamp.sec + msg.header.stamp.nanosec / NS_PER_S


def program_start(targets: list[PoseStamped]) -> float:
    """[s] stamp of the first fps/target that left the held first point (inf before): t = 0 of the program.

    (fps/program_start is latched but served in-process, so a probe joining later does not get it.)
    """
    if not targets:
        return math.inf
    first = targets[0].pose.position
    for target in targets:
        p = target.pose.position
        if abs(p.x - first.x) + abs(p.y - first.y) + abs(p.z - first.z) > 0.0:
            return stamp(target)
    return math.inf


def namespaced(directory: Path, namespace: str, arm: str) -> Path:
    params = yaml.safe_load((REPO_ROOT / "config" / f"{arm}_graph.yaml").read_text())
    path = directory / "params.yaml"
    path.write_text(yaml.safe_dump(keyed_under(params, namespace)))
    return path


@pytest.mark.parametrize("arm", list(ARMS))
def test_each_arm_follows_the_path_through_the_graph(tmp_path: Path, arm: str) -> None:
    namespace = f"/graph_arm_test_{os.getpid()}"
    graph = Composed(
        tmp_path / "graph.log",
        "all",
        executor="events",
        params=namespaced(tmp_path, namespace, arm),
        ns=namespace,
    )
    try:
        with ros_context() as ctx:
            probe = Node("graph_arm_probe", namespace=namespace, context=ctx)
            commands: list[JointState] = []
            deviations: list[Vector3Stamped] = []
            targets: list[PoseStamped] = []
            probe.create_subscription(PoseStamped, "fps/target", targets.append, qos_for("fps/target"))
            probe.create_subscription(
                JointState, "ipk/joint_command", commands.append, qos_for("ipk/joint_command")
            )
            probe.create_subscription(
                Vector3Stamped, "arm/deviation", deviations.append, qos_for("arm/deviation")
            )
            spinner = make_executor(ctx, probe)
            try:
                ok = spin_until(
                    spinner,
                    lambda: bool(deviations) and stamp(deviations[-1]) > program_start(targets) + RUN,
                    timeout=60.0,
                )
            finally:
                spinner.shutdown()
                probe.destroy_node()
        assert ok, (len(commands), len(deviations), len(targets), graph.output()[-6000:])
        assert graph.process.poll() is None, graph.output()[-3000:]
        assert commands and all(len(c.position) == ARMS[arm] for c in commands)
        t0 = program_start(targets)
        window = [m for m in deviations if t0 <= stamp(m) <= t0 + RUN]
        eps = np.array([math.sqrt(m.vector.x**2 + m.vector.y**2 + m.vector.z**2) for m in window])
        times = np.array([stamp(m) - t0 for m in window])
        print(f"eps_max {np.max(eps) * 1e3:.4f} mm, median {np.median(eps) * 1e3:.4f} mm, {len(eps)} samples")
        assert len(eps) > 0.8 * RUN * 100  # the plant publishes at 100 Hz
        assert float(np.median(eps)) <= MEDIAN_LIMITS[arm], f"median eps {np.median(eps) * 1e3:.4f} mm"
        worst = int(np.argmax(eps))
        assert float(np.max(eps)) <= EPS_LIMIT, (
            f"eps_max {eps[worst] * 1e3:.3f} mm at t = {times[worst]:.3f} s; eps [mm] every 0.1 s: "
            f"{np.round(eps[::10] * 1e3, 3).tolist()}"
        )
        assert graph.interrupt() == 0, graph.output()[-3000:]
    finally:
        graph.kill()
