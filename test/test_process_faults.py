"""Process faults: a pipeline node killed with SIGKILL mid-run and started again; SIGTERM to every node.

One graph (every pipeline node its own process, ``config/paper_graph.yaml``)
runs while the test kills each pipeline node in turn with SIGKILL, waits
:data:`DOWN_TIME`, and starts it again with the same parameters (the same
``start_time``, so the program resumes where it would be). A probe node in
the test records every output. For each restart the test asserts:

* the graph resumes within :data:`RESUME_LIMIT` of the node's return (its
  first message on its own output topic, or on the output of the node it
  feeds, :data:`RESUMED_BY`): joint commands flow again and
  the deviation eps is back under :data:`RESUMED_EPS`;
* the arm never jumps: no joint ever moves faster than its URDF velocity
  limit between two ``joint_states`` (the restarted plant excepted: killing
  the plant simulator kills the simulated arm, which starts again at rest
  on the first command it gets; its first state is checked against that
  command instead);
* nothing published is NaN or Inf.
"""

from __future__ import annotations

import itertools
import math
import re
import signal
import subprocess
import sys
import time
from collections import defaultdict
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from conftest import wait_until_spinning
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from rclpy.node import Node
from ros_helpers import REPO_ROOT, make_executor, ros_context, spin_for, spin_until, subprocess_env
from sensor_msgs.msg import Imu, JointState

from uvm_correction.ros.conversions import msg_is_finite, stamp_to_ns
from uvm_correction.ros.qos import qos_for

PARAMS = REPO_ROOT / "config" / "paper_graph.yaml"
PIPELINE = ("nav_gyro_sim", "fps", "cmt", "ipk", "arm_plant")
OWN_OUTPUT = {
    "nav_gyro_sim": "nav/pose",
    "fps": "fps/target",
    "cmt": "cmt/target",
    "ipk": "ipk/joint_command",
    "arm_plant": "joint_states",
}
RESUMED_BY = {
    "nav_gyro_sim": ("cmt/target",),  # cmt corrects nothing without fresh vehicle data
    "fps": ("cmt/target",),  # cmt answers targets only
    "cmt": ("ipk/joint_command",),  # ipk holds, sending nothing, without targets
}
"""Downstream outputs that flow again only once the restarted node is back."""
TOPICS: dict[str, type] = {
    "nav/pose": PoseStamped,
    "gyro/imu": Imu,
    "truth/vehicle_pose": PoseStamped,
    "fps/target": PoseStamped,
    "cmt/target": PoseStamped,
    "ipk/joint_command": JointState,
    "joint_states": JointState,
    "arm/deviation": Vector3Stamped,
}
PATH_SPEED = 0.03
"""[m/s] slower than the paper's 0.1, so that the path stays in reach for the whole test (~30 s)."""
DOWN_TIME = 0.7
"""[s] between the SIGKILL and the restart."""
RESUME_LIMIT = 6.0
"""[s] the graph must be back to tracking this long after the restarted node's return.

The target is 1 s. The bound leaves room for what the graph cannot shorten: a restarted
Python node can take most of a second to publish regularly on a busy machine; DDS
discovery of the restarted participant by the other nodes has taken up to 2.6 s here
(measured: the test's probe received the new node's messages that much earlier than cmt
and the plant did); and while the node was away (its start-up takes 1-5 s) the vehicle
drifted, so the arm has up to ~0.5 rad to travel within its 3 rad/s and 20 rad/s^2
limits. The measured times are printed (``pytest -s``) and reported in the README."""
RETURN_LIMIT = 60.0
"""[s] for a restarted node to be heard at all. DDS discovery of a process started after a SIGKILL
has taken over 30 s twice here (the new cmt's targets reached ipk but not the probe; the new
plant heard no command), and the old participant's lease (20 s) may have to run out first."""
RESUMED_EPS = 1e-3
"""[m] eps below this counts as tracking again."""
STEADY_SAMPLES = 50
"""arm/deviation messages in a row below RESUMED_EPS (0.5 s at 100 Hz) before the next kill."""
VELOCITY_LIMIT = 3.0
"""[rad/s] every joint of config/puma3.urdf."""


@dataclass
class Probe:
    """Everything received, per topic: (wall receive time [s], message)."""

    node: Node
    # Any: each topic's own message type (TOPICS)
    received: dict[str, list[tuple[float, Any]]] = field(default_factory=lambda: defaultdict(list))

    def subscribe(self) -> None:
        for topic, msg_type in TOPICS.items():
            self.node.create_subscription(msg_type, topic, partial(self._receive, topic), qos_for(topic))

    def _receive(self, topic: str, msg: object) -> None:
        self.received[topic].append((time.time(), msg))

    def returned_after(self, name: str, t: float) -> float | None:
        """When the restarted node ``name`` was first heard after ``t``: its own output, or the
        output of the node it feeds where that one waits for it (the probe's own discovery of a
        restarted process has lagged by over 30 s once while the other nodes already had it)."""
        heard = [self.first_after(topic, t) for topic in (OWN_OUTPUT[name], *RESUMED_BY.get(name, ()))]
        return min((h for h in heard if h is not None), default=None)

    def heard_after(self, name: str, t: float) -> bool:
        return self.returned_after(name, t) is not None

    def first_after(self, topic: str, t: float) -> float | None:
        return next((rx for rx, _ in self.received[topic] if rx > t), None)


