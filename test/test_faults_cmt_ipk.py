"""Faults injected into cmt and ipk in-process: bad messages, stale sensors, holding, unreachable targets.

:data:`FAULT_TABLE` is the table of (node, topic, fault) -> outcome that
:func:`test_fault_is_handled` runs, one case each, and :data:`BEHAVIOURS` the
rows covered by the other tests here. :func:`fault_matrix_markdown` (one row
per fault) and :func:`fault_table_markdown` (every case with its test) print
them for the README: ``.venv/bin/python test/test_faults_cmt_ipk.py [--full]``
under ``scripts/ros_local_env.sh``, so the documented table is the tested one.

Every case checks the outcome, that a rate-limited warning naming the topic,
the field and the value was logged (through the node's
:class:`~uvm_correction.core.vehicle.stamp_check.FaultLog`, which keeps the last lines
it sent to the ROS logger; :func:`test_fault_warnings_reach_the_ros_log`
checks that they do reach it), and that no message on any output topic holds
NaN or Inf.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import (
    make_executor,
    ros_context,
    spin_for,
    spin_until,
    wait_for_publishers,
    wait_for_subscribers,
)
from sensor_msgs.msg import Imu, JointState

import uvm_correction.nodes.cmt as cmt_module
import uvm_correction.nodes.ipk as ipk_module
from uvm_correction.core.arm.closed_form import ArmModel, default_urdf_path
from uvm_correction.core.correction.transform import correct
from uvm_correction.core.rotation import matrix_from_quaternion, quaternion_from_angles
from uvm_correction.core.vehicle.sensor_sync import integrate_body_rate
from uvm_correction.core.vehicle.stamp_check import seconds_text
from uvm_correction.nodes.cmt import Cmt
from uvm_correction.nodes.ipk import Ipk
from uvm_correction.ros.conversions import (
    frame_problem,
    imu_to_msg,
    msg_is_finite,
    non_finite_problem,
    ns_to_stamp,
    orientation_check,
    stamp_to_ns,
)
from uvm_correction.ros.params import ParameterError
from uvm_correction.ros.qos import COMMAND_QOS, SENSOR_QOS, STATE_QOS

MS = 1_000_000
T0 = 1_000_000_000  # stamps start at 1 s (far behind the clock: only the future check looks at it)
MOUNT = [0.1, -0.2, 0.6]
TARGET_WORLD = np.array([0.1, 0.2, 1.0])
IPK_TARGET = np.array([0.05, 0.35, 0.95])  # body frame, well inside the reachable shell
VELOCITY_LIMIT = 3.0  # [rad/s] every joint of config/puma3.urdf
ACCELERATION_LIMIT = 20.0  # [rad/s^2] ipk's default max_joint_acceleration
SLACK = 1e-9


# ---------------------------------------------------------------------------------- the vehicle


@dataclass(frozen=True)
class Motion:
    """Linear drift and a constant body rate: the node's interpolation and extrapolation are exact."""

    position0: tuple[float, float, float] = (0.05, -0.04, 0.03)
    velocity: tuple[float, float, float] = (0.1, -0.05, 0.02)
    angles0: tuple[float, float, float] = (0.06, 0.04, 0.06)
    body_rate: tuple[float, float, float] = (0.15, -0.1, 0.3)

    def position(self, stamp_ns: int) -> np.ndarray:
        return np.array(self.position0) + np.array(self.velocity) * (stamp_ns - T0) / 1e9

    def quaternion(self, stamp_ns: int) -> np.ndarray:
        return integrate_body_rate(
            quaternion_from_angles(*self.angles0), self.body_rate, (stamp_ns - T0) / 1e9
        )

    def corrected(self, target: np.ndarray, stamp_ns: int) -> np.ndarray:
        return correct(target, self.position(stamp_ns), matrix_from_quaternion(self.quaternion(stamp_ns)))


SLOW = Motion()


def pose_msg(stamp_ns: int, frame: str, position: Any) -> PoseStamped:
    """A PoseStamped built by hand (the conversion builders refuse the faults injected here)."""
    msg = PoseStamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in position)
    msg.pose.orientation.w = 1.0
    return msg


def imu_msg(stamp_ns: int, motion: Motion = SLOW) -> Imu:
    return imu_to_msg(stamp_ns, "body", motion.quaternion(stamp_ns), motion.body_rate, [0.0, 0.0, 9.81])


def set_stamp(msg: Any, stamp_ns: int) -> None:
    msg.header.stamp = ns_to_stamp(stamp_ns)


# ---------------------------------------------------------------------------------- the fault table


@dataclass(frozen=True)
class Stamps:
    """Stamps a fault may use: the next fresh one, one older than the last accepted, the clock."""

    fresh: int
    older: int
    now: int


@dataclass(frozen=True)
class Fault:
    """One fault: how it spoils a good message (returns the value the warning must show)."""

    name: str
    description: str
    outcome: str  # "rejected" or "repaired"
    field: str  # the field the warning names
    spoil: Callable[[Any, Stamps], str]


def _pose_value(attribute: str, axis: str, value: float) -> Callable[[Any, Stamps], str]:
    def spoil(msg: Any, stamps: Stamps) -> str:
        set_stamp(msg, stamps.fresh)
        setattr(getattr(msg.pose, attribute), axis, value)
        return repr(value)

    return spoil


def _imu_value(attribute: str, axis: str, value: float) -> Callable[[Any, Stamps], str]:
    def spoil(msg: Any, stamps: Stamps) -> str:
        set_stamp(msg, stamps.fresh)
        setattr(getattr(msg, attribute), axis, value)
        return repr(value)

    return spoil


