"""Bad messages into every input of arm_plant, injected in-process: the table of outcomes.

:data:`FAULTS` is the table (topic, fault) -> outcome; :func:`fault_table_markdown` renders it
for the README (``.venv/bin/python test/test_faults_plant.py`` prints it), so the two stay the
same. The rows share one node on simulated time (``test_node_arm_plant.Graph``), its outputs
flowing; each row starts with a fresh warning log and no recent refusal, injects its message
between two steps, and checks the outcome, the warning naming topic, field and value, the
status, and that nothing published is NaN or Inf (every output message, checked on arrival).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from test_node_arm_plant import NAMES, NS, Q_COMMAND, QUATERNION, STEP_NS, Graph, plant_graph

from uvm_correction.core.vehicle.stamp_check import FaultLog
from uvm_correction.nodes.arm_plant import (
    COMMAND,
    INPUTS,
    TARGET,
    TRUTH_IMU,
    TRUTH_POSE,
    WARN_THROTTLE,
    ArmPlantNode,
)
from uvm_correction.ros.conversions import imu_to_msg, joint_state_to_msg

REJECTED = "rejected"
NORMALISED = "accepted, normalised"
ACCEPTED = "accepted"

COMMON_KINDS = ("NaN", "Inf", "frame id", "zero stamp", "future stamp", "out of order")
"""Faults every input is tested with."""


@dataclass(frozen=True)
class Fault:
    """One row: a faulty message on ``topic`` and what the node must do with it."""

    topic: str
    fault: str
    outcome: str
    field: str
    """The field the warning names (none when accepted silently)."""
    value: str
    """Text the warning must show for the value (or the reason, which shows it)."""
    make: Callable[[Graph, int], object]
    """The message, given the graph and the stamp a good one would have."""
    kind: str = ""
    """One of COMMON_KINDS, or empty for a fault particular to the topic."""

    @property
    def id(self) -> str:
        return re.sub(r"[^a-z0-9]+", "-", f"{self.topic} {self.fault}".lower()).strip("-")


def good(graph: Graph, topic: str, stamp_ns: int) -> object:
    return graph.good(topic, stamp_ns)


def changed(topic: str, change: Callable[[object], None]) -> Callable[[Graph, int], object]:
    def make(graph: Graph, stamp_ns: int) -> object:
        msg = good(graph, topic, stamp_ns)
        change(msg)
        return msg

    return make


def stamped(topic: str, stamp: Callable[[Graph, int], int]) -> Callable[[Graph, int], object]:
    return lambda graph, stamp_ns: good(graph, topic, stamp(graph, stamp_ns))


def command(
    names: list[str], positions: list[float], **arrays: list[float]
) -> Callable[[Graph, int], object]:
    def make(graph: Graph, stamp_ns: int) -> object:
        msg = joint_state_to_msg(stamp_ns, NAMES, Q_COMMAND)
        msg.name, msg.position = names, positions
        for name, values in arrays.items():
            setattr(msg, name, values)
        return msg

    return make


def imu(
    quaternion: np.ndarray, orientation_covariance: list[float] | None = None
) -> Callable[[Graph, int], object]:
    def make(graph: Graph, stamp_ns: int) -> object:
        force = [0.0, 0.0, 9.81]
        return imu_to_msg(stamp_ns, "body", quaternion, np.zeros(3), force, orientation_covariance)

    return make


def set_path(path: str, value: object) -> Callable[[object], None]:
    """A change setting the dotted ``path`` (``pose.position.x``, ``linear_acceleration_covariance[4]``)."""

    def change(msg: object) -> None:
        *parents, last = path.split(".")
        for part in parents:
            msg = getattr(msg, part)
        if last.endswith("]"):
            name, index = last[:-1].split("[")
            getattr(msg, name)[int(index)] = value
        else:
            setattr(msg, last, value)

    return change


def stamp_rows(topic: str) -> list[Fault]:
    """Zero, far-future and out-of-order stamps (every input)."""
    return [
        Fault(
            topic,
            "zero stamp",
            REJECTED,
            "header.stamp",
            "= 0 ns",
            stamped(topic, lambda g, t: 0),
            "zero stamp",
        ),
        Fault(
            topic,
            "stamp 2 s ahead of the clock (max_stamp_future 0.5 s)",
            REJECTED,
            "header.stamp",
            "ahead of this node's clock (limit 0.5 s)",
            stamped(topic, lambda g, t: t + 2 * NS),
            "future stamp",
        ),
        Fault(
            topic,
            "stamp older than the last one (out of order)",
            REJECTED,
            "header.stamp",
            "out of order",
            stamped(topic, lambda g, t: g.last_sent[topic] - STEP_NS),
            "out of order",
        ),
    ]


def pose_rows(topic: str) -> list[Fault]:
    """PoseStamped inputs (truth/vehicle_pose, fps/target)."""
    quaternion = np.asarray(QUATERNION if topic == TRUTH_POSE else [0.0, 0.0, 0.0, 1.0])

    def orientation(q: np.ndarray) -> Callable[[object], None]:
        def change(msg: Any) -> None:
            o = msg.pose.orientation
            o.x, o.y, o.z, o.w = (float(v) for v in q)

        return change

    return [
        Fault(topic, "NaN in pose.position.x", REJECTED, "pose.position.x", "nan",
              changed(topic, set_path("pose.position.x", math.nan)), "NaN"),
        Fault(topic, "Inf in pose.orientation.w", REJECTED, "pose.orientation.w", "inf",
              changed(topic, set_path("pose.orientation.w", math.inf)), "Inf"),
        Fault(topic, "empty frame id", REJECTED, "header.frame_id", "'' (empty, expected 'world')",
              changed(topic, set_path("header.frame_id", "")), "frame id"),
        Fault(topic, "unexpected frame id", REJECTED, "header.frame_id", "'body' (expected 'world')",
              changed(topic, set_path("header.frame_id", "body")), "frame id"),
        Fault(topic, "zero quaternion", REJECTED, "pose.orientation", "[0.0, 0.0, 0.0, 0.0]",
              changed(topic, orientation(np.zeros(4)))),
        Fault(topic, "quaternion of norm 2", REJECTED, "pose.orientation", "norm 2",
              changed(topic, orientation(2.0 * quaternion))),
        Fault(topic, "quaternion of norm 1.005", NORMALISED, "pose.orientation", "normalised to 1",
              changed(topic, orientation(1.005 * quaternion))),
        *stamp_rows(topic),
    ]  # fmt: skip


FAULTS: tuple[Fault, ...] = (
    Fault(COMMAND, "NaN in position", REJECTED, "position[1]", "nan",
          command(NAMES, [0.3, math.nan, -0.9]), "NaN"),
    Fault(COMMAND, "Inf in velocity", REJECTED, "velocity[0]", "inf",
          command(NAMES, [0.3, 0.4, -0.9], velocity=[math.inf, 0.0, 0.0]), "Inf"),
    Fault(COMMAND, "unexpected frame id", REJECTED, "header.frame_id", "'world' (expected '')",
          changed(COMMAND, set_path("header.frame_id", "world")), "frame id"),
    Fault(COMMAND, "unknown joint name", REJECTED, "name", "'elbow' is not a joint of the arm",
          command(["joint_1", "joint_2", "elbow"], [0.3, 0.4, -0.9])),
    Fault(COMMAND, "a joint missing", REJECTED, "name", "missing ['joint_3']",
          command(["joint_1", "joint_2"], [0.3, 0.4])),
    Fault(COMMAND, "a name twice", REJECTED, "name", "'joint_1' appears more than once",
          command(["joint_1", "joint_1", "joint_3"], [0.3, 0.4, -0.9])),
    Fault(COMMAND, "position length != names length", REJECTED, "position",
          "[0.3, 0.4] (2 values for 3 names)",
          command(NAMES, [0.3, 0.4])),
    Fault(COMMAND, "velocity length != names length", REJECTED, "velocity", "2 values for 3 names",
          command(NAMES, [0.3, 0.4, -0.9], velocity=[0.0, 0.0])),
    Fault(COMMAND, "no names: URDF order", ACCEPTED, "", "", command([], [0.3, 0.4, -0.9])),
    Fault(COMMAND, "names in another order", ACCEPTED, "", "",
          command(["joint_3", "joint_1", "joint_2"], [-0.9, 0.3, 0.4])),
    *stamp_rows(COMMAND),
    *pose_rows(TRUTH_POSE),
    Fault(TRUTH_IMU, "NaN in angular_velocity.y", REJECTED, "angular_velocity.y", "nan",
          changed(TRUTH_IMU, set_path("angular_velocity.y", math.nan)), "NaN"),
    Fault(TRUTH_IMU, "Inf in linear_acceleration.z", REJECTED, "linear_acceleration.z", "inf",
          changed(TRUTH_IMU, set_path("linear_acceleration.z", math.inf)), "Inf"),
    Fault(TRUTH_IMU, "NaN in a covariance", REJECTED, "linear_acceleration_covariance[4]", "nan",
          changed(TRUTH_IMU, set_path("linear_acceleration_covariance[4]", math.nan))),
    Fault(TRUTH_IMU, "empty frame id", REJECTED, "header.frame_id", "'' (empty, expected 'body')",
          changed(TRUTH_IMU, set_path("header.frame_id", "")), "frame id"),
    Fault(TRUTH_IMU, "unexpected frame id", REJECTED, "header.frame_id", "'world' (expected 'body')",
          changed(TRUTH_IMU, set_path("header.frame_id", "world")), "frame id"),
    Fault(TRUTH_IMU, "zero quaternion", REJECTED, "orientation", "zero quaternion", imu(np.zeros(4))),
    Fault(TRUTH_IMU, "quaternion of norm 2", REJECTED, "orientation", "norm 2", imu(2.0 * QUATERNION)),
    Fault(TRUTH_IMU, "quaternion of norm 1.005", NORMALISED, "orientation", "normalised to 1",
          imu(1.005 * QUATERNION)),
    Fault(TRUTH_IMU, "zero quaternion marked not provided (covariance -1)", ACCEPTED, "", "",
          imu(np.zeros(4), [-1.0, *[0.0] * 8])),
    *stamp_rows(TRUTH_IMU),
    *pose_rows(TARGET),
)  # fmt: skip


def fault_table_markdown() -> str:
    """The README table: topic, fault, outcome, test."""
    lines = ["| topic | fault | outcome | test |", "|---|---|---|---|"]
    for f in FAULTS:
        lines.append(f"| `{f.topic}` | {f.fault} | {f.outcome} | `test_fault_table[{f.id}]` |")
    return "\n".join(lines)


def sample_time(node: ArmPlantNode, topic: str) -> float:
    """The node's newest sample time of ``topic`` [s, node seconds]: what a taken message moves."""
    return {
        COMMAND: node.plant.latest_stamp,
        TRUTH_POSE: node.truth.latest_time,
        TRUTH_IMU: node.body_rates.latest_time,
        TARGET: node.desired.latest_time,
    }[topic]


