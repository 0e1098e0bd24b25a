"""arm_plant node in-process: tracking, world state, efforts, hold and resume, stale truth, limits,
status, runtime parameters, a clock going back.

:class:`Graph` is the harness for these tests and for ``test_faults_plant.py``: the node and a
probe that publishes the node's inputs and records its outputs, each output checked for NaN/Inf
as it arrives. Most tests run the node on simulated time driven by the probe (:meth:`Graph.step`:
inputs stamped at the next 10 ms, taken, then ``/clock``, then the node's tick), so they do not
depend on how busy the machine is; two run on the wall clock, as the node does in the graph.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from ros_helpers import make_executor, ros_context, spin_for, spin_until, wait_for_subscribers
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from uvm_correction.core.arm.closed_form import ArmModel, default_urdf_path
from uvm_correction.core.correction.transform import uncorrect
from uvm_correction.core.drives.plant import HoldReason
from uvm_correction.core.rotation import matrix_from_quaternion, quaternion_from_angles
from uvm_correction.nodes.arm_plant import COMMAND, INPUTS, TARGET, TRUTH_IMU, TRUTH_POSE, ArmPlantNode
from uvm_correction.ros.conversions import (
    imu_to_msg,
    joint_state_to_msg,
    msg_is_finite,
    ns_to_stamp,
    pose_from_msg,
    pose_to_msg,
    stamp_to_ns,
)
from uvm_correction.ros.qos import COMMAND_QOS, SENSOR_QOS, STATE_QOS

Message = Any
"""A message of the topic's type (the message packages have no type stubs)."""

NAMESPACE = "/arm_plant_test"
MOUNT = [0.1, -0.2, 0.6]
NAMES = ["joint_1", "joint_2", "joint_3"]
Q_COMMAND = np.array([0.3, 0.4, -0.9])
TARGET_POINT = np.array([0.1, 0.0, 1.0])  # P, world
VEHICLE_VELOCITY = np.array([0.01, -0.02, 0.005])  # [m/s], Pc(t) = Pc0 + v (t - t0)
VEHICLE_START = np.array([0.02, -0.01, 0.03])
QUATERNION = quaternion_from_angles(0.04, 0.1, -0.05)
ROTATION = matrix_from_quaternion(QUATERNION)
GRAVITY = 9.81
OUTPUTS = ("joint_states", "arm/effector_pose", "arm/deviation")
VMAX, AMAX = 3.0, 20.0  # URDF velocity limit, acceleration_limit default [rad/s, rad/s^2]
LOWER, UPPER = np.array([-math.pi, -math.pi / 2, -2.9]), np.array([math.pi, math.pi, 2.9])
NS = 1_000_000_000
STEP_NS = 10_000_000
"""[ns] simulated time per :meth:`Graph.step` (the graph's 100 Hz input rate)."""
SIM_START_NS = 1000 * NS
TIMEOUT = 10.0
"""[s] wall-clock bound of any wait (generous: other work may share the cores)."""

Command = np.ndarray | Callable[[float], np.ndarray] | None
"""A fixed joint command, one as a function of the time since the graph started [s], or none."""