def _covariance(attribute: str, index: int, value: float) -> Callable[[Any, Stamps], str]:
    def spoil(msg: Any, stamps: Stamps) -> str:
        set_stamp(msg, stamps.fresh)
        getattr(msg, attribute)[index] = value
        return repr(value)

    return spoil


def _quaternion(
    values: tuple[float, float, float, float] | None, scale: float = 1.0
) -> Callable[[Any, Stamps], str]:
    """Set the orientation to ``values``, or scale the good one by ``scale``."""

    def spoil(msg: Any, stamps: Stamps) -> str:
        set_stamp(msg, stamps.fresh)
        o = msg.pose.orientation if isinstance(msg, PoseStamped) else msg.orientation
        q = np.array([o.x, o.y, o.z, o.w]) * scale if values is None else np.array(values)
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        return f"norm {np.linalg.norm(q):.6g}"

    return spoil


def _frame(frame: str) -> Callable[[Any, Stamps], str]:
    def spoil(msg: Any, stamps: Stamps) -> str:
        set_stamp(msg, stamps.fresh)
        msg.header.frame_id = frame
        return repr(frame)

    return spoil


def _zero_stamp(msg: Any, stamps: Stamps) -> str:
    set_stamp(msg, 0)
    return "= 0 ns"


def _future_stamp(msg: Any, stamps: Stamps) -> str:
    stamp = stamps.now + 5 * 1_000_000_000
    set_stamp(msg, stamp)
    return seconds_text(stamp)


def _older_stamp(msg: Any, stamps: Stamps) -> str:
    set_stamp(msg, stamps.older)
    return seconds_text(stamps.older)


def _stamp_faults() -> list[Fault]:
    return [
        Fault("zero_stamp", "header.stamp = 0", "rejected", "header.stamp", _zero_stamp),
        Fault(
            "future_stamp",
            "stamp 5 s ahead of the clock (limit 0.5 s)",
            "rejected",
            "header.stamp",
            _future_stamp,
        ),
        Fault(
            "old_stamp", "stamp older than the last accepted one", "rejected", "header.stamp", _older_stamp
        ),
    ]


POSE_FAULTS: tuple[Fault, ...] = (
    Fault(
        "nan_position",
        "pose.position.x = NaN",
        "rejected",
        "pose.position.x",
        _pose_value("position", "x", math.nan),
    ),
    Fault(
        "inf_position",
        "pose.position.z = +Inf",
        "rejected",
        "pose.position.z",
        _pose_value("position", "z", math.inf),
    ),
    Fault(
        "nan_orientation",
        "pose.orientation.y = NaN",
        "rejected",
        "pose.orientation.y",
        _pose_value("orientation", "y", math.nan),
    ),
    Fault(
        "zero_quaternion",
        "orientation (0, 0, 0, 0)",
        "rejected",
        "pose.orientation",
        _quaternion((0.0, 0.0, 0.0, 0.0)),
    ),
    Fault(
        "non_unit_quaternion",
        "orientation norm 1.5",
        "rejected",
        "pose.orientation",
        _quaternion((0.0, 0.0, 0.0, 1.5)),
    ),
    Fault(
        "near_unit_quaternion",
        "orientation norm 1.004: normalised",
        "repaired",
        "pose.orientation",
        _quaternion((0.0, 0.0, 0.0, 1.004)),
    ),
    Fault("empty_frame", "header.frame_id = ''", "rejected", "header.frame_id", _frame("")),
    Fault("wrong_frame", "header.frame_id = 'map'", "rejected", "header.frame_id", _frame("map")),
    *_stamp_faults(),
)

IMU_FAULTS: tuple[Fault, ...] = (
    Fault(
        "nan_orientation",
        "orientation.x = NaN",
        "rejected",
        "orientation.x",
        _imu_value("orientation", "x", math.nan),
    ),
    Fault(
        "inf_angular_velocity",
        "angular_velocity.z = +Inf",
        "rejected",
        "angular_velocity.z",
        _imu_value("angular_velocity", "z", math.inf),
    ),
    Fault(
        "nan_linear_acceleration",
        "linear_acceleration.x = NaN (a field cmt does not use)",
        "rejected",
        "linear_acceleration.x",
        _imu_value("linear_acceleration", "x", math.nan),
    ),
    Fault(
        "nan_covariance",
        "angular_velocity_covariance[4] = NaN",
        "rejected",
        "angular_velocity_covariance[4]",
        _covariance("angular_velocity_covariance", 4, math.nan),
    ),
    Fault(
        "zero_quaternion",
        "orientation (0, 0, 0, 0)",
        "rejected",
        "orientation",
        _quaternion((0.0, 0.0, 0.0, 0.0)),
    ),
    Fault(
        "non_unit_quaternion",
        "orientation scaled to norm 1.5",
        "rejected",
        "orientation",
        _quaternion(None, 1.5),
    ),
    Fault(
        "near_unit_quaternion",
        "orientation scaled to norm 1.004: normalised and used",
        "repaired",
        "orientation",
        _quaternion(None, 1.004),
    ),
    Fault(
        "orientation_not_provided",
        "orientation_covariance[0] = -1",
        "rejected",
        "orientation_covariance[0]",
        _covariance("orientation_covariance", 0, -1.0),
    ),
    Fault("empty_frame", "header.frame_id = ''", "rejected", "header.frame_id", _frame("")),
    Fault("wrong_frame", "header.frame_id = 'world'", "rejected", "header.frame_id", _frame("world")),
    *_stamp_faults(),
)

INPUTS: tuple[tuple[str, str, tuple[Fault, ...]], ...] = (
    ("cmt", "fps/target", POSE_FAULTS),
    ("cmt", "nav/pose", POSE_FAULTS),
    ("cmt", "gyro/imu", IMU_FAULTS),
    ("ipk", "cmt/target", POSE_FAULTS),
)

