"""``ipk``: inverse kinematics (IPK of the paper's Fig. 3), body-frame target in, joint command out.

Topics
    in  ``cmt/target`` (PoseStamped, ``body_frame``, COMMAND QoS): P*, the
        effector target in the body frame with its origin at the vehicle centre
        C; the orientation is used in ``target_mode`` pose only (the tool's
        target orientation in the body frame, ``R^T R_target``).
    out ``ipk/joint_command`` (JointState, COMMAND QoS): q* [rad] for each
        accepted target, names from the URDF in joint order, ``header.stamp`` =
        the target's stamp (the time of the desired point it encodes), velocity
        and effort empty: the plant derives the derivatives from the stamped
        stream (:class:`~uvm_correction.core.drives.control.ReferenceEstimator`),
        which is better conditioned than a per-message difference here.
    in  ``joint_states`` (JointState, CONTROLLER QoS: reliable, matches a ros2_control
        joint_state_broadcaster and arm_plant): the measured joints, by name with
        ``joint_prefix`` stripped, other joints ignored; fresh for ``joint_state_timeout``.
    out per ``outputs``: ``joint_state`` is the ``ipk/joint_command`` above (names with
        ``joint_prefix``); ``forward_command`` a Float64MultiArray on ``forward_command_topic``
        (q*, or q*' with ``forward_command_interface`` velocity) in the order of
        ``controller_joints``; ``joint_trajectory`` a JointTrajectory on
        ``joint_trajectory_topic``, stamp zero, one point at ``trajectory_lead``. Both
        controller outputs on CONTROLLER QoS (the system default controllers subscribe with).
    out ``ipk/effector_pose`` (PoseStamped, ``body_frame``, STATE QoS): forward kinematics of
        the fresh measured joints (their stamp), else of the command (the target's stamp);
        one per command and one at a hold.
    out ``status`` (DiagnosticArray, STATE QoS): 1 Hz and on change.

Behaviour (logic in :class:`~uvm_correction.core.arm.ik_stage.IkStage`)
    Each target is solved on the branch nearest the previous command. An
    unreachable target gives the nearest reachable configuration (within the
    joint limits) and a throttled warning naming the target and the miss
    distance; nothing non-finite is ever published. The commands keep the
    joints' position limits, their URDF velocity limits (``limit_velocity``)
    and ``max_joint_acceleration`` (the URDF has no acceleration limits), with
    the time between two commands taken from their stamps; a stream within the
    limits passes unchanged.

Holding
    One command is published per accepted target, never on a timer, so a
    stale command is never repeated as new. When no target has been accepted
    for ``target_timeout`` (this node's clock), the status turns STALE
    ("holding") and the last command stands. The first target after a stamp
    gap longer than ``target_timeout`` starts from rest: the plant held the
    arm, and the commands ramp up within the velocity and acceleration limits
    instead of stepping to the fresh solution. A forward controller holds its
    last command for ever, so on holding ``forward_command`` sends one hold
    command (the fresh measured position, else the last command; zeros for the
    velocity interface) and then nothing; ``joint_trajectory`` sends nothing.
    Measured joints enter only at start-up, at the hold and at the resume (the
    rest position the next command starts from); in between each command is
    limited from the previous one, so the stream stays continuous
    (docs/integration.md).

Bad input
    Dropped with a warning naming topic, field and value, throttled per topic,
    field and kind; the status is at least WARN for :data:`FAULT_WINDOW` after
    the last one. Checks, in order: ``header.frame_id`` empty or not
    ``body_frame``; NaN/Inf in any numeric field; ``pose.orientation`` zero
    or off unit norm beyond the tolerance (a near-unit one is normalised: it
    is not used, but a broken one marks a broken sender); ``header.stamp``
    zero, more than ``max_stamp_future`` ahead of this node's clock, or not
    newer than the last accepted one.

Status levels
    OK "solving"; WARN when degraded (target unreachable, joint rates limited
    with the command :data:`LAG_REPORT` or more behind its solution, input
    refused recently); STALE while waiting for the first target or holding;
    ERROR if a command could not be built. The value ``ready`` is ``yes`` while
    a command was published within :data:`READY_AGE` s, not holding, reachable
    and not rate limited behind its solution, with a subscriber on
    ``ipk/joint_command`` (:mod:`uvm_correction.ros.readiness`).

Parameters: see :data:`PARAMETERS` (``target_timeout`` and
``max_stamp_future`` may be changed at run time; invalid values are refused
and the old value kept).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from uvm_correction.core.arm.closed_form import DEFAULT_ACCELERATION_LIMIT
from uvm_correction.core.arm.ik_stage import SOLVERS, IkOutcome, IkStage
from uvm_correction.core.arm.joint_map import JointMap, JointMapError
from uvm_correction.core.rotation import matrix_from_quaternion
from uvm_correction.core.vehicle.stamp_check import DEFAULT_MAX_FUTURE, FaultLog, StampCheck
from uvm_correction.ros.arm_outputs import (
    FORWARD_INTERFACES,
    OUTPUTS,
    finite,
    forward_command_msg,
    joint_trajectory_msg,
    quaternion_of,
)
from uvm_correction.ros.arm_params import ARM_PARAMETERS, node_arm
from uvm_correction.ros.conversions import (
    NS_PER_S,
    frame_problem,
    joint_state_to_msg,
    non_finite_problem,
    orientation_check,
    pose_from_msg,
    pose_to_msg,
    stamp_to_ns,
)
from uvm_correction.ros.params import ParameterError, ParameterSpec, ParameterValues, declare_parameters
from uvm_correction.ros.qos import COMMAND_QOS, CONTROLLER_QOS, STATE_QOS
from uvm_correction.ros.readiness import READY_KEY, ready_text
from uvm_correction.ros.runtime import node_main
from uvm_correction.ros.status import InputState, StatusReporter

PARAMETERS = (
    *ARM_PARAMETERS,
    ParameterSpec(
        "solver",
        "closed_form",
        "IK solver: closed_form (the paper's PUMA arm) or numeric (damped least squares) [-]",
        choices=SOLVERS,
        read_only=True,
    ),
    ParameterSpec(
        "max_joint_step",
        0.0,
        "largest change of any joint between two commands, 0 = no limit [rad]",
        minimum=0.0,
        maximum=10.0,
        read_only=True,
    ),
    ParameterSpec(
        "limit_velocity",
        True,
        "keep each joint's command rate (change over the stamp difference) within its URDF "
        "velocity limit [-]",
        read_only=True,
    ),
    ParameterSpec(
        "max_joint_acceleration",
        [DEFAULT_ACCELERATION_LIMIT],
        "acceleration limit of the joint commands (the URDF has none): one value for every joint "
        "or one per joint in URDF order [rad/s^2]",
        minimum=1e-3,
        maximum=1e4,
        read_only=True,
    ),
    ParameterSpec(
        "target_timeout",
        0.25,
        "no cmt/target for longer than this means holding (status STALE, nothing repeated); after a "
        "stamp gap this long the next command starts from rest; match arm_plant's command_timeout [s]",
        minimum=0.01,
        maximum=10.0,
    ),
    ParameterSpec(
        "max_stamp_future",
        DEFAULT_MAX_FUTURE,
        "a cmt/target whose header stamp is more than this ahead of the node's clock is refused [s]",
        minimum=1e-3,
        maximum=60.0,
    ),
    ParameterSpec(
        "outputs",
        ["joint_state"],
        "where the commands go, any of joint_state (ipk/joint_command), forward_command "
        "(Float64MultiArray for a ros2_control forward_command_controller) and joint_trajectory "
        "(JointTrajectory for a JointTrajectoryController) [-]",
        choices=OUTPUTS,
        read_only=True,
        list_type="str",
    ),
    ParameterSpec(
        "forward_command_topic",
        "forward_position_controller/commands",
        "topic of the forward_command output: <controller>/commands [-]",
        read_only=True,
    ),
    ParameterSpec(
        "forward_command_interface",
        "position",
        "command interface of the forward controller: position (q*) or velocity (q*', the rate of the "
        "limited command stream; the hold is zeros) [-]",
        choices=FORWARD_INTERFACES,
        read_only=True,
    ),
    ParameterSpec(
        "joint_trajectory_topic",
        "joint_trajectory_controller/joint_trajectory",
        "topic of the joint_trajectory output: <controller>/joint_trajectory [-]",
        read_only=True,
    ),
    ParameterSpec(
        "trajectory_lead",
        0.02,
        "time_from_start of the one point of each JointTrajectory (reached that long after receipt) [s]",
        minimum=1e-4,
        maximum=10.0,
        read_only=True,
    ),
    ParameterSpec(
        "command_lead",
        0.0,
        "[s] delay from a target's stamp to its command taking effect (the pipeline's and the controller's; "
        "for joint_trajectory including trajectory_lead): forward position commands and trajectory points "
        "are q* advanced along q*' by this",
        minimum=0.0,
        maximum=1.0,
        read_only=True,
    ),
    ParameterSpec(
        "controller_joints",
        [],
        "the controllers' joints list, the order of forward_command and joint_trajectory; each an arm "
        "joint (with or without joint_prefix); empty = the arm's joints in order [-]",
        read_only=True,
        list_type="str",
    ),
    ParameterSpec(
        "joint_prefix",
        "",
        "prefix of the joint names in every outgoing message, stripped from joint_states names [-]",
        read_only=True,
    ),
    ParameterSpec(
        "joint_state_timeout",
        0.1,
        "a joint_states sample older than this (node clock) is not used: the hold position and the "
        "seed are then the last command [s]",
        minimum=1e-3,
        maximum=10.0,
    ),
    ParameterSpec.body_frame("frame id expected on cmt/target [-]"),
    ParameterSpec.world_frame("world frame id (not used by ipk; kept for one launch table) [-]"),
)

WARN_THROTTLE = 1.0
"""[s] between two repeated warnings of one kind."""

FAULT_WINDOW = 1.0
"""[s] the status stays at least WARN this long after a refused input."""

LAG_REPORT = 1e-3
"""[rad] a rate-limited command this far or farther from its solution is reported (warning, WARN).