@dataclass
class Graph:
    executor: Executor
    node: ArmPlantNode
    probe: Node
    publishers: dict[str, Publisher]
    received: dict[str, list[Message]] = field(default_factory=dict)
    non_finite: list[str] = field(default_factory=list)
    """Every output message that held NaN/Inf (checked on arrival)."""
    t0_ns: int = 0
    sim_ns: int | None = None
    """The time the probe last published on /clock (sim-time graphs), else None."""
    last_sent: dict[str, int] = field(default_factory=lambda: dict.fromkeys(INPUTS, 0))
    """Stamp [ns] of the last message the probe published per input."""

    def now(self) -> int:
        return self.sim_ns if self.sim_ns is not None else self.probe.get_clock().now().nanoseconds

    def vehicle_position(self, stamp_ns: int) -> np.ndarray:
        result: np.ndarray = VEHICLE_START + VEHICLE_VELOCITY * (stamp_ns - self.t0_ns) * 1e-9
        return result

    def good(self, topic: str, stamp_ns: int, command: np.ndarray = Q_COMMAND) -> Message:
        """A valid message for input ``topic`` stamped ``stamp_ns``."""
        if topic == COMMAND:
            return joint_state_to_msg(stamp_ns, NAMES, command)
        if topic == TRUTH_POSE:
            return pose_to_msg(stamp_ns, "world", self.vehicle_position(stamp_ns), QUATERNION)
        if topic == TRUTH_IMU:
            force = ROTATION.T @ np.array([0.0, 0.0, GRAVITY])
            return imu_to_msg(stamp_ns, "body", QUATERNION, np.zeros(3), force)
        return pose_to_msg(stamp_ns, "world", TARGET_POINT, [0.0, 0.0, 0.0, 1.0])

    def publish(self, topic: str, msg: Message) -> None:
        self.publishers[topic].publish(msg)
        if topic in self.last_sent:
            self.last_sent[topic] = stamp_to_ns(msg.header.stamp)

    def publish_inputs(
        self, command: Command, skip: tuple[str, ...] = (), stamp_ns: int | None = None
    ) -> int:
        """Publish every input (but ``skip``, and the command if None); return how many."""
        now = self.now() if stamp_ns is None else stamp_ns
        q = command((now - self.t0_ns) * 1e-9) if callable(command) else command
        count = 0
        for topic in INPUTS:
            if topic in skip or (topic == COMMAND and q is None):
                continue
            self.publish(topic, self.good(topic, now, q if q is not None else Q_COMMAND))
            count += 1
        return count

    # -- wall clock -------------------------------------------------------------------------

    def run(self, duration: float, command: Command = Q_COMMAND, skip: tuple[str, ...] = ()) -> None:
        """Publish the inputs (but ``skip``) at about 100 Hz for ``duration`` s while spinning."""
        timer = self.probe.create_timer(0.01, lambda: self.publish_inputs(command, skip))
        try:
            spin_for(self.executor, duration, step=0.002)
        finally:
            self.probe.destroy_timer(timer)

    def run_until(self, predicate: Callable[[], bool], what: str, command: Command = Q_COMMAND) -> None:
        """Publish the inputs as :meth:`run` does until ``predicate()`` (fails naming ``what`` after
        TIMEOUT): the plant keeps its commands while the test waits, so it never holds meanwhile."""
        timer = self.probe.create_timer(0.01, lambda: self.publish_inputs(command))
        try:
            self.wait(predicate, what)
        finally:
            self.probe.destroy_timer(timer)

    # -- simulated time ---------------------------------------------------------------------

    def wait(self, predicate: Callable[[], bool], what: str) -> None:
        assert spin_until(self.executor, predicate, TIMEOUT, step=0.001), f"timed out waiting for {what}"

    def wait_received(self, topic: str, count: int) -> None:
        """Until the node has taken ``count`` messages on input ``topic`` in all."""
        stream = self.node.inputs[topic]
        self.wait(lambda: stream.received >= count, f"{topic} message {count}")

    def set_clock(self, stamp_ns: int, tick: bool = True) -> None:
        """Publish /clock = ``stamp_ns``, wait until the node's clock reads it and (``tick``) its tick at it.

        After the clock went back, rcl reschedules the node's timer only at the next clock update:
        then pass ``tick=False``.
        """
        node = self.node
        self.sim_ns = stamp_ns
        self.publish("clock", Clock(clock=ns_to_stamp(stamp_ns)))
        self.wait(lambda: node.get_clock().now().nanoseconds == stamp_ns, f"the clock at {stamp_ns} ns")
        if tick:
            self.wait(lambda: node.last_tick_ns == stamp_ns, f"the tick at {stamp_ns} ns")

    def step(self, command: Command = Q_COMMAND, skip: tuple[str, ...] = ()) -> None:
        """10 ms of simulated time: the inputs stamped at the new time, taken by the node, then /clock."""
        assert self.sim_ns is not None, "not a sim-time graph"
        t = self.sim_ns + STEP_NS
        wanted = {topic: self.node.inputs[topic].received + 1 for topic in INPUTS}
        self.publish_inputs(command, skip, stamp_ns=t)
        for topic, count in wanted.items():
            if topic not in skip and not (topic == COMMAND and command is None):
                self.wait_received(topic, count)
        self.set_clock(t)

    def advance(self, duration: float, command: Command = Q_COMMAND, skip: tuple[str, ...] = ()) -> None:
        """:meth:`step` for ``duration`` s of simulated time, then :meth:`settle`."""
        for _ in range(round(duration * NS / STEP_NS)):
            self.step(command, skip)
        self.settle()

    def settle(self) -> None:
        """Until the probe has every output the node published."""
        counts = self.node.counts
        self.wait(
            lambda: (
                len(self.received["joint_states"]) >= counts["published"]
                and len(self.received["arm/effector_pose"]) >= counts["effector poses"]
                and len(self.received["arm/deviation"]) >= counts["deviations"]
            ),
            "the outputs",
        )

    # -- what came out ----------------------------------------------------------------------

    def warned(self, *parts: str) -> list[str]:
        """The node's logged warnings that contain every one of ``parts``."""
        return [line for line in self.node.warnings.recent if all(p in line for p in parts)]

    def statuses(self) -> list[DiagnosticStatus]:
        return [s for a in self.received["status"] for s in a.status]

    def last_status(self) -> DiagnosticStatus:
        self.wait(
            lambda: bool(self.statuses()) and self.statuses()[-1].message == self.node.status.message,
            "status",
        )
        return self.statuses()[-1]

    def states(self) -> list[JointState]:
        return self.received["joint_states"]

    def assert_outputs_finite(self) -> None:
        assert self.non_finite == [], self.non_finite

    def close(self) -> None:
        self.executor.shutdown()
        self.probe.destroy_node()
        self.node.destroy_node()