FAULT_KINDS = {
    "nan_position": "NaN in the position",
    "inf_position": "Inf in the position",
    "nan_orientation": "NaN in the orientation",
    "inf_angular_velocity": "Inf in the body rate",
    "nan_linear_acceleration": "NaN in an unused field (linear acceleration)",
    "nan_covariance": "NaN in a covariance",
    "zero_quaternion": "zero quaternion",
    "non_unit_quaternion": "quaternion norm 1.5",
    "near_unit_quaternion": "quaternion norm 1.004",
    "orientation_not_provided": "orientation covariance -1 (not provided)",
    "empty_frame": "empty frame id",
    "wrong_frame": "unexpected frame id",
    "zero_stamp": "stamp zero",
    "future_stamp": "stamp 5 s in the future (limit max_stamp_future = 0.5 s)",
    "old_stamp": "stamp older than the last accepted one",
}
"""Every fault of the table, as the README's one-row-per-fault table names it."""

OUTCOMES = {
    "rejected": "dropped, throttled warning naming topic, field and value; status at least WARN for 1 s",
    "repaired": "normalised and used, throttled warning naming topic, field and value",
}


@dataclass(frozen=True)
class FaultCase:
    """One row of the fault table."""

    node: str
    topic: str
    fault: Fault

    @property
    def id(self) -> str:
        return f"{self.node}-{self.topic}-{self.fault.name}"

    @property
    def test(self) -> str:
        return f"test_fault_is_handled[{self.id}]"


FAULT_TABLE: tuple[FaultCase, ...] = tuple(
    FaultCase(node, topic, fault) for node, topic, faults in INPUTS for fault in faults
)


@dataclass(frozen=True)
class Behaviour:
    """A row of the table covered by a dedicated test of this module."""

    node: str
    topic: str
    fault: str
    outcome: str
    test: str


BEHAVIOURS: tuple[Behaviour, ...] = (
    Behaviour(
        "cmt",
        "nav/pose",
        "stopped for 0.5 s (older than sensor_timeout) while the vehicle moves",
        "no cmt/target for targets it cannot back with data; status STALE naming nav/pose",
        "test_nav_gap_then_resume",
    ),
    Behaviour(
        "ipk",
        "cmt/target",
        "no target for longer than target_timeout",
        "status STALE holding; no command published or repeated",
        "test_nav_gap_then_resume",
    ),
    Behaviour(
        "ipk",
        "cmt/target",
        "fresh targets after the gap",
        "starts from rest; joint rates within velocity and acceleration limits",
        "test_nav_gap_then_resume",
    ),
    Behaviour(
        "ipk",
        "cmt/target",
        "target far outside the workspace, path that jumps",
        "nearest reachable configuration, warning with miss distance; position, velocity, acceleration "
        "limits kept",
        "test_unreachable_target_and_jumping_path_keep_every_limit",
    ),
    Behaviour(
        "cmt",
        "gyro/imu",
        "stopped (older than sensor_timeout)",
        "no cmt/target; status STALE naming gyro/imu",
        "test_cmt_status_levels",
    ),
    Behaviour(
        "cmt",
        "-",
        "status levels",
        "STALE waiting, OK, WARN degraded, STALE stale sensor",
        "test_cmt_status_levels",
    ),
    Behaviour(
        "ipk",
        "-",
        "status levels",
        "STALE waiting, OK, WARN degraded, STALE holding",
        "test_ipk_status_levels",
    ),
    Behaviour(
        "cmt",
        "parameters",
        "sensor_timeout, max_stamp_future out of range at run time",
        "refused, old value kept and in force",
        "test_invalid_runtime_parameters_are_refused",
    ),
    Behaviour(
        "ipk",
        "parameters",
        "target_timeout, max_stamp_future out of range, read-only limit_velocity",
        "refused, old value kept and in force",
        "test_invalid_runtime_parameters_are_refused",
    ),
)