@pytest.fixture
def graph() -> Iterator[Graph]:
    with plant_graph() as g:
        yield g


@pytest.fixture(scope="module")
def shared() -> Iterator[Graph]:
    """One node for the table, its outputs flowing."""
    with plant_graph() as g:
        g.advance(0.05)
        yield g


@pytest.fixture
def table_graph(shared: Graph) -> Graph:
    """The shared node with a fresh warning log and no recent refusal (each row stands alone)."""
    node = shared.node
    node.warnings = FaultLog(node.get_logger().warning, throttle=WARN_THROTTLE, keep=200)
    for stream in node.inputs.values():
        stream.last_rejected = -math.inf
    shared.step()
    shared.settle()
    assert shared.last_status().message == "tracking"
    return shared


def inject(graph: Graph, fault: Fault) -> None:
    """Publish the faulty message between two steps and wait until the node has taken it."""
    stream = graph.node.inputs[fault.topic]
    received = stream.received
    graph.publish(fault.topic, fault.make(graph, graph.now() + STEP_NS // 2))
    graph.wait_received(fault.topic, received + 1)


@pytest.mark.parametrize("fault", FAULTS, ids=[f.id for f in FAULTS])
def test_fault_table(table_graph: Graph, fault: Fault) -> None:
    graph = table_graph
    node = graph.node
    outputs = {k: len(v) for k, v in graph.received.items()}
    stream = node.inputs[fault.topic]
    rejected, before = stream.rejected, sample_time(node, fault.topic)

    inject(graph, fault)
    if fault.outcome == REJECTED:
        assert stream.rejected == rejected + 1
        assert sample_time(node, fault.topic) == before  # nothing of it was used
        lines = graph.warned(f"rejected {stream.name}: field {fault.field} ", fault.value)
        assert len(lines) == 1, list(node.warnings.recent)
    else:
        assert stream.rejected == rejected
        assert sample_time(node, fault.topic) > before
        lines = graph.warned(f"accepted {stream.name}: field {fault.field} ", fault.value)
        assert len(lines) == (1 if fault.outcome == NORMALISED else 0), list(node.warnings.recent)
        assert len(node.warnings.recent) == len(lines)

    graph.step()
    status = graph.last_status()
    if fault.outcome == REJECTED:
        assert status.level == DiagnosticStatus.WARN
        assert status.message == f"degraded: refusing bad input on {stream.name}"
    else:
        assert (status.level, status.message) == (DiagnosticStatus.OK, "tracking")
    graph.advance(0.02)  # the outputs go on, finite (checked on arrival and by plant_graph)
    for topic in ("joint_states", "arm/effector_pose", "arm/deviation"):
        assert len(graph.received[topic]) == outputs[topic] + 3, topic
    graph.assert_outputs_finite()


def test_every_input_is_tested_with_every_common_fault() -> None:
    have = {(f.topic, f.kind) for f in FAULTS}
    missing = [(topic, kind) for topic in INPUTS for kind in COMMON_KINDS if (topic, kind) not in have]
    assert missing == []
    assert len({f.id for f in FAULTS}) == len(FAULTS)
    assert all(f.field and f.value for f in FAULTS if f.outcome != ACCEPTED)


def test_warnings_are_throttled_per_topic_and_field_and_reach_the_ros_log(
    graph: Graph, capfd: pytest.CaptureFixture[str]
) -> None:
    node = graph.node
    # The log's clock steps only when the test says: on a loaded machine ten injections may take
    # longer than the throttle on the wall clock, which would let a second line through.
    now = [0.0]
    node.warnings = FaultLog(
        node.get_logger().warning, throttle=WARN_THROTTLE, keep=200, clock=lambda: now[0]
    )
    graph.advance(0.02)
    nan = next(f for f in FAULTS if f.id == "ipk-joint-command-nan-in-position")
    frame = next(f for f in FAULTS if f.id == "ipk-joint-command-unexpected-frame-id")
    for _ in range(10):
        inject(graph, nan)
    assert node.inputs[COMMAND].rejected == 10
    assert len(graph.warned("field position[1] = nan")) == 1  # one line for ten faults
    assert node.warnings.suppressed == 9
    inject(graph, frame)  # another field: not hidden by the first one's throttle
    assert len(graph.warned("field header.frame_id = 'world'")) == 1
    now[0] += WARN_THROTTLE  # the throttle has passed
    inject(graph, nan)
    lines = graph.warned("field position[1] = nan")
    assert len(lines) == 2 and lines[1].endswith("(and 9 more since the last report)")
    graph.step()
    err = capfd.readouterr().err  # rclpy's console log of this process
    for line in graph.warned("rejected"):
        assert "[WARN]" in err and line in err, line


if __name__ == "__main__":
    print(fault_table_markdown())