def make_graph(ctx: Context, overrides: list[Parameter] | None = None, sim_time: bool = True) -> Graph:
    """Node and probe in ``ctx``; with ``sim_time`` the clock stands at SIM_START_NS until stepped."""
    # One publish period per simulated step, so that each step publishes one state (a late tick
    # publishes every period it passed: test_a_late_tick_publishes_every_period_it_passed).
    params = [Parameter("publish_rate", value=NS / STEP_NS), *(overrides or [])]
    if sim_time:
        params.append(Parameter("use_sim_time", value=True))
    node = ArmPlantNode(context=ctx, namespace=NAMESPACE, parameter_overrides=params)
    probe = Node("probe", context=ctx, namespace=NAMESPACE)
    publishers: dict[str, Publisher] = {
        COMMAND: probe.create_publisher(JointState, COMMAND, COMMAND_QOS),
        TRUTH_POSE: probe.create_publisher(PoseStamped, TRUTH_POSE, SENSOR_QOS),
        TRUTH_IMU: probe.create_publisher(Imu, TRUTH_IMU, SENSOR_QOS),
        TARGET: probe.create_publisher(PoseStamped, TARGET, SENSOR_QOS),
    }
    if sim_time:
        publishers["clock"] = probe.create_publisher(Clock, "/clock", 10)
    # Sim time steps the clock once per step and waits for the plant's tick at it. Under the events
    # executor that tick once failed to come for 10 s in a CI run (its ROS-time timer rescheduled
    # only at the next /clock, which this graph sends only after the tick); the single-threaded
    # executor reschedules at the jump. The wall-time suites and the processes use the default.
    executor = make_executor(ctx, node, probe, kind="single" if sim_time else None)
    graph = Graph(executor, node, probe, publishers)
    for topic, kind in (
        ("joint_states", JointState),
        ("arm/effector_pose", PoseStamped),
        ("arm/deviation", Vector3Stamped),
        ("status", DiagnosticArray),
    ):
        box: list[Message] = []
        graph.received[topic] = box

        def keep(msg: Message, box: list[Message] = box, topic: str = topic) -> None:
            if topic in OUTPUTS and not msg_is_finite(msg):
                graph.non_finite.append(f"{topic}: {msg}")
            box.append(msg)

        probe.create_subscription(kind, topic, keep, STATE_QOS)
    assert wait_for_subscribers(graph.executor, list(publishers.values()), timeout=TIMEOUT)
    if sim_time:
        graph.t0_ns = SIM_START_NS
        graph.set_clock(SIM_START_NS)
    else:
        graph.t0_ns = probe.get_clock().now().nanoseconds
    return graph