def fault_table_markdown() -> str:
    """The README's fault table: every tested (node, topic, fault) with its outcome and test."""
    lines = ["| node | topic | fault | outcome | test |", "|---|---|---|---|---|"]
    for case in FAULT_TABLE:
        outcome = f"{case.fault.outcome}: {OUTCOMES[case.fault.outcome]}"
        lines.append(
            f"| {case.node} | `{case.topic}` | {case.fault.description} | {outcome} | `{case.test}` |"
        )
    for row in BEHAVIOURS:
        lines.append(f"| {row.node} | `{row.topic}` | {row.fault} | {row.outcome} | `{row.test}` |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------- rigs


@dataclass
class Rig:
    """cmt and/or ipk with a probe in one private context; the probe records every output."""

    executor: Any
    probe: Node
    cmt: Cmt | None
    ipk: Ipk | None
    publishers: dict[str, Any]
    received: dict[str, list[Any]] = field(default_factory=dict)

    def statuses(self, name: str) -> list[DiagnosticStatus]:
        return [s for array in self.received["status"] for s in array.status if s.name == name]

    def _handled(self) -> tuple[Any, ...]:
        state: list[Any] = []
        if self.cmt is not None:
            sync = self.cmt.sync
            state += [
                sum(self.cmt.counts.values()),
                sync.newest_position_stamp_ns,
                sync.newest_attitude_stamp_ns,
                self.cmt.estimator.version,
            ]
        if self.ipk is not None:
            state.append(self.ipk.counts["targets"])
        return tuple(state)

    def send(self, topic: str, msg: Any) -> None:
        """Publish on ``topic`` and spin until the node under test has handled the message."""
        before = self._handled()
        self.publishers[topic].publish(msg)
        assert spin_until(self.executor, lambda: self._handled() != before, timeout=5.0), (
            f"the node under test to handle the message on {topic}"
        )

    def wait(self, topic: str, count: int, timeout: float = 5.0) -> bool:
        """Spin until ``count`` messages on ``topic`` arrived; fails naming them after ``timeout`` [s]."""
        assert spin_until(self.executor, lambda: len(self.received[topic]) >= count, timeout), (
            f"{count} messages on {topic}; got {len(self.received[topic])}"
        )
        return True

    def assert_all_finite(self) -> None:
        """No message on any output topic holds NaN or Inf."""
        for topic, messages in self.received.items():
            for msg in messages:
                assert msg_is_finite(msg), f"non-finite message on {topic}: {msg}"


@contextmanager
def rig(*, cmt: dict[str, Any] | None = None, ipk: dict[str, Any] | None = None) -> Iterator[Rig]:
    """Start the nodes given (with their parameter overrides) and a probe; shut all down on exit."""
    with ros_context() as ctx:
        nodes: list[Node] = []
        cmt_node = ipk_node = None
        if cmt is not None:
            # The input checks are the same in both vehicle_state modes; the raw pairing makes the
            # outputs exact, so each case can check them to 1e-9.
            cmt = {"vehicle_state": "interpolate", **cmt}
            cmt_node = Cmt(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in cmt.items()])
            nodes.append(cmt_node)
        if ipk is not None:
            ipk_node = Ipk(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in ipk.items()])
            nodes.append(ipk_node)
        probe = Node("probe", context=ctx)
        publishers: dict[str, Any] = {}
        outputs: dict[str, tuple[type, Any]] = {"status": (DiagnosticArray, STATE_QOS)}
        if cmt_node is not None:
            publishers["fps/target"] = probe.create_publisher(PoseStamped, "fps/target", SENSOR_QOS)
            publishers["nav/pose"] = probe.create_publisher(PoseStamped, "nav/pose", SENSOR_QOS)
            publishers["gyro/imu"] = probe.create_publisher(Imu, "gyro/imu", SENSOR_QOS)
            outputs["cmt/target"] = (PoseStamped, COMMAND_QOS)
        if ipk_node is not None:
            if cmt_node is None:
                publishers["cmt/target"] = probe.create_publisher(PoseStamped, "cmt/target", COMMAND_QOS)
            outputs["ipk/joint_command"] = (JointState, COMMAND_QOS)
        received: dict[str, list[Any]] = {topic: [] for topic in outputs}
        subscriptions = {
            topic: probe.create_subscription(msg_type, topic, received[topic].append, qos)
            for topic, (msg_type, qos) in outputs.items()
        }
        executor = make_executor(ctx, *nodes, probe)
        try:
            assert wait_for_subscribers(executor, list(publishers.values()))
            assert wait_for_publishers(executor, [subscriptions["status"]], count=len(nodes))
            assert wait_for_publishers(executor, [s for t, s in subscriptions.items() if t != "status"])
            yield Rig(executor, probe, cmt_node, ipk_node, publishers, received)
        finally:
            executor.shutdown()
            for node in (*nodes, probe):
                node.destroy_node()


def _position(msg: PoseStamped) -> np.ndarray:
    return np.array([msg.pose.position.x, msg.pose.position.y, msg.pose.position.z])


def _now_ns() -> int:
    return time.time_ns()


# ---------------------------------------------------------------------------------- the table test


def _good_message(case: FaultCase, stamp: int) -> Any:
    if case.topic == "fps/target":
        return pose_msg(stamp, "world", TARGET_WORLD)
    if case.topic == "nav/pose":
        return pose_msg(stamp, "world", SLOW.position(stamp))
    if case.topic == "gyro/imu":
        return imu_msg(stamp)
    return pose_msg(stamp, "body", IPK_TARGET)


def _run_cmt_case(r: Rig, case: FaultCase) -> None:
    assert r.cmt is not None
    for k in range(6):  # measurements at 1.00 ... 1.05 s
        r.send("nav/pose", pose_msg(T0 + 10 * MS * k, "world", SLOW.position(T0 + 10 * MS * k)))
        r.send("gyro/imu", imu_msg(T0 + 10 * MS * k))
    r.send("fps/target", pose_msg(T0 + 20 * MS, "world", TARGET_WORLD))
    assert r.wait("cmt/target", 1)
    topic_name = f"/{case.topic}"
    check = r.cmt.stamp_checks[topic_name]
    assert check.last_ns is not None
    injected: list[int] = []
    values: list[str] = []
    lines_before = len(r.cmt.faults.recent)
    for fresh in (T0 + 60 * MS, T0 + 70 * MS):  # the same fault twice: the second warning is throttled
        stamps = Stamps(fresh=fresh, older=check.last_ns - 15 * MS, now=_now_ns())
        msg = _good_message(case, fresh)
        values.append(case.fault.spoil(msg, stamps))
        r.send(case.topic, msg)
        injected.append(stamp_to_ns(msg.header.stamp))
    _check_warning(r.cmt, topic_name, case, values[0], lines_before)
    counts = r.cmt.counts
    if case.fault.outcome == "rejected":
        assert counts["rejected input"] == 2 and counts["repaired input"] == 0
        if case.topic == "nav/pose":
            assert r.cmt.sync.newest_position_stamp_ns == T0 + 50 * MS
        if case.topic == "gyro/imu":
            assert r.cmt.sync.newest_attitude_stamp_ns == T0 + 50 * MS
    else:
        assert counts["repaired input"] == 2 and counts["rejected input"] == 0
        if case.topic == "nav/pose":
            assert r.cmt.sync.newest_position_stamp_ns == T0 + 70 * MS
        if case.topic == "gyro/imu":
            assert r.cmt.sync.newest_attitude_stamp_ns == T0 + 70 * MS
    # A good target after the fault: corrected with the good data only.
    sentinel = T0 + 80 * MS
    r.send("fps/target", pose_msg(sentinel, "world", TARGET_WORLD))
    expected_outputs = 2 + (2 if case.topic == "fps/target" and case.fault.outcome == "repaired" else 0)
    assert r.wait("cmt/target", expected_outputs)
    # 20 ms more, many in-process deliveries: an injected target passed on would show in the count.
    spin_for(r.executor, 0.02)
    outputs = r.received["cmt/target"]
    assert len(outputs) == expected_outputs, [stamp_to_ns(m.header.stamp) for m in outputs]
    assert stamp_to_ns(outputs[-1].header.stamp) == sentinel
    np.testing.assert_allclose(
        _position(outputs[-1]), SLOW.corrected(TARGET_WORLD, sentinel), rtol=0, atol=1e-9
    )
    if case.fault.outcome == "rejected":
        assert not any(stamp_to_ns(m.header.stamp) in injected for m in outputs)
        status = _wait_status(r, "cmt", lambda s: s.level == DiagnosticStatus.WARN)
        assert topic_name in status.message and "rejected input" in status.message