Targets stamped a fraction of a millisecond apart carry the pipeline's noise as a large
apparent acceleration; limiting that moves a joint by far less than this, and is only counted.
"""

DEFAULT_START_INTERVAL = 0.01
"""[s] the interval the first command after start-up is limited over when joint_states give no period
(one cycle of a 100 Hz controller)."""

READY_AGE = 0.5
"""[s] ipk is ready while its last command is at most this old (node clock)."""
WATCH_PERIOD = 0.05
"""[s] how often the node checks for holding and lets a fault's WARN expire."""


class Ipk(Node):
    """Solves each cmt/target and publishes the joint command with the same stamp."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("ipk", **node_kwargs)
        p = declare_parameters(self, PARAMETERS, on_change=self._on_parameters)
        self.arm = node_arm(self, p)
        acceleration = p.floats("max_joint_acceleration")
        if len(acceleration) not in (1, len(self.arm.joint_names)):
            raise ParameterError(
                f"parameter 'max_joint_acceleration' = {acceleration}: expected 1 or "
                f"{len(self.arm.joint_names)} values [rad/s^2]"
            )
        self.target_timeout = p.float("target_timeout")
        self.stage = IkStage(
            self.arm,
            solver=p.str("solver"),
            max_joint_step=p.float("max_joint_step"),
            limit_velocity=p.bool("limit_velocity"),
            max_acceleration=acceleration,
            hold_timeout=self.target_timeout,
        )
        self.body_frame = p.str("body_frame")
        self.outputs = tuple(dict.fromkeys(p.strings("outputs")))
        if not self.outputs:
            raise ParameterError(f"parameter 'outputs' = []: name at least one of {list(OUTPUTS)}")
        self.forward_interface = p.str("forward_command_interface")
        self.trajectory_lead = p.float("trajectory_lead")
        self.command_lead = p.float("command_lead")
        self.joint_state_timeout = p.float("joint_state_timeout")
        controller_joints = p.strings("controller_joints")
        try:
            self.joint_map = JointMap(self.arm.joint_names, controller_joints, p.str("joint_prefix"))
        except JointMapError as exc:
            raise ParameterError(f"parameter 'controller_joints' = {controller_joints}: {exc}") from None
        self.counts = {
            "targets": 0,
            "published": 0,
            "unreachable": 0,
            "step limited": 0,
            "dropped": 0,
            "repaired": 0,
            "holds": 0,
            "hold commands": 0,
            "resumed from rest": 0,
            "joint_states used": 0,
            "joint_states dropped": 0,
        }
        self._measured: tuple[np.ndarray, int, int] | None = None
        """Newest measured arm joints: (q in model order [rad], stamp [ns], received at [ns, node clock])."""
        self._measured_period: float | None = None
        self.last_miss = 0.0
        self._settled = "no target solved yet"
        self.faults = FaultLog(self.get_logger().warning, throttle=WARN_THROTTLE)
        """Every warning this node logs goes through here (throttled per topic, field and kind)."""
        self._first_stamp_ns: int | None = None
        self._last_accepted_ns: int | None = None
        self._last_command_stamp_ns: int | None = None
        self.holding = False
        self._command_publishers: dict[str, Any] = {}
        if "joint_state" in self.outputs:
            self._command_publishers["joint_state"] = self.create_publisher(
                JointState, "ipk/joint_command", COMMAND_QOS
            )
        if "forward_command" in self.outputs:
            self._command_publishers["forward_command"] = self.create_publisher(
                Float64MultiArray, p.str("forward_command_topic"), CONTROLLER_QOS
            )
        if "joint_trajectory" in self.outputs:
            self._command_publishers["joint_trajectory"] = self.create_publisher(
                JointTrajectory, p.str("joint_trajectory_topic"), CONTROLLER_QOS
            )
        self._output_topics = {
            "joint_state": "ipk/joint_command",
            "forward_command": p.str("forward_command_topic"),
            "joint_trajectory": p.str("joint_trajectory_topic"),
        }
        self._pose_publisher = self.create_publisher(PoseStamped, "ipk/effector_pose", STATE_QOS)
        self._subscription = self.create_subscription(PoseStamped, "cmt/target", self._on_target, COMMAND_QOS)
        self._joint_subscription = self.create_subscription(
            JointState, "joint_states", self._on_joint_states, CONTROLLER_QOS
        )
        self.topic = self._subscription.topic_name
        self.joint_topic = self._joint_subscription.topic_name
        self.stamp_check = StampCheck(self.topic, p.float("max_stamp_future"))
        self.status = StatusReporter(self, self._status_values)
        waiting = f"waiting for {self.topic}"
        self.state = InputState(self.status, self.faults, FAULT_WINDOW, DiagnosticStatus.STALE, waiting)
        self.state.refresh()
        self.create_timer(WATCH_PERIOD, self._watch)
        self.get_logger().info(
            f"{self.stage.solver} IK of {self.arm.urdf_path} mounted at "
            f"{self.arm.mount_position.round(4).tolist()} m; "
            f"joints {list(self.arm.joint_names)}; outputs "
            + ", ".join(f"{name} on {pub.topic_name}" for name, pub in self._command_publishers.items())
        )

    def _on_parameters(self, changed: ParameterValues) -> None:
        if "target_timeout" in changed:
            self.target_timeout = changed.float("target_timeout")
            self.stage.hold_timeout = self.target_timeout
        if "max_stamp_future" in changed:
            self.stamp_check.max_future = changed.float("max_stamp_future")
        if "joint_state_timeout" in changed:
            self.joint_state_timeout = changed.float("joint_state_timeout")

    # -- status -------------------------------------------------------------------------------

    def _now_ns(self) -> int:
        return int(self.get_clock().now().nanoseconds)

    def _watch(self) -> None:
        """Turn to holding once no target has been accepted for ``target_timeout``."""
        last = self._last_accepted_ns
        if last is not None and not self.holding:
            silent = (self._now_ns() - last) / NS_PER_S
            if silent > self.target_timeout:
                self.holding = True
                self.counts["holds"] += 1
                self.faults.warn(
                    f"holding|{self.topic}",
                    f"{self.topic}: no target for {silent:.3f} s (target_timeout {self.target_timeout:g} s): "
                    "holding; the last command stands and is not repeated",
                )
                self.state.set(
                    DiagnosticStatus.STALE,
                    f"holding: no {self.topic} for more than target_timeout {self.target_timeout:g} s; "
                    + self._hold(),
                )
                return
        self.state.refresh()

    def _hold(self) -> str:
        """Rest the stage at the hold position; send the one forward hold command. Says what was done."""
        measured = self._fresh_measured()
        source = "last measured position" if measured is not None else "last command"
        rest = self.stage.hold(None if measured is None else measured[0])
        if rest is None:  # unreachable: holding starts after a command
            return "nothing commanded yet"
        told = ["joint_state: last command stands, none repeated"] if "joint_state" in self.outputs else []
        if "forward_command" in self.outputs:
            velocity = self.forward_interface == "velocity"
            values = [0.0] * len(rest) if velocity else self.joint_map.to_controller(rest)
            self._command_publishers["forward_command"].publish(forward_command_msg(values))
            self.counts["hold commands"] += 1
            what = "zero velocities" if velocity else f"the {source}"
            told.append(f"forward_command: one hold command sent ({what}), none until a fresh target")
        if "joint_trajectory" in self.outputs:
            told.append("joint_trajectory: nothing sent (the controller stays at its last point)")
        stamp = measured[1] if measured is not None else self._last_command_stamp_ns
        self._publish_effector(rest, stamp)
        return "; ".join(told)

    # -- measured joints ----------------------------------------------------------------------

    def _fresh_measured(self) -> tuple[np.ndarray, int] | None:
        """(q [rad], stamp [ns]) of the newest joint_states if younger than joint_state_timeout, else None."""
        if self._measured is None:
            return None
        q, stamp, received = self._measured
        if (self._now_ns() - received) / NS_PER_S > self.joint_state_timeout:
            return None
        return q, stamp

    def _drop_joints(self, kind: str, text: str) -> None:
        self.counts["joint_states dropped"] += 1
        self.state.reject(self.joint_topic, kind, text)

    def _on_joint_states(self, msg: JointState) -> None:
        """Keep the arm's joints of a measured sample (by name; other joints, velocity, effort ignored).

        A joint_state_broadcaster fills the interfaces a joint lacks with NaN, so only the
        arm's positions are checked.
        """
        topic = self.joint_topic
        names, positions = list(msg.name), list(msg.position)
        if len(positions) != len(names):
            self._drop_joints(
                "position length",
                f"{topic}: field position has {len(positions)} values for {len(names)} names",
            )
            return
        if len(set(names)) != len(names):
            repeated = sorted({n for n in names if names.count(n) > 1})
            self._drop_joints("name repeated", f"{topic}: field name repeats {repeated}")
            return
        sample = self.joint_map.measured(names, positions)
        if sample.q is None:
            self.faults.warn(
                f"measured|{topic}|missing",
                f"{topic}: no {list(sample.missing)} in the sample (names {names}): not used",
            )
            return
        bad = [
            n
            for n, v in zip(self.joint_map.arm_names, sample.q.tolist(), strict=True)
            if not math.isfinite(v)
        ]
        if bad:
            self._drop_joints("position not finite", f"{topic}: field position of {bad} not finite")
            return
        now = self._now_ns()
        stamp = stamp_to_ns(msg.header.stamp) or now
        if self._measured is not None and stamp > self._measured[1]:
            self._measured_period = (stamp - self._measured[1]) / NS_PER_S
        self._measured = (sample.q, stamp, now)
        self.counts["joint_states used"] += 1

    # -- input --------------------------------------------------------------------------------

    def _drop(self, kind: str, text: str) -> None:
        self.counts["dropped"] += 1
        self.state.reject(self.topic, kind, text)

    def _on_target(self, msg: PoseStamped) -> None:
        self.counts["targets"] += 1
        topic = self.topic
        problem = frame_problem(msg.header.frame_id, self.body_frame) or non_finite_problem(msg)
        if problem is not None:
            self._drop(problem.field, problem.text(topic))
            return
        pose = pose_from_msg(msg)
        orientation = orientation_check(pose.quaternion, "pose.orientation")
        if orientation.quaternion is None:
            assert orientation.problem is not None
            self._drop("pose.orientation quaternion", orientation.problem.text(topic))
            return
        verdict = self.stamp_check.check(pose.stamp_ns, self._now_ns())
        if verdict is not None:
            self._drop(f"header.stamp {verdict.fault.name}", verdict.text)
            return
        if orientation.problem is not None:
            self.counts["repaired"] += 1
            self.faults.warn(f"repaired|{topic}|pose.orientation", f"{orientation.problem.text(topic)}: used")
        if self._first_stamp_ns is None:
            self._first_stamp_ns = pose.stamp_ns
        stamp_s = (pose.stamp_ns - self._first_stamp_ns) / NS_PER_S
        rotation = matrix_from_quaternion(orientation.quaternion) if self.arm.target_mode == "pose" else None
        if self.stage.previous is None or self.holding:
            self._rest_at_measured()
        try:
            outcome = self.stage.solve(pose.position, stamp_s, rotation)
        except ValueError as exc:  # the stamp check makes this unreachable; kept as a guard
            self._drop("solver", f"{topic}: not solved: {exc}")
            return
        if not (finite(outcome.q.tolist()) and finite(outcome.velocity.tolist())):  # the stage guarantees it
            self.faults.warn("not finite|command", f"command not published: not finite: {outcome.q.tolist()}")
            self.state.set(DiagnosticStatus.ERROR, "joint command not finite")
            return
        self._publish_command(pose.stamp_ns, outcome)
        self.counts["published"] += 1
        self._last_command_stamp_ns = pose.stamp_ns
        measured = self._fresh_measured()
        if measured is not None:
            self._publish_effector(measured[0], measured[1])
        else:
            self._publish_effector(outcome.q, pose.stamp_ns)
        self._last_accepted_ns = self._now_ns()
        self.holding = False
        self._report(pose.position, outcome)

    def _rest_at_measured(self) -> None:
        """Start the stream from rest at the measured joints (start-up, or the first target after a hold).

        Only here does the measurement enter the stage: in between, every command is limited
        from the previous one, so the stream stays continuous.
        """
        measured = self._fresh_measured()
        if measured is None:
            return
        period = self._measured_period
        interval = min(self.target_timeout, max(1e-3, period)) if period is not None else None
        self.stage.hold(measured[0], interval=interval or DEFAULT_START_INTERVAL)

    def _publish_command(self, stamp_ns: int, outcome: IkOutcome) -> None:
        names = self.joint_map
        if "joint_state" in self.outputs:
            self._command_publishers["joint_state"].publish(
                joint_state_to_msg(stamp_ns, names.arm_names, outcome.q)
            )
        if "forward_command" in self.outputs:
            if self.forward_interface == "velocity":
                values = outcome.velocity
            else:
                values = self._advanced(outcome, self.command_lead)
            self._command_publishers["forward_command"].publish(
                forward_command_msg(names.to_controller(values))
            )
        if "joint_trajectory" in self.outputs:
            msg = joint_trajectory_msg(
                names.controller_names,
                names.to_controller(self._advanced(outcome, self.command_lead)),
                self.trajectory_lead,
            )
            self._command_publishers["joint_trajectory"].publish(msg)

    def _advanced(self, outcome: IkOutcome, lead: float) -> np.ndarray:
        """q* advanced by ``lead`` [s] along its velocity, within the position limits. q* is the
        joints' target at the target's stamp; a forward controller applies it on arrival, a
        trajectory controller ``trajectory_lead`` after it, both later than that stamp by the
        pipeline's delay: ``command_lead`` is that whole delay, a fixed figure (a measured age
        per message would add its jitter to the stream)."""
        limits = self.arm.limits
        return np.clip(outcome.q + outcome.velocity * lead, limits.lower, limits.upper)

    def _publish_effector(self, q: np.ndarray, stamp_ns: int | None) -> None:
        """``ipk/effector_pose``: the tool pose in the body frame (origin C), forward kinematics of ``q``."""
        if stamp_ns is None:
            return
        position, rotation = self.arm.forward_pose(q)
        self._pose_publisher.publish(
            pose_to_msg(stamp_ns, self.body_frame, position, quaternion_of(rotation))
        )

    def _report(self, target: np.ndarray, outcome: IkOutcome) -> None:
        self.last_miss = outcome.miss_distance
        if outcome.resumed:
            self.counts["resumed from rest"] += 1
        lag = float(np.max(np.abs(outcome.q - outcome.solution)))
        lagging = outcome.step_limited and lag >= LAG_REPORT
        if outcome.step_limited:
            self.counts["step limited"] += 1
        if lagging:
            start = "resuming from rest after a hold: " if outcome.resumed else ""
            self.faults.warn(
                "limited|ipk/joint_command",
                f"ipk/joint_command: field position rate limited, {lag:.4g} rad behind the solution, "
                f"{start}{outcome.limit_text}",
            )
        self._settled = "target unreachable" if not outcome.reachable else "rate limited" if lagging else ""
        if not outcome.reachable:
            self.counts["unreachable"] += 1
            self.faults.warn(
                f"unreachable|{self.topic}",
                f"{self.topic}: field pose.position = {np.round(target, 6).tolist()} m (body) unreachable: "
                f"nearest reachable configuration commanded, miss distance {outcome.miss_distance:.4g} m",
            )
            self.state.set(DiagnosticStatus.WARN, "target unreachable: nearest reachable configuration")
        elif lagging:
            self.state.set(DiagnosticStatus.WARN, "joint rates limited: catching up with the target")
        else:
            self.state.set(DiagnosticStatus.OK, "solving")

    def _status_values(self) -> dict[str, str]:
        values = {k: str(v) for k, v in self.counts.items()}
        values["solver"] = self.stage.solver
        values["last miss distance [m]"] = f"{self.last_miss:.6g}"
        previous = self.stage.previous
        if previous is not None:
            values["last command [rad]"] = ", ".join(f"{v:.6f}" for v in previous)
        values["outputs"] = ", ".join(self.outputs)
        if self._measured is not None:
            values["joint_states age [s]"] = f"{(self._now_ns() - self._measured[2]) / NS_PER_S:.3f}"
        if self._last_accepted_ns is not None:
            values["since last target [s]"] = f"{(self._now_ns() - self._last_accepted_ns) / NS_PER_S:.3f}"
        rejection = self.state.last_rejection()
        if rejection is not None:
            values["last rejected input"] = rejection
        values[READY_KEY] = ready_text(self._not_ready())
        return values

    def _not_ready(self) -> str | None:
        """Why the chain should not start yet (None: ready)."""
        last = self._last_accepted_ns
        if last is None or self.holding or (self._now_ns() - last) / NS_PER_S > READY_AGE:
            return f"no ipk/joint_command published in the last {READY_AGE:g} s"
        if self._settled:
            return self._settled
        for name, publisher in self._command_publishers.items():
            if publisher.get_subscription_count() == 0:
                return f"no subscriber on {self._output_topics[name]}"
        return None


main = node_main(Ipk, "ipk")


if __name__ == "__main__":
    main()