@contextmanager
def plant_graph(overrides: list[Parameter] | None = None, sim_time: bool = True) -> Iterator[Graph]:
    """A graph in its own context; every output is checked finite at the end."""
    with ros_context() as ctx:
        g = make_graph(ctx, overrides, sim_time)
        try:
            yield g
            g.assert_outputs_finite()
        finally:
            g.close()


@pytest.fixture
def graph() -> Iterator[Graph]:
    with plant_graph() as g:
        yield g


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel.from_urdf(default_urdf_path(), MOUNT)


def by_stamp(messages: list[Message]) -> dict[int, Message]:
    return {stamp_to_ns(m.header.stamp): m for m in messages}


def stamp(msg: Message) -> int:
    return stamp_to_ns(msg.header.stamp)


def check_joint_limits(states: list[JointState]) -> None:
    """Every state within the URDF position and speed limits; between two, no jump nor jerk."""
    for s in states:
        q, qd = np.array(s.position), np.array(s.velocity)
        assert np.all(q >= LOWER) and np.all(q <= UPPER), q
        assert np.all(np.abs(qd) <= VMAX * (1 + 1e-12)), qd
    for a, b in itertools.pairwise(states):
        dt = (stamp(b) - stamp(a)) / NS  # grid times, to 1 ns
        assert dt > 0.0
        dq = np.abs(np.array(b.position) - np.array(a.position))
        assert np.all(dq <= VMAX * (dt + 2e-9) + 1e-12), (dq, dt)
        dqd = np.abs(np.array(b.velocity) - np.array(a.velocity))
        assert np.all(dqd <= AMAX * (dt + 2e-9) + 1e-12), (dqd, dt)


def check_world_state(graph: Graph, arm: ArmModel, poses: list[Message]) -> None:
    """Each effector pose is Pc + R DK(q) of the joint state of its stamp, at the true vehicle pose."""
    joints = by_stamp(graph.states())
    for m in poses:
        q = np.array(joints[stamp(m)].position)
        expected = uncorrect(arm.forward(q), graph.vehicle_position(stamp(m)), ROTATION)
        pose = pose_from_msg(m)
        assert pose.frame_id == "world"
        np.testing.assert_allclose(pose.position, expected, atol=1e-6)


# --- on the wall clock, as in the graph ---------------------------------------------------------


def test_converges_and_publishes_consistent_world_state(arm: ArmModel) -> None:
    with plant_graph(sim_time=False) as graph:
        # The first command sets the initial state: start elsewhere, then command Q_COMMAND.
        graph.run(0.1, command=Q_COMMAND - np.array([0.1, -0.1, 0.1]))
        graph.run(1.0)
        graph.run_until(
            lambda: (
                bool(graph.states())
                and np.allclose(graph.states()[-1].position, Q_COMMAND, atol=2e-3)
                and graph.node.status.message == "tracking"
            ),
            "joint_states within 2e-3 rad of the command and the status 'tracking'",
        )
        graph.run(0.1)
        states = graph.states()
        last = states[-1]
        assert list(last.name) == NAMES
        assert np.max(np.abs(last.velocity)) < 0.05
        assert all(len(s.effort) == 3 for s in states)
        # Within the URDF effort limits (60 N m): holding still in water costs little (neutral buoyancy).
        assert np.max(np.abs(last.effort)) < 60.0
        joints = by_stamp(states)
        poses = by_stamp(graph.received["arm/effector_pose"])
        deviations = by_stamp(graph.received["arm/deviation"])
        common = sorted(set(joints) & set(poses) & set(deviations))
        assert len(common) > 5
        check_world_state(graph, arm, [poses[s] for s in common[-50:]])
        for s in common[-50:]:
            d = deviations[s].vector
            position = pose_from_msg(poses[s]).position
            np.testing.assert_allclose([d.x, d.y, d.z], position - TARGET_POINT, atol=1e-6)
            assert deviations[s].header.frame_id == "world"
        status = graph.last_status()
        assert status.level == DiagnosticStatus.OK and status.name == "arm_plant"