def _run_ipk_case(r: Rig, case: FaultCase) -> None:
    assert r.ipk is not None
    for k in range(2):
        r.send("cmt/target", pose_msg(T0 + 10 * MS * k, "body", IPK_TARGET))
    assert r.wait("ipk/joint_command", 2)
    topic_name = r.ipk.topic
    lines_before = len(r.ipk.faults.recent)
    injected: list[int] = []
    values: list[str] = []
    for fresh in (T0 + 20 * MS, T0 + 30 * MS):
        last = r.ipk.stamp_check.last_ns
        assert last is not None
        msg = _good_message(case, fresh)
        values.append(case.fault.spoil(msg, Stamps(fresh=fresh, older=last - 5 * MS, now=_now_ns())))
        r.send("cmt/target", msg)
        injected.append(stamp_to_ns(msg.header.stamp))
    _check_warning(r.ipk, topic_name, case, values[0], lines_before)
    repaired = case.fault.outcome == "repaired"
    assert r.ipk.counts["dropped"] == (0 if repaired else 2)
    assert r.ipk.counts["repaired"] == (2 if repaired else 0)
    sentinel = T0 + 40 * MS
    r.send("cmt/target", pose_msg(sentinel, "body", IPK_TARGET))
    expected = 3 + (2 if repaired else 0)
    assert r.wait("ipk/joint_command", expected)
    # 20 ms more, many in-process deliveries: an injected target answered would show in the count.
    spin_for(r.executor, 0.02)
    commands = r.received["ipk/joint_command"]
    assert len(commands) == expected
    assert stamp_to_ns(commands[-1].header.stamp) == sentinel
    if not repaired:
        assert not any(stamp_to_ns(c.header.stamp) in injected for c in commands)
        status = _wait_status(r, "ipk", lambda s: s.level == DiagnosticStatus.WARN)
        assert "rejected input" in status.message
    for c in commands:  # the same target throughout: the same command
        np.testing.assert_allclose(c.position, commands[0].position, rtol=0, atol=1e-12)


def _check_warning(node: Cmt | Ipk, topic_name: str, case: FaultCase, value: str, lines_before: int) -> None:
    """One warning for the two faults (rate limited), naming topic, field and value."""
    new = list(node.faults.recent)[lines_before:]
    mine = [line for line in new if line.startswith(topic_name) and case.fault.field in line]
    assert len(mine) == 1, new
    assert value in mine[0], (value, mine[0])
    assert ("normalised" in mine[0]) == (case.fault.outcome == "repaired"), mine[0]


def _wait_status(r: Rig, name: str, predicate: Callable[[DiagnosticStatus], bool]) -> DiagnosticStatus:
    assert spin_until(r.executor, lambda: bool(r.statuses(name)) and predicate(r.statuses(name)[-1]), 5.0), (
        f"a {name} status matching the test; the last: {r.statuses(name)[-1:]}"
    )
    return r.statuses(name)[-1]


@pytest.mark.parametrize("case", FAULT_TABLE, ids=[c.id for c in FAULT_TABLE])
def test_fault_is_handled(case: FaultCase) -> None:
    with rig(**{case.node: {}}) as r:
        if case.node == "cmt":
            _run_cmt_case(r, case)
        else:
            _run_ipk_case(r, case)
        r.assert_all_finite()


def test_fault_table_covers_every_input_and_names_existing_tests() -> None:
    module = sys.modules[__name__]
    for node, topic, faults in INPUTS:
        names = {c.fault.name for c in FAULT_TABLE if (c.node, c.topic) == (node, topic)}
        assert names == {f.name for f in faults}
        assert {"zero_stamp", "future_stamp", "old_stamp", "empty_frame", "wrong_frame"} <= names
        assert {"zero_quaternion", "non_unit_quaternion", "near_unit_quaternion"} <= names
    assert {(n, t) for n, t, _ in INPUTS} == {
        ("cmt", "fps/target"),
        ("cmt", "nav/pose"),
        ("cmt", "gyro/imu"),
        ("ipk", "cmt/target"),
    }
    for row in BEHAVIOURS:
        assert callable(getattr(module, row.test, None)), row.test
    table = fault_table_markdown()
    assert table.count("\n") == 1 + len(FAULT_TABLE) + len(BEHAVIOURS)
    assert {c.fault.name for c in FAULT_TABLE} == set(FAULT_KINDS)
    matrix = fault_matrix_markdown()
    assert matrix.count("rejected") + matrix.count("repaired") == len(FAULT_TABLE)