def start(name: str, start_time: float, log_dir: Path) -> subprocess.Popen[bytes]:
    overrides = ["-p", f"start_time:={start_time:.6f}"] if name in ("nav_gyro_sim", "fps") else []
    if name == "fps":
        overrides += ["-p", f"speed:={PATH_SPEED}"]
    command = [
        sys.executable,
        "-m",
        f"uvm_correction.nodes.{name}",
        "--ros-args",
        "--params-file",
        str(PARAMS),
    ]
    with (log_dir / f"{name}.log").open("ab") as log:
        return subprocess.Popen(
            [*command, *overrides], env=subprocess_env(), cwd=str(REPO_ROOT), stdout=log, stderr=log
        )


def stop(process: subprocess.Popen[bytes], sig: int = signal.SIGINT) -> int:
    if process.poll() is None:
        process.send_signal(sig)
    try:
        return process.wait(15)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
        return -999


def joint_jumps(states: list[tuple[float, object]]) -> list[str]:
    """Consecutive joint_states whose position change needs more than the velocity limit."""
    jumps = []
    for (_, a), (_, b) in itertools.pairwise(states):
        assert isinstance(a, JointState) and isinstance(b, JointState)
        dt = (b.header.stamp.sec - a.header.stamp.sec) + (
            b.header.stamp.nanosec - a.header.stamp.nanosec
        ) * 1e-9
        step = np.abs(np.asarray(b.position) - np.asarray(a.position))
        if dt > 0 and np.any(step > VELOCITY_LIMIT * dt * 1.05 + 1e-9):
            jumps.append(f"{step.max():.4f} rad in {dt:.4f} s")
    return jumps


def tracking_since(probe: Probe, t: float) -> float:
    """Receive time of the first ``arm/deviation`` after ``t`` with eps < RESUMED_EPS (inf if none)."""
    for rx, msg in probe.received["arm/deviation"]:
        v = msg.vector
        if rx > t and math.dist((v.x, v.y, v.z), (0, 0, 0)) < RESUMED_EPS:
            return rx
    return math.inf


def tracking_again(probe: Probe, t: float) -> bool:
    """An ``arm/deviation`` after ``t`` has eps < RESUMED_EPS."""
    return tracking_since(probe, t) < math.inf


def tracking_steadily(probe: Probe, t: float) -> bool:
    """The last :data:`STEADY_SAMPLES` ``arm/deviation`` received after ``t`` all have eps < RESUMED_EPS."""
    after = [msg for rx, msg in probe.received["arm/deviation"] if rx > t][-STEADY_SAMPLES:]
    return len(after) == STEADY_SAMPLES and all(
        math.dist((m.vector.x, m.vector.y, m.vector.z), (0, 0, 0)) < RESUMED_EPS for m in after
    )


def eps_trace(probe: Probe, t0: float, t1: float) -> str:
    """eps [mm] every 0.1 s of receive time in [t0, t1], for failure messages."""
    rows, next_t = [], t0
    for rx, msg in probe.received["arm/deviation"]:
        if t0 <= rx <= t1 and rx >= next_t:
            v = msg.vector
            rows.append(f"{rx - t0:.2f}s:{1e3 * math.dist((v.x, v.y, v.z), (0, 0, 0)):.2f}")
            next_t = rx + 0.1
    return " ".join(rows)