def test_nothing_is_published_before_the_first_command() -> None:
    with plant_graph(sim_time=False) as graph:
        # 1.2 s of every input but the command (120 ticks, more than a status period): no joint_states
        graph.run(1.2, command=None)
        assert graph.received["joint_states"] == []
        status = graph.last_status()
        assert status.message == f"waiting for {NAMESPACE}/ipk/joint_command"
        assert status.level == DiagnosticStatus.WARN


# --- on simulated time -------------------------------------------------------------------------


def test_tracks_on_sim_time_with_status_ok(graph: Graph, arm: ArmModel) -> None:
    graph.advance(0.6)
    states = graph.states()
    assert len(states) == 61  # the state it starts in (the first command), then one per tick, each once
    assert [stamp(s) for s in states] == [SIM_START_NS + k * STEP_NS for k in range(0, 61)]
    np.testing.assert_allclose(states[-1].position, Q_COMMAND, atol=1e-9)  # the first command: at rest
    # no pose for the first state: the truth starts a step after it, and is not read backwards
    assert len(graph.received["arm/effector_pose"]) == 60 and len(graph.received["arm/deviation"]) == 60
    check_world_state(graph, arm, graph.received["arm/effector_pose"])
    status = graph.last_status()
    assert (status.level, status.message) == (DiagnosticStatus.OK, "tracking")
    assert graph.warned() == []


def test_initial_positions_are_held_and_the_status_says_holding_and_degraded() -> None:
    q0 = [0.2, 0.5, -1.0]
    with plant_graph([Parameter("initial_positions", value=q0)]) as g:
        for _ in range(20):
            g.set_clock(g.now() + STEP_NS)
        g.settle()
        states = g.states()
        assert [stamp(s) for s in states] == [SIM_START_NS + k * STEP_NS for k in range(21)]  # from the start
        for s in states:
            np.testing.assert_array_equal(s.position, q0)
            np.testing.assert_array_equal(s.velocity, [0.0, 0.0, 0.0])
        status = g.last_status()
        assert status.level == DiagnosticStatus.WARN
        assert status.message == (
            f"HOLDING: no {NAMESPACE}/ipk/joint_command yet (holding initial_positions); "
            f"degraded: {NAMESPACE}/truth/vehicle_pose not received: "
            "arm/effector_pose and arm/deviation not published; "
            f"{NAMESPACE}/truth/imu not received: joint torques for a still base"
        )
        assert g.received["arm/effector_pose"] == [] and g.received["arm/deviation"] == []


def ramp(t: float) -> np.ndarray:
    result: np.ndarray = Q_COMMAND + np.array([0.5, -0.3, 0.2]) * t
    return result