# ---------------------------------------------------------------------------------- the check helpers


def test_message_checks_name_field_and_value() -> None:
    msg = pose_msg(T0, "world", (0.1, math.inf, 0.3))
    problem = non_finite_problem(msg)
    assert problem is not None and problem.field == "pose.position.y" and problem.value == "inf"
    assert problem.text("/nav/pose") == "/nav/pose: field pose.position.y = inf (not finite)"
    imu = imu_msg(T0)
    assert non_finite_problem(imu) is None
    imu.linear_acceleration_covariance[7] = math.nan
    found = non_finite_problem(imu)
    assert found is not None and found.field == "linear_acceleration_covariance[7]"
    assert frame_problem("body", "body") is None
    empty = frame_problem("", "body")
    assert empty is not None and "empty" in empty.reason and empty.value == "''"
    wrong = frame_problem("map", "world")
    assert wrong is not None and wrong.value == "'map'" and "'world'" in wrong.reason
    exact = orientation_check([0.0, 0.0, 0.0, 1.0])
    assert exact.problem is None and exact.quaternion is not None
    near = orientation_check([0.0, 0.0, 0.6, 0.8 * 1.005])
    assert near.quaternion is not None and near.problem is not None
    assert math.isclose(float(np.linalg.norm(near.quaternion)), 1.0, abs_tol=1e-15)
    for bad in ([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.02], [math.nan, 0.0, 0.0, 1.0]):
        refused = orientation_check(bad)
        assert refused.quaternion is None and refused.problem is not None


def test_fault_warnings_reach_the_ros_log(capfd: pytest.CaptureFixture[str]) -> None:
    """The lines the FaultLog keeps are the ones the node's ROS logger wrote (stderr of this process)."""
    with rig(ipk={}) as r:
        assert r.ipk is not None
        msg = pose_msg(T0, "body", IPK_TARGET)
        msg.pose.position.x = math.nan
        r.send("cmt/target", msg)
        line = r.ipk.faults.recent[-1]
    err = capfd.readouterr().err
    assert line in err and "[WARN]" in err and "[ipk]" in err


# ---------------------------------------------------------------------------------- stale sensors, holding


FAST = Motion(velocity=(0.2, -0.15, 0.05), body_rate=(0.05, -0.03, 0.3))
"""A vehicle that moves far enough during the gap for the fresh solution to be out of one step's reach."""

STEP = 10 * MS


