"""``ipk``: inverse kinematics (IPK of the paper's Fig. 3), body-frame target in, joint command out.

Topics
    in  ``cmt/target`` (PoseStamped, ``body_frame``, COMMAND QoS): P*, the
        effector target in the body frame with its origin at the vehicle centre
        C; only the position is used.
    out ``ipk/joint_command`` (JointState, COMMAND QoS): q* [rad] for each
        target, names from the URDF in joint order, ``header.stamp`` = the
        target's stamp (the time of the desired point it encodes), velocity
        and effort empty: the plant derives the derivatives from the stamped
        stream (:class:`~uvm_correction.core.control.ReferenceEstimator`),
        which is better conditioned than a per-message difference here.
    out ``status`` (DiagnosticArray, STATE QoS): 1 Hz and on change.

Behaviour (logic in :class:`~uvm_correction.core.ik_stage.IkStage`)
    Each target is solved on the branch nearest the previous command. An
    unreachable target gives the nearest reachable configuration (within the
    joint limits) and a throttled warning with the miss distance; nothing
    non-finite is ever published. A target whose frame is not ``body_frame``
    or which holds NaN/Inf is dropped with a throttled warning naming the
    topic, the field and the value.

Parameters (read-only): see :data:`PARAMETERS`.
"""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from uvm_correction.core.ik_stage import SOLVERS, IkStage
from uvm_correction.ros.arm_params import ARM_PARAMETERS, arm_from_parameters
from uvm_correction.ros.conversions import (
    NS_PER_S,
    bad_fields_text,
    joint_state_to_msg,
    pose_from_msg,
)
from uvm_correction.ros.params import ParameterSpec, declare_parameters
from uvm_correction.ros.qos import COMMAND_QOS
from uvm_correction.ros.runtime import main_entry
from uvm_correction.ros.status import StatusReporter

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
        False,
        "limit each joint's change to its URDF velocity limit times the stamp difference [-]",
        read_only=True,
    ),
    ParameterSpec("body_frame", "body", "frame id expected on cmt/target [-]", read_only=True),
    ParameterSpec(
        "world_frame",
        "world",
        "world frame id (not used by ipk; kept for one launch table) [-]",
        read_only=True,
    ),
)

WARN_THROTTLE = 1.0
"""[s] between two repeated warnings of one kind."""


class Ipk(Node):
    """Solves each cmt/target and publishes the joint command with the same stamp."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("ipk", **node_kwargs)
        p = declare_parameters(self, PARAMETERS)
        self.arm = arm_from_parameters(p)
        self.stage = IkStage(
            self.arm,
            solver=str(p["solver"]),
            max_joint_step=float(p["max_joint_step"]),  # type: ignore[arg-type]
            limit_velocity=bool(p["limit_velocity"]),
        )
        self.body_frame = str(p["body_frame"])
        self.counts = {"targets": 0, "published": 0, "unreachable": 0, "step limited": 0, "dropped": 0}
        self.last_miss = 0.0
        self._first_stamp_ns: int | None = None
        self._publisher = self.create_publisher(JointState, "ipk/joint_command", COMMAND_QOS)
        self.create_subscription(PoseStamped, "cmt/target", self._on_target, COMMAND_QOS)
        self.status = StatusReporter(self, self._status_values)
        self.status.update(DiagnosticStatus.WARN, "waiting for cmt/target")
        self.get_logger().info(
            f"{self.stage.solver} IK of {self.arm.urdf_path} mounted at {list(self.arm.mount_position)} m; "
            f"joints {list(self.arm.joint_names)}"
        )

    def _drop(self, why: str) -> None:
        self.counts["dropped"] += 1
        self.get_logger().warning(f"dropped cmt/target: {why}", throttle_duration_sec=WARN_THROTTLE)
        self.status.update(DiagnosticStatus.WARN, "dropping bad cmt/target messages")

    def _on_target(self, msg: PoseStamped) -> None:
        self.counts["targets"] += 1
        if msg.header.frame_id != self.body_frame:
            self._drop(f"field header.frame_id = {msg.header.frame_id!r}, expected {self.body_frame!r}")
            return
        bad = bad_fields_text(msg)
        if bad:
            self._drop(f"not finite: {bad}")
            return
        pose = pose_from_msg(msg)
        if self._first_stamp_ns is None:
            self._first_stamp_ns = pose.stamp_ns
        stamp_s = (pose.stamp_ns - self._first_stamp_ns) / NS_PER_S
        outcome = self.stage.solve(pose.position, stamp_s)
        try:
            command = joint_state_to_msg(pose.stamp_ns, self.arm.joint_names, outcome.q)
        except ValueError as exc:  # the builders refuse non-finite values
            self.get_logger().error(f"ipk/joint_command not published: {exc}", throttle_duration_sec=1.0)
            self.status.update(DiagnosticStatus.ERROR, "joint command not finite")
            return
        self._publisher.publish(command)
        self.counts["published"] += 1
        self.last_miss = outcome.miss_distance
        if outcome.step_limited:
            self.counts["step limited"] += 1
        if not outcome.reachable:
            self.counts["unreachable"] += 1
            self.get_logger().warning(
                f"cmt/target {pose.position.tolist()} m (body) unreachable: nearest reachable "
                f"configuration published, miss distance {outcome.miss_distance:.4g} m",
                throttle_duration_sec=WARN_THROTTLE,
            )
            self.status.update(DiagnosticStatus.WARN, "target unreachable: nearest configuration commanded")
        else:
            self.status.update(DiagnosticStatus.OK, "solving")

    def _status_values(self) -> dict[str, str]:
        values = {k: str(v) for k, v in self.counts.items()}
        values["solver"] = self.stage.solver
        values["last miss distance [m]"] = f"{self.last_miss:.6g}"
        previous = self.stage.previous
        if previous is not None:
            values["last command [rad]"] = ", ".join(f"{v:.6f}" for v in previous)
        return values


def main(args: list[str] | None = None) -> None:
    """Console entry point ``ipk``."""
    main_entry(Ipk, args)


if __name__ == "__main__":
    main()