def test_stale_command_holds_then_resumes_within_the_limits(graph: Graph) -> None:
    node = graph.node
    graph.advance(0.2, command=ramp)
    assert not node.plant.holding and graph.last_status().message == "tracking"
    last_command = graph.last_sent[COMMAND]
    graph.advance(0.6, command=None)  # commands stop; truth and target go on
    assert node.plant.hold_reason is HoldReason.TIMEOUT
    status = graph.last_status()
    assert status.level == DiagnosticStatus.WARN
    assert status.message == f"HOLDING: {NAMESPACE}/ipk/joint_command stale (none within command_timeout)"
    # Held: the reference ran on for command_timeout (0.1 s), braked, and the arm settled there.
    settled = [s for s in graph.states() if stamp(s) > last_command + round(0.45 * NS)]
    assert len(settled) == 15
    for s in settled:
        np.testing.assert_allclose(s.position, settled[-1].position, atol=1e-5)
        assert np.max(np.abs(s.velocity)) < 1e-3
    held = np.array(settled[-1].position)
    np.testing.assert_allclose(held, ramp((last_command - graph.t0_ns) / NS + 0.1), atol=0.02)

    # A late command, stamped before the hold began, is not taken for a new one.
    late = graph.good(COMMAND, graph.now() - round(0.3 * NS), held + 1.0)
    graph.publish(COMMAND, late)
    graph.wait_received(COMMAND, node.inputs[COMMAND].received + 1)
    assert node.plant.latest_stamp > (last_command - graph.t0_ns) / NS  # accepted by the plant...
    graph.advance(0.05, command=None)
    assert node.plant.hold_reason is HoldReason.TIMEOUT  # ...but it did not end the hold
    np.testing.assert_allclose(graph.states()[-1].position, held, atol=1e-5)

    # Commands return far from the held position: reached within the URDF limits, no jump.
    far = held + np.array([0.6, -0.5, 0.4])
    count = len(graph.states())
    graph.advance(0.6, command=far)
    assert not node.plant.holding and graph.last_status().message == "tracking"
    check_joint_limits(graph.states())
    assert max(abs(s.velocity[0]) for s in graph.states()[count:]) > 2.5  # at about the speed limit
    np.testing.assert_allclose(graph.states()[-1].position, far, atol=1e-3)


def test_stale_truth_stops_effector_pose_and_deviation_and_says_degraded(graph: Graph, arm: ArmModel) -> None:
    node = graph.node
    graph.advance(0.3)
    assert node.fresh[TRUTH_POSE] and graph.received["arm/effector_pose"]
    poses_before = len(graph.received["arm/effector_pose"])
    graph.advance(0.4, skip=(TRUTH_POSE,))
    bound = graph.last_sent[TRUTH_POSE] + round(node.max_extrapolation * NS)
    gap = graph.received["arm/effector_pose"][poses_before:]
    assert len(gap) == 10  # extrapolated up to max_extrapolation = 0.1 s, then nothing
    assert all(stamp(m) <= bound for m in gap)
    assert all(stamp(m) <= bound for m in graph.received["arm/deviation"])
    check_world_state(graph, arm, gap)  # what was published is right (the vehicle moves linearly)
    assert stamp(graph.states()[-1]) == graph.now()  # joint_states went on
    status = graph.last_status()
    assert status.level == DiagnosticStatus.WARN
    assert status.message == (
        f"degraded: {NAMESPACE}/truth/vehicle_pose stale (older than max_extrapolation): "
        "arm/effector_pose and arm/deviation not published"
    )

    graph.advance(0.1)  # truth returns
    assert stamp(graph.received["arm/effector_pose"][-1]) == graph.now()
    assert graph.last_status().message == "tracking"

    deviations_before = len(graph.received["arm/deviation"])
    poses_before = len(graph.received["arm/effector_pose"])
    graph.advance(0.3, skip=(TARGET,))
    bound = graph.last_sent[TARGET] + round(node.max_extrapolation * NS)
    assert all(stamp(m) <= bound for m in graph.received["arm/deviation"][deviations_before:])
    assert len(graph.received["arm/deviation"]) == deviations_before + 10
    assert len(graph.received["arm/effector_pose"]) == poses_before + 30  # the pose goes on
    assert graph.last_status().message == (
        f"degraded: {NAMESPACE}/fps/target stale (older than max_extrapolation): arm/deviation not published"
    )