def _rates(commands: list[JointState]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stamps [s], positions and per-interval velocities of a command sequence."""
    t = np.array([stamp_to_ns(c.header.stamp) / 1e9 for c in commands])
    q = np.array([list(c.position) for c in commands])
    v = np.diff(q, axis=0) / np.diff(t)[:, None]
    return t, q, v


def _assert_within_limits(commands: list[JointState], arm: ArmModel) -> None:
    """Position, velocity and acceleration limits over a run of commands at regular stamps."""
    t, q, v = _rates(commands)
    assert np.all(q >= arm.limits.lower - SLACK) and np.all(q <= arm.limits.upper + SLACK)
    assert np.max(np.abs(v)) <= VELOCITY_LIMIT * (1 + 1e-9), np.max(np.abs(v))
    h = np.diff(t)
    a = np.diff(v, axis=0) / (0.5 * (h[1:] + h[:-1]))[:, None]
    assert np.max(np.abs(a)) <= ACCELERATION_LIMIT * (1 + 1e-6), np.max(np.abs(a))


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel.from_urdf(default_urdf_path(), MOUNT)


def test_nav_gap_then_resume(arm: ArmModel) -> None:
    """Nav stops for 0.5 s while the vehicle moves: cmt publishes nothing unbacked, ipk holds, then ramps."""
    with rig(cmt={}, ipk={}) as r:
        assert r.cmt is not None and r.ipk is not None
        cmt, ipk = r.cmt, r.ipk

        def step(stamp: int, nav: bool) -> None:
            if nav:
                r.send("nav/pose", pose_msg(stamp, "world", FAST.position(stamp)))
            r.send("gyro/imu", imu_msg(stamp, FAST))
            before = cmt.counts["published"]
            r.send("fps/target", pose_msg(stamp, "world", TARGET_WORLD))
            if cmt.counts["published"] > before:
                assert r.wait("ipk/joint_command", cmt.counts["published"])

        stamps = [T0 + STEP * k for k in range(150)]
        before_gap, gap, after_gap = stamps[:40], stamps[40:90], stamps[90:]
        for stamp in before_gap:
            step(stamp, nav=True)
        last_nav = before_gap[-1]
        published_before = len(r.received["cmt/target"])
        commands_before = len(r.received["ipk/joint_command"])
        wall_gap_start = time.monotonic()
        for stamp in gap:
            step(stamp, nav=False)
        # Hold the gap for more than ipk's target_timeout on the wall clock too.
        assert spin_until(r.executor, lambda: ipk.holding, timeout=5.0), "ipk to hold past its target_timeout"
        assert time.monotonic() - wall_gap_start > r.ipk.target_timeout
        holding = _wait_status(r, "ipk", lambda s: s.level == DiagnosticStatus.STALE)
        assert holding.message.startswith("holding") and "cmt/target" in holding.message
        assert any("holding" in line for line in r.ipk.faults.recent)
        # cmt says why: first past the extrapolation bound (WARN), then past sensor_timeout (STALE).
        levels = [(s.level, s.message) for s in r.statuses("cmt") if "/nav/pose" in s.message]
        warn = [i for i, (lvl, m) in enumerate(levels) if lvl == DiagnosticStatus.WARN and "not usable" in m]
        stale = [i for i, (lvl, m) in enumerate(levels) if lvl == DiagnosticStatus.STALE and "stale" in m]
        assert warn and stale and warn[0] < stale[0], levels
        assert "gyro/imu" not in levels[stale[-1]][1] and "not correcting" in levels[stale[-1]][1]
        # During the gap cmt published only what extrapolation within max_extrapolation backs ...
        in_gap = [stamp_to_ns(m.header.stamp) for m in r.received["cmt/target"][published_before:]]
        bound = last_nav + round(r.cmt.sync.max_extrapolation * 1e9)
        assert in_gap and max(in_gap) <= bound
        assert r.cmt.counts["not corrected"] == len(gap) - len(in_gap)
        # ... and ipk one command per target, none repeated while holding.
        gap_commands = r.received["ipk/joint_command"][commands_before:]
        assert [stamp_to_ns(c.header.stamp) for c in gap_commands] == in_gap
        held = len(r.received["ipk/joint_command"])
        # 0.1 s, ten target periods (STEP): a holding ipk repeats no command in it.
        spin_for(r.executor, 0.1)
        assert len(r.received["ipk/joint_command"]) == held

        resumed_at = len(r.received["ipk/joint_command"])
        for stamp in after_gap:
            step(stamp, nav=True)
        commands = r.received["ipk/joint_command"]
        assert len(commands) == resumed_at + len(after_gap)
        assert r.ipk.counts["resumed from rest"] == 1
        # The first fresh command starts from rest: one step of a_max h^2 at most.
        last_held = np.array(commands[resumed_at - 1].position)
        first = np.array(commands[resumed_at].position)
        assert np.max(np.abs(first - last_held)) <= ACCELERATION_LIMIT * 0.01**2 * (1 + 1e-9)
        # The jump the fresh data asked for was far bigger than the limits allow in one step.
        fresh_solution = arm.inverse(_position(r.received["cmt/target"][-len(after_gap)]), last_held)
        assert np.max(np.abs(fresh_solution - last_held)) > VELOCITY_LIMIT * 0.01 * 5
        # Velocity from rest, then within the velocity and acceleration limits throughout.
        _assert_within_limits(commands[resumed_at:], arm)
        # After catching up, the commands are the solutions again.
        final = arm.inverse(_position(r.received["cmt/target"][-1]), np.array(commands[-1].position))
        np.testing.assert_allclose(commands[-1].position, final, rtol=0, atol=1e-9)
        _wait_status(r, "ipk", lambda s: s.level == DiagnosticStatus.OK)
        _wait_status(r, "cmt", lambda s: s.level == DiagnosticStatus.OK)
        stamps_out = [stamp_to_ns(c.header.stamp) for c in commands]
        assert stamps_out == sorted(set(stamps_out))  # never a repeated command
        r.assert_all_finite()


# ---------------------------------------------------------------------------------- unreachable targets


def test_unreachable_target_and_jumping_path_keep_every_limit(arm: ArmModel) -> None:
    near = arm.forward(np.array([0.2, 0.4, -0.9]))
    jumped = arm.forward(np.array([-1.2, 1.0, -1.6]))
    far = arm.shoulder_position + np.array([0.0, 3.0, 0.0])
    path = [near] * 5 + [far] * 10 + [near] * 30 + [jumped] * 100
    with rig(ipk={}) as r:
        assert r.ipk is not None
        for k, target in enumerate(path):
            r.send("cmt/target", pose_msg(T0 + STEP * k, "body", target))
        assert r.wait("ipk/joint_command", len(path))
        commands = r.received["ipk/joint_command"]
        _assert_within_limits(commands, arm)
        # The unreachable stretch: a warning naming the target and the miss distance.
        expected_miss = 3.0 - arm.outer_radius
        lines = [line for line in r.ipk.faults.recent if "unreachable" in line]
        assert len(lines) == 1 and "/cmt/target: field pose.position" in lines[0]
        assert f"miss distance {expected_miss:.4g} m" in lines[0]
        assert r.ipk.counts["unreachable"] == 10
        assert any("rate limited" in line for line in r.ipk.faults.recent)
        # The nearest reachable configuration was approached within the limits.
        nearest, miss = arm.inverse_nearest(far, np.array(commands[4].position))
        assert math.isclose(miss, expected_miss, abs_tol=1e-9)
        # Every command was finite and the last one reaches the jumped-to target.
        np.testing.assert_allclose(arm.forward(np.array(commands[-1].position)), jumped, atol=1e-9)
        r.assert_all_finite()
    assert np.all(np.isfinite(nearest))


# ---------------------------------------------------------------------------------- status levels


def test_cmt_status_levels(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cmt_module, "FAULT_WINDOW", 0.15)
    with rig(cmt={"sensor_timeout": 0.1}) as r:
        assert r.cmt is not None
        _wait_status(r, "cmt", lambda s: s.level == DiagnosticStatus.STALE and "waiting" in s.message)
        for k in range(5):
            r.send("nav/pose", pose_msg(T0 + STEP * k, "world", SLOW.position(T0 + STEP * k)))
            r.send("gyro/imu", imu_msg(T0 + STEP * k))
        r.send("fps/target", pose_msg(T0 + 30 * MS, "world", TARGET_WORLD))
        ok = _wait_status(r, "cmt", lambda s: s.level == DiagnosticStatus.OK)
        assert ok.message == "correcting"
        r.send("nav/pose", pose_msg(T0 + 50 * MS, "map", SLOW.position(T0 + 50 * MS)))
        warn = _wait_status(r, "cmt", lambda s: s.level == DiagnosticStatus.WARN)
        assert warn.message.startswith("correcting") and "/nav/pose" in warn.message
        # The degradation expires once the window passes without refusals.
        _wait_status(r, "cmt", lambda s: s.level == DiagnosticStatus.OK)
        # Gyro goes quiet (older than sensor_timeout), nav carries on.
        for k in range(5, 30):
            r.send("nav/pose", pose_msg(T0 + STEP * k, "world", SLOW.position(T0 + STEP * k)))
        assert r.wait("cmt/target", 1)
        r.send("fps/target", pose_msg(T0 + 290 * MS, "world", TARGET_WORLD))
        stale = _wait_status(r, "cmt", lambda s: s.level == DiagnosticStatus.STALE)
        assert "/gyro/imu" in stale.message and "/nav/pose" not in stale.message
        values = {kv.key: kv.value for kv in stale.values}
        assert values["/gyro/imu age at last target"] == "0.2500 s"
        assert len(r.received["cmt/target"]) == 1
        assert any("/gyro/imu (age 0.250 s)" in line for line in r.cmt.faults.recent)
        r.assert_all_finite()


def test_ipk_status_levels(arm: ArmModel, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(ipk_module, "FAULT_WINDOW", 0.15)
    with rig(ipk={"target_timeout": 0.3}) as r:
        assert r.ipk is not None
        _wait_status(r, "ipk", lambda s: s.level == DiagnosticStatus.STALE and "waiting" in s.message)
        r.send("cmt/target", pose_msg(T0, "body", IPK_TARGET))
        assert _wait_status(r, "ipk", lambda s: s.level == DiagnosticStatus.OK).message == "solving"
        far = arm.shoulder_position + np.array([0.0, 0.0, 2.0])
        r.send("cmt/target", pose_msg(T0 + STEP, "body", far))
        unreachable = _wait_status(r, "ipk", lambda s: s.level == DiagnosticStatus.WARN)
        assert "unreachable" in unreachable.message
        r.send("cmt/target", pose_msg(T0 + 2 * STEP, "world", IPK_TARGET))
        rejected = _wait_status(r, "ipk", lambda s: "rejected input" in s.message)
        assert rejected.level == DiagnosticStatus.WARN
        holding = _wait_status(r, "ipk", lambda s: s.level == DiagnosticStatus.STALE)
        assert holding.message.startswith("holding")
        assert r.ipk.counts["holds"] >= 1
        # A distant target after the hold: rate limited from rest first, then solving.
        elsewhere = arm.forward(np.array([-1.0, 0.8, -1.5]))
        for k in range(100):
            r.send("cmt/target", pose_msg(T0 + 1_000 * MS + k * STEP, "body", elsewhere))
            if k == 0:
                limited = _wait_status(r, "ipk", lambda s: s.level == DiagnosticStatus.WARN)
                assert "joint rates limited" in limited.message
        assert r.ipk.counts["resumed from rest"] == 1
        assert _wait_status(r, "ipk", lambda s: s.level == DiagnosticStatus.OK).message == "solving"
        r.assert_all_finite()


# ---------------------------------------------------------------------------------- parameters


def test_invalid_runtime_parameters_are_refused() -> None:
    with rig(cmt={}, ipk={}) as r:
        assert r.cmt is not None and r.ipk is not None
        for value in (-1.0, 0.0, math.nan, 11.0):
            result = r.cmt.set_parameters([Parameter("sensor_timeout", value=value)])[0]
            assert not result.successful and "sensor_timeout" in result.reason
        assert r.cmt.get_parameter("sensor_timeout").value == 0.2 and r.cmt.sync.timeout == 0.2
        refused = r.cmt.set_parameters([Parameter("max_stamp_future", value=0.0)])[0]
        assert not refused.successful
        assert all(c.max_future == 0.5 for c in r.cmt.stamp_checks.values())
        assert r.cmt.set_parameters([Parameter("sensor_timeout", value=0.3)])[0].successful
        assert r.cmt.sync.timeout == 0.3

        for value in (0.0, -0.5, 20.0):
            result = r.ipk.set_parameters([Parameter("target_timeout", value=value)])[0]
            assert not result.successful and "target_timeout" in result.reason
        assert r.ipk.get_parameter("target_timeout").value == 0.25
        assert r.ipk.target_timeout == 0.25 and r.ipk.stage.hold_timeout == 0.25
        assert not r.ipk.set_parameters([Parameter("limit_velocity", value=False)])[0].successful
        assert r.ipk.stage.limit_velocity
        assert not r.ipk.set_parameters([Parameter("max_stamp_future", value=-1.0)])[0].successful
        assert r.ipk.stamp_check.max_future == 0.5
        assert r.ipk.set_parameters([Parameter("target_timeout", value=0.5)])[0].successful
        assert r.ipk.stage.hold_timeout == 0.5


def test_wrong_number_of_acceleration_limits_is_a_parameter_error() -> None:
    with ros_context() as ctx, pytest.raises(ParameterError, match="max_joint_acceleration"):
        Ipk(context=ctx, parameter_overrides=[Parameter("max_joint_acceleration", value=[10.0, 20.0])])


def fault_matrix_markdown() -> str:
    """The fault table folded for the README: one row per fault, one column per input."""
    columns = [f"{node} `{topic}`" for node, topic, _ in INPUTS]
    lines = [f"| fault | {' | '.join(columns)} |", "|---|" + "---|" * len(columns)]
    for name, description in FAULT_KINDS.items():
        cells = []
        for node, topic, _ in INPUTS:
            case = next(
                (c for c in FAULT_TABLE if (c.node, c.topic, c.fault.name) == (node, topic, name)), None
            )
            cells.append("-" if case is None else case.fault.outcome)
        lines.append(f"| `{name}` ({description}) | {' | '.join(cells)} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(fault_table_markdown() if "--full" in sys.argv else fault_matrix_markdown())