def test_each_pipeline_node_killed_and_restarted_graph_resumes_without_a_jump(tmp_path: Path) -> None:
    start_time = time.time() + 5.0
    processes = {name: start(name, start_time, tmp_path) for name in PIPELINE}
    restarts: list[tuple[str, float, float]] = []  # (node, kill time, restart time)
    try:
        with ros_context() as ctx:
            node = rclpy.node.Node("fault_probe", context=ctx)
            probe = Probe(node)
            probe.subscribe()
            executor = make_executor(ctx, node)
            assert spin_until(
                executor,
                lambda: len(probe.received["arm/deviation"]) > 20 and time.time() > start_time + 1.0,
                40,
            ), {t: len(v) for t, v in probe.received.items()}
            for name in PIPELINE:
                since = time.time()
                assert spin_until(executor, partial(tracking_steadily, probe, since), RESUME_LIMIT + 5.0), (
                    f"before killing {name}: not {STEADY_SAMPLES} arm/deviation in a row under "
                    f"{RESUMED_EPS * 1e3} mm: " + eps_trace(probe, since, time.time())
                )
                kill_time = time.time()
                processes[name].send_signal(signal.SIGKILL)
                processes[name].wait(5)
                spin_for(executor, DOWN_TIME)  # the fault under test: the node stays away this long
                restart_time = time.time()
                processes[name] = start(name, start_time, tmp_path)
                assert spin_until(executor, partial(probe.heard_after, name, restart_time), RETURN_LIMIT), (
                    f"{name} did not come back within {RETURN_LIMIT} s"
                )
                returned = probe.returned_after(name, restart_time)
                assert returned is not None
                # Not asserted here: the time it took is checked below, with the eps trace in the message.
                spin_until(executor, partial(tracking_again, probe, returned), RESUME_LIMIT)
                restarts.append((name, kill_time, restart_time))
            executor.shutdown()
            node.destroy_node()
    finally:
        codes = {name: stop(p) for name, p in processes.items()}
    logs_full = {p.stem: p.read_text(errors="replace") for p in tmp_path.glob("*.log")}
    logs = {name: text[-2000:] for name, text in logs_full.items()}
    assert codes == dict.fromkeys(PIPELINE, 0), (codes, logs)

    for topic, items in probe.received.items():
        bad = [msg for _, msg in items if not msg_is_finite(msg)]
        assert not bad, f"{topic}: {len(bad)} non-finite messages, e.g. {bad[0]}"

    resumed: dict[str, float] = {}
    for name, kill_time, restart_time in restarts:
        returned = probe.returned_after(name, restart_time)
        assert returned is not None
        resumed[name] = tracking_since(probe, returned) - returned
        assert resumed[name] <= RESUME_LIMIT, (
            f"after {name} returned: eps not under {RESUMED_EPS * 1e3} mm within {RESUME_LIMIT} s: "
            + eps_trace(probe, kill_time - 0.2, returned + 2 * RESUME_LIMIT)
            + "; first after the restart [s after the kill]: "
            + " ".join(f"{t}={(probe.first_after(t, restart_time) or 0) - kill_time:.2f}" for t in TOPICS)
        )
    print("tracking again [s after the restarted node's first message]:", resumed)

    plant_kill, plant_restart = next((k, r) for n, k, r in restarts if n == "arm_plant")
    states = probe.received["joint_states"]
    before = [s for s in states if s[0] < plant_kill]
    after = [s for s in states if s[0] > plant_restart]
    assert not joint_jumps(before), joint_jumps(before)[:5]
    assert not joint_jumps(after), joint_jumps(after)[:5]
    # The restarted plant starts at rest on a command it was given, not somewhere else. (Its first
    # states may reach the probe or not: the probe discovers the new process while it already
    # publishes. So the plant's own start-up line is read: the command it started on.)
    started = re.findall(
        r"start at rest on the first command, stamped (\d+) ns: (.*) rad", logs_full["arm_plant"]
    )
    assert len(started) == 2, started  # the first start and the restart
    stamp_ns, joints = int(started[-1][0]), dict(j.rsplit(" ", 1) for j in started[-1][1].split(", "))
    given = {stamp_to_ns(m.header.stamp): m for _, m in probe.received["ipk/joint_command"]}
    assert stamp_ns in given, f"the restarted plant started on a command the probe never saw ({stamp_ns} ns)"
    command = given[stamp_ns]
    started_at = [float(joints[name]) for name in command.name]
    assert started_at == list(command.position), (started_at, command)


@pytest.mark.parametrize("name", [*PIPELINE, "recorder"])
def test_sigterm_exits_cleanly(name: str, tmp_path: Path) -> None:
    """SIGTERM (what a process supervisor sends) gives exit status 0 like SIGINT does."""
    args = ["-p", f"output:={tmp_path / 'bag'}"] if name == "recorder" else []
    process = subprocess.Popen(
        [sys.executable, "-m", f"uvm_correction.nodes.{name}", "--ros-args", "--params-file", str(PARAMS)]
        + args,
        env=subprocess_env(),
        cwd=str(REPO_ROOT),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    wait_until_spinning(name, process)
    code = stop(process, signal.SIGTERM)
    assert code == 0, process.stderr.read().decode() if process.stderr else ""


def test_malformed_params_file_is_a_clean_start_up_error(tmp_path: Path) -> None:
    """A YAML error in --params-file: exit 2 and rcl's message with the file and line, no traceback."""
    params = tmp_path / "broken.yaml"
    params.write_text("cmt:\n  ros__parameters:\n    sensor_timeout: [0.2\n")
    result = subprocess.run(
        [sys.executable, "-m", "uvm_correction.nodes.cmt", "--ros-args", "--params-file", str(params)],
        env=subprocess_env(),
        cwd=str(REPO_ROOT),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2, result.stderr
    assert "broken.yaml" in result.stderr and "line" in result.stderr
    assert "Traceback" not in result.stderr