def test_joint_limits_hold_for_a_command_beyond_them_and_a_step() -> None:
    with plant_graph([Parameter("initial_positions", value=[0.0, 2.9, -2.6])]) as g:
        # Joint 1: a 1 rad step; joints 2 and 3 commanded far beyond their limits (pi, -2.9).
        g.advance(0.8, command=np.array([1.0, 50.0, -40.0]))
        states = g.states()
        check_joint_limits(states)
        np.testing.assert_allclose(states[-1].position, [1.0, math.pi, -2.9], atol=2e-3)
        assert max(abs(s.velocity[0]) for s in states) > 2.9
        assert g.node.plant.drive_limit_events > 0


def test_invalid_runtime_parameter_changes_are_refused_and_the_old_value_kept(graph: Graph) -> None:
    node = graph.node
    refused = (
        ("max_stamp_future", -1.0),
        ("max_stamp_future", math.nan),
        ("max_stamp_future", 100.0),
        ("max_stamp_future", "soon"),
        ("command_timeout", 0.0),
        ("max_extrapolation", 5.0),
        ("period", 0.002),
    )
    for name, value in refused:
        old = node.get_parameter(name).value
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and result.reason, (name, value)
        assert node.get_parameter(name).value == old
    assert node.plant.command_timeout == 0.1 and node.max_extrapolation == 0.1 and node.plant.period == 0.001
    # The stamp check still allows 0.5 s ahead.
    stream = node.inputs[TRUTH_POSE]
    now = graph.now()
    for ahead, accepted in ((0.3, True), (1.0, False)):
        rejected = stream.rejected
        graph.publish(TRUTH_POSE, graph.good(TRUTH_POSE, now + round(ahead * NS)))
        graph.wait_received(TRUTH_POSE, stream.received + 1)
        assert (stream.rejected == rejected) is accepted
    assert graph.warned("rejected", "truth/vehicle_pose", "header.stamp", "limit 0.5 s")
    # Valid changes take effect.
    for name, value in (("max_stamp_future", 2.0), ("command_timeout", 0.3), ("max_extrapolation", 0.2)):
        assert node.set_parameters([Parameter(name, value=value)])[0].successful
    assert node.plant.command_timeout == 0.3 and node.truth.max_extrapolation == 0.2
    rejected = stream.rejected
    graph.publish(TRUTH_POSE, graph.good(TRUTH_POSE, now + round(1.5 * NS)))
    graph.wait_received(TRUTH_POSE, stream.received + 1)
    assert stream.rejected == rejected


def test_clock_going_back_restarts_the_plant_and_the_stamp_checks(graph: Graph) -> None:
    node = graph.node
    graph.advance(0.3)
    before = graph.states()[-1]
    assert graph.received["arm/effector_pose"]
    # A replay loop or a restarted simulation: the clock goes back 900 s, then runs on.
    graph.t0_ns = 100 * NS
    graph.set_clock(graph.t0_ns, tick=False)
    graph.advance(0.3)
    assert node.counts["clock jumps"] == 1
    assert graph.warned("clock went back by 900.300 s", "plant restarted", "stamp checks reset")
    for topic in INPUTS:  # the new epoch's inputs were all accepted
        assert node.inputs[topic].rejected == 0, (topic, list(node.warnings.recent))
    after = [s for s in graph.states() if stamp(s) < SIM_START_NS]
    # the restart's own state first (the joints kept), then every step
    assert [stamp(s) for s in after] == [graph.t0_ns + k * STEP_NS for k in range(0, 31)]
    np.testing.assert_allclose(after[0].position, before.position, atol=1e-9)  # the joints kept
    check_joint_limits(after)
    assert stamp(graph.received["arm/effector_pose"][-1]) == graph.now()  # truth restarted too
    assert node.plant.hold_reason is HoldReason.NONE
    assert graph.last_status().message == "tracking"


def test_reference_window_too_short_for_the_degree_is_a_start_up_error() -> None:
    from uvm_correction.ros.params import ParameterError

    with ros_context() as ctx:
        overrides = [Parameter("reference_degree", value=3), Parameter("reference_window", value=3)]
        with pytest.raises(ParameterError, match=r"'reference_window' = 3.*reference_degree \+ 1 = 4"):
            ArmPlantNode(context=ctx, parameter_overrides=overrides)


def test_each_joint_takes_its_own_motor_from_the_actuator_parameters() -> None:
    from uvm_correction.ros.params import ParameterError

    with ros_context() as ctx:
        overrides = [
            Parameter("actuator.gear_ratio", value=[160.0, 100.0, 60.0]),
            Parameter("actuator.voltage_limit", value=[24.0]),
        ]
        node = ArmPlantNode(context=ctx, parameter_overrides=overrides)
        try:
            motors = node.plant.joint_params
            assert [m.gear_ratio for m in motors] == [160.0, 100.0, 60.0]
            assert [m.voltage_limit for m in motors] == [24.0] * 3
            assert [m.resistance for m in motors] == [0.2] * 3  # the paper's where not given
        finally:
            node.destroy_node()
        wrong = [Parameter("actuator.rotor_inertia", value=[1e-4, 2e-4])]
        message = r"'actuator.rotor_inertia' = \[0.0001, 0.0002\]: expected one value or one per joint \(3\)"
        with pytest.raises(ParameterError, match=message):
            ArmPlantNode(context=ctx, parameter_overrides=wrong)


def _stalled_run(wait: float, stall: bool) -> dict[int, np.ndarray]:
    """Joint positions by stamp [ns] for a curved command; with ``stall`` the clock runs 0.1 s ahead
    of the commands, which arrive after it (a plant process that was starved of CPU)."""

    def curve(t: float) -> np.ndarray:
        return Q_COMMAND + 0.3 * np.sin(2.0 * math.pi * t) * np.array([1.0, -0.5, 0.8])

    with plant_graph([Parameter("command_wait", value=wait)]) as g:
        g.advance(0.2, command=curve)
        if stall:
            start = g.now()
            g.publish_inputs(None, stamp_ns=start + 10 * STEP_NS)
            g.set_clock(start + 10 * STEP_NS)
            for k in range(1, 11):
                stamp_ns = start + k * STEP_NS
                g.publish(COMMAND, g.good(COMMAND, stamp_ns, curve((stamp_ns - g.t0_ns) / NS)))
            g.wait_received(COMMAND, g.node.inputs[COMMAND].received + 10)
            g.advance(0.1, command=curve)
        else:
            g.advance(0.2, command=curve)
        return {stamp(s): np.array(s.position) for s in g.states()}


def test_a_stalled_plant_takes_the_queued_commands_before_it_steps_on() -> None:
    """With command_wait the stall changes nothing; without, the plant extrapolated past them."""
    steady = _stalled_run(0.1, stall=False)
    waited = _stalled_run(0.1, stall=True)
    assert waited.keys() == steady.keys()
    assert max(float(np.max(np.abs(waited[k] - steady[k]))) for k in steady) < 1e-12
    extrapolated = _stalled_run(0.0, stall=True)
    # 0.040 rad measured (and 2e-16 with the wait): the fit of the commands before the stall,
    # taken 0.1 s ahead.
    assert max(float(np.max(np.abs(extrapolated[k] - steady[k]))) for k in steady) > 0.013


def test_a_late_tick_publishes_every_period_it_passed(graph: Graph) -> None:
    """A process starved for 50 ms still publishes the states of the five 10 ms periods it passed."""
    graph.advance(0.05)
    before = len(graph.states())
    last = stamp(graph.states()[-1])
    graph.publish_inputs(Q_COMMAND, (), stamp_ns=last + 5 * STEP_NS)
    graph.set_clock(last + 5 * STEP_NS)
    graph.settle()
    stamps = [stamp(s) for s in graph.states()[before:]]
    assert stamps == [last + k * STEP_NS for k in range(1, 6)]
    check_joint_limits(graph.states())
