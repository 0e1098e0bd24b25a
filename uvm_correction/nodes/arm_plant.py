"""``arm_plant``: control system, actuators and arm (CS + actuators + arm of the paper's Fig. 3), simulated.

Topics
    in  ``ipk/joint_command`` (JointState, COMMAND QoS): q* [rad], stamped with
        the time of the desired point it encodes; matched to the URDF's joints
        by name (an empty name list means URDF order).
    in  ``truth/vehicle_pose`` (PoseStamped, ``world_frame``, SENSOR QoS): the
        true Pc and R, for the effector's world position and the inverse dynamics.
    in  ``truth/imu`` (Imu, ``body_frame``, SENSOR QoS): true body angular
        velocity and specific force ``f = R^T (a - g)``, ``g = (0, 0, -9.81)``
        m/s^2, for the inverse dynamics (its orientation is not used: the pose
        carries R).
    in  ``fps/target`` (PoseStamped, ``world_frame``, SENSOR QoS): P(t).
    out ``joint_states`` (JointState, STATE QoS): q, q' and the joint torques
        [N m] of :func:`~uvm_correction.core.dynamics.inverse_dynamics` (rigid
        body on the moving base plus water); stamp = the plant's grid time.
    out ``arm/effector_pose`` (PoseStamped, ``world_frame``, STATE QoS):
        ``P_k = Pc + R DK(q)`` with the truth pose brought to the plant's time;
        orientation = the effector frame's world orientation ``R R_eff(q)``.
    out ``arm/deviation`` (Vector3Stamped, ``world_frame``, STATE QoS):
        ``P_k - P(t)``; its norm is eps.
    out ``status`` (DiagnosticArray, STATE QoS): 1 Hz and on change.

Timing
    The physics runs in :class:`~uvm_correction.core.plant.ArmPlant` on the
    fixed grid of ``period`` (1 ms): a timer at ``publish_rate`` calls
    ``plant.advance_to(now)``, which takes every 1 ms step up to ``now``, then
    the node publishes. Callback jitter therefore never changes the physics,
    only how many steps one callback takes; a stall longer than 1 s is passed
    over at rest (``skipped steps`` in the status) instead of blocking.
    Measured on the development machine (rclpy, SingleThreadedExecutor, 5 s,
    one plant step ~0.15 ms): a 1 ms timer fired 976 times/s (2.4 % of ticks
    missed, 99th percentile interval 1.9 ms, worst 8 ms) for 47 % of a core; a
    5 ms timer fired 200 times/s (99th percentile 6.4 ms, worst 9 ms) for 22 %
    of a core; with catch-up both took exactly 1000 steps/s and the state
    published lags ``now`` by less than one period. So the coarse timer is kept.

Latency compensation
    Each q* enters the plant's reference estimator at its header stamp (not at
    its arrival), and the plant evaluates the estimator's fit at its own grid
    time, extrapolating up to ``command_timeout`` past the newest stamp. The
    command stream's delay through FPS -> CMT -> IPK -> here is thereby
    predicted away instead of showing as a lag of the arm. A gap longer than
    ``command_timeout`` freezes the reference at its position (no jump) with
    zero velocity: the arm holds.

World-side samples at the publish time (the plant's grid time t)
    truth pose: interpolated between the bracketing samples, or linearly
    extrapolated from the newest two (slerp for the rotation), at most
    ``max_extrapolation`` past the newest; P(t) from ``fps/target`` likewise
    (usually extrapolated by the transport delay, under 1 ms of motion).
    Base velocity = slope of the truth positions, base angular acceleration =
    slope of the IMU's angular velocity. Before any truth/imu, the torques are
    those of a base with the pose's rotation and no motion.

Initial state: ``initial_positions`` or, if empty, the first accepted command
(at rest); nothing is published on ``joint_states`` before. A clock that goes
back by more than 0.5 s (a restarted simulation) restarts the plant's grid.
Never NaN: inputs with NaN/Inf or a wrong frame are dropped with a throttled
warning naming topic, field and value, and the message builders refuse
non-finite values.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from numpy.typing import NDArray
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from uvm_correction.core.actuator import ActuatorParameters
from uvm_correction.core.control import Controller, FeedforwardControl, ProportionalControl
from uvm_correction.core.correction import uncorrect
from uvm_correction.core.dynamics import BaseMotion, WaterProperties, inverse_dynamics
from uvm_correction.core.plant import ArmPlant, PlantLimits, PointHistory, PoseHistory
from uvm_correction.core.rotation import canonical_quaternion, matrix_from_quaternion
from uvm_correction.ros.arm_params import ARM_PARAMETERS, arm_from_parameters
from uvm_correction.ros.conversions import (
    NS_PER_S,
    bad_fields_text,
    imu_from_msg,
    joint_state_from_msg,
    joint_state_to_msg,
    ns_to_stamp,
    pose_from_msg,
    pose_to_msg,
    require_finite,
)
from uvm_correction.ros.params import ParameterError, ParameterSpec, declare_parameters
from uvm_correction.ros.qos import COMMAND_QOS, SENSOR_QOS, STATE_QOS
from uvm_correction.ros.runtime import main_entry
from uvm_correction.ros.status import StatusReporter

FloatArray = NDArray[np.float64]

CONTROL_LAWS = ("feedforward", "proportional")
CLOCK_JUMP_BACK = 0.5
"""[s] a clock going back by more than this restarts the plant."""
MAX_COMMAND_AGE = 1.0
"""[s] a command stamped further behind the plant's time is refused as stale."""
MAX_CATCH_UP = 1.0
"""[s] of physics one timer callback integrates at most; the rest of a longer stall is skipped at rest."""
WARN_THROTTLE = 1.0

PARAMETERS = (
    ParameterSpec(
        "period", 0.001, "plant and control-system period h [s]", minimum=1e-4, maximum=0.05, read_only=True
    ),
    ParameterSpec(
        "publish_rate",
        200.0,
        "rate of the integration timer and of joint_states, arm/effector_pose, arm/deviation [Hz]",
        minimum=1.0,
        maximum=1000.0,
        read_only=True,
    ),
    ParameterSpec(
        "control_law",
        "feedforward",
        "CS: feedforward (model inverse + state feedback) or proportional (u = kp e) [-]",
        choices=CONTROL_LAWS,
        read_only=True,
    ),
    ParameterSpec(
        "proportional_gain",
        10.0,
        "kp of the proportional CS [V/rad]",
        minimum=1e-3,
        maximum=1e4,
        read_only=True,
    ),
    ParameterSpec(
        "feedforward_bandwidth",
        20.0,
        "natural frequency of the feedforward CS's critically damped feedback loop [rad/s]",
        minimum=0.1,
        maximum=500.0,
        read_only=True,
    ),
    ParameterSpec(
        "voltage_limit", 48.0, "motor voltage limit [V]", minimum=0.1, maximum=1000.0, read_only=True
    ),
    *ARM_PARAMETERS,
    ParameterSpec(
        "initial_positions",
        [],
        "initial joint positions [rad]; empty = the first command, holding still until then",
        minimum=-10.0,
        maximum=10.0,
        read_only=True,
        list_type="float",
    ),
    ParameterSpec(
        "command_timeout",
        0.1,
        "reference extrapolation bound past the newest command; beyond it the arm holds [s]",
        minimum=1e-3,
        maximum=1.0,
        read_only=True,
    ),
    ParameterSpec(
        "reference_window",
        5,
        "joint commands in the reference estimator's least-squares fit of q*, q*', q*'' [-]",
        minimum=3,
        maximum=100,
        read_only=True,
    ),
    ParameterSpec(
        "max_extrapolation",
        0.1,
        "bound of the extrapolation of the truth pose and of P(t) past their newest sample [s]",
        minimum=0.0,
        maximum=1.0,
        read_only=True,
    ),
    ParameterSpec("world_frame", "world", "frame id of world-frame topics [-]", read_only=True),
    ParameterSpec("body_frame", "body", "frame id of body-frame topics [-]", read_only=True),
)


def rotation_to_quaternion(rotation: FloatArray) -> FloatArray:
    """Unit quaternion (x, y, z, w), w >= 0, of a rotation matrix."""
    coeffs = np.array(pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs(), dtype=float)
    result: FloatArray = canonical_quaternion(coeffs / np.linalg.norm(coeffs))
    return result


class ArmPlantNode(Node):
    """Integrates CS + actuators on a fixed grid and publishes the arm's state (module text)."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("arm_plant", **node_kwargs)
        p = declare_parameters(self, PARAMETERS)
        self.arm = arm_from_parameters(p)
        self.joint_names = list(self.arm.joint_names)
        self.world_frame = str(p["world_frame"])
        self.body_frame = str(p["body_frame"])
        period = float(p["period"])  # type: ignore[arg-type]
        self.actuator = ActuatorParameters(voltage_limit=float(p["voltage_limit"]))  # type: ignore[arg-type]
        controller: Controller
        if p["control_law"] == "proportional":
            controller = ProportionalControl(float(p["proportional_gain"]), self.actuator)  # type: ignore[arg-type]
        else:
            bandwidth = float(p["feedforward_bandwidth"])  # type: ignore[arg-type]
            controller = FeedforwardControl(self.actuator, period, bandwidth)
        initial = [float(v) for v in p["initial_positions"]]  # type: ignore[attr-defined]
        if initial and len(initial) != len(self.joint_names):
            raise ParameterError(
                f"parameter 'initial_positions' = {initial}: "
                f"expected {len(self.joint_names)} values [rad] or none"
            )
        self.control_law = str(p["control_law"])
        self.plant = ArmPlant(
            controller,
            period=period,
            actuator=self.actuator,
            limits=PlantLimits.from_joint_limits(self.arm.limits),
            joints=len(self.joint_names),
            initial_position=initial or None,
            command_timeout=float(p["command_timeout"]),  # type: ignore[arg-type]
            max_age=max(MAX_COMMAND_AGE, float(p["command_timeout"])),  # type: ignore[arg-type]
            estimator_window=int(p["reference_window"]),  # type: ignore[call-overload]
        )
        self.max_catch_up_steps = max(1, round(MAX_CATCH_UP / period))
        extrapolation = float(p["max_extrapolation"])  # type: ignore[arg-type]
        self.truth = PoseHistory(max_extrapolation=extrapolation)
        self.body_rates = PointHistory(max_extrapolation=extrapolation)
        self.specific_force = PointHistory(max_extrapolation=extrapolation)
        self.desired = PointHistory(max_extrapolation=extrapolation)
        self.water = WaterProperties()
        self._epoch_ns: int | None = None
        self.counts = {"commands": 0, "dropped": 0, "ticks": 0, "published": 0}
        self.last_deviation = math.nan
        self.worst_interval = 0.0
        self._last_tick: float | None = None
        self._effort_error = ""

        self._joint_pub = self.create_publisher(JointState, "joint_states", STATE_QOS)
        self._pose_pub = self.create_publisher(PoseStamped, "arm/effector_pose", STATE_QOS)
        self._deviation_pub = self.create_publisher(Vector3Stamped, "arm/deviation", STATE_QOS)
        self.create_subscription(JointState, "ipk/joint_command", self._on_command, COMMAND_QOS)
        self.create_subscription(PoseStamped, "truth/vehicle_pose", self._on_truth_pose, SENSOR_QOS)
        self.create_subscription(Imu, "truth/imu", self._on_truth_imu, SENSOR_QOS)
        self.create_subscription(PoseStamped, "fps/target", self._on_desired, SENSOR_QOS)
        self.status = StatusReporter(self, self._status_values)
        self.status.update(DiagnosticStatus.WARN, "waiting for ipk/joint_command")
        self.timer_period = max(period, 1.0 / float(p["publish_rate"]))  # type: ignore[arg-type]
        self.create_timer(self.timer_period, self._on_timer)
        self.get_logger().info(
            f"{self.control_law} CS, h = {period * 1e3:g} ms, "
            f"publishing every {self.timer_period * 1e3:g} ms; joints {self.joint_names}"
        )

    # -- time ---------------------------------------------------------------------------------

    def _seconds(self, stamp_ns: int) -> float:
        """Seconds since the node's epoch (the first stamp or clock reading it saw)."""
        if self._epoch_ns is None:
            self._epoch_ns = int(stamp_ns)
        return (int(stamp_ns) - self._epoch_ns) / NS_PER_S

    def _stamp_ns(self, seconds: float) -> int:
        assert self._epoch_ns is not None
        return self._epoch_ns + round(seconds * NS_PER_S)

    # -- inputs -------------------------------------------------------------------------------

    def _drop(self, topic: str, why: str) -> None:
        self.counts["dropped"] += 1
        self.get_logger().warning(f"dropped {topic}: {why}", throttle_duration_sec=WARN_THROTTLE)

    def _checked(self, topic: str, msg: Any, frame: str | None) -> bool:
        if frame is not None and msg.header.frame_id != frame:
            self._drop(topic, f"field header.frame_id = {msg.header.frame_id!r}, expected {frame!r}")
            return False
        bad = bad_fields_text(msg)
        if bad:
            self._drop(topic, f"not finite: {bad}")
            return False
        return True

    def _on_command(self, msg: JointState) -> None:
        self.counts["commands"] += 1
        if not self._checked("ipk/joint_command", msg, None):
            return
        data = joint_state_from_msg(msg)
        if data.names and sorted(data.names) != sorted(self.joint_names):
            self._drop("ipk/joint_command", f"field name = {data.names}, expected {self.joint_names}")
            return
        if len(data.positions) != len(self.joint_names):
            self._drop("ipk/joint_command", f"field position has {len(data.positions)} values")
            return
        order = (
            [data.names.index(n) for n in self.joint_names]
            if data.names
            else list(range(len(data.positions)))
        )
        result = self.plant.command(self._seconds(data.stamp_ns), data.positions[order])
        if not result.accepted:
            self.get_logger().warning(
                f"ipk/joint_command stamped {data.stamp_ns} ns refused: {result.value} "
                f"(plant time {self._stamp_ns(self.plant.time) if self.plant.started else 'not started'})",
                throttle_duration_sec=WARN_THROTTLE,
            )

    def _on_truth_pose(self, msg: PoseStamped) -> None:
        if not self._checked("truth/vehicle_pose", msg, self.world_frame):
            return
        pose = pose_from_msg(msg)
        if not self.truth.add(self._seconds(pose.stamp_ns), pose.position, pose.quaternion):
            self._drop(
                "truth/vehicle_pose", f"field pose.orientation = {pose.quaternion.tolist()} is not a rotation"
            )

    def _on_truth_imu(self, msg: Imu) -> None:
        if not self._checked("truth/imu", msg, self.body_frame):
            return
        imu = imu_from_msg(msg)
        t = self._seconds(imu.stamp_ns)
        self.body_rates.add(t, imu.angular_velocity)
        self.specific_force.add(t, imu.linear_acceleration)

    def _on_desired(self, msg: PoseStamped) -> None:
        if not self._checked("fps/target", msg, self.world_frame):
            return
        pose = pose_from_msg(msg)
        self.desired.add(self._seconds(pose.stamp_ns), pose.position)

    # -- integration and output ---------------------------------------------------------------

    def _on_timer(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if now_ns <= 0:  # simulated time before the first /clock
            return
        now = self._seconds(now_ns)
        self.counts["ticks"] += 1
        if self._last_tick is not None:
            self.worst_interval = max(self.worst_interval, now - self._last_tick)
        self._last_tick = now
        plant = self.plant
        if plant.started and now < plant.time - CLOCK_JUMP_BACK:
            self.get_logger().warning(f"clock went back by {plant.time - now:.3f} s: plant restarted")
            plant.restart(now)
            for history in (self.truth, self.body_rates, self.specific_force, self.desired):
                history.clear()
        plant.advance_to(now, max_steps=self.max_catch_up_steps)
        if plant.initialized:
            self._publish()
        self._update_status()

    def _base_motion(self, t: float, rotation: FloatArray) -> BaseMotion:
        if len(self.body_rates) == 0:
            return BaseMotion(rotation=rotation)
        gravity = np.array([0.0, 0.0, -self.water.gravity])
        return BaseMotion(
            rotation=rotation,
            angular_velocity=self.body_rates.at(t),
            angular_acceleration=self.body_rates.rate(t),
            linear_velocity=self.truth.velocity(t) if len(self.truth) else np.zeros(3),
            linear_acceleration=rotation @ self.specific_force.at(t) + gravity,
        )

    def _efforts(self, t: float, rotation: FloatArray) -> FloatArray | None:
        state = self.plant.state()
        try:
            tau = inverse_dynamics(
                self.arm,
                state.position,
                state.velocity,
                state.acceleration,
                self._base_motion(t, rotation),
                self.water,
            )
            require_finite("effort", tau)
        except ValueError as exc:
            self._effort_error = str(exc)
            self.get_logger().error(f"joint torques not computed: {exc}", throttle_duration_sec=WARN_THROTTLE)
            return None
        self._effort_error = ""
        return np.asarray(tau, dtype=float)

    def _publish(self) -> None:
        state = self.plant.state()
        t = state.time
        stamp_ns = self._stamp_ns(t)
        have_truth = len(self.truth) > 0
        if have_truth:
            position, quaternion = self.truth.at(t)
            rotation = matrix_from_quaternion(quaternion)
        else:
            position, rotation = np.zeros(3), np.eye(3)
        efforts = self._efforts(t, rotation)
        try:
            self._joint_pub.publish(
                joint_state_to_msg(stamp_ns, self.joint_names, state.position, state.velocity, efforts)
            )
            self.counts["published"] += 1
            if not have_truth:
                return
            effector_body = self.arm.forward(state.position)
            effector_rotation = rotation @ np.asarray(self.arm.data.oMf[self.arm.effector_frame_id].rotation)
            effector = uncorrect(effector_body, position, rotation)
            self._pose_pub.publish(
                pose_to_msg(stamp_ns, self.world_frame, effector, rotation_to_quaternion(effector_rotation))
            )
            if len(self.desired) == 0:
                return
            deviation = effector - self.desired.at(t)
            require_finite("vector", deviation)
            msg = Vector3Stamped()
            msg.header.stamp = ns_to_stamp(stamp_ns)
            msg.header.frame_id = self.world_frame
            msg.vector.x, msg.vector.y, msg.vector.z = (float(v) for v in deviation)
            self._deviation_pub.publish(msg)
            self.last_deviation = float(np.linalg.norm(deviation))
        except ValueError as exc:
            self.get_logger().error(f"state not published: {exc}", throttle_duration_sec=WARN_THROTTLE)

    # -- status -------------------------------------------------------------------------------

    def _update_status(self) -> None:
        plant = self.plant
        if not plant.initialized:
            level, message = DiagnosticStatus.WARN, "waiting for ipk/joint_command"
        elif self._effort_error:
            level, message = DiagnosticStatus.ERROR, "joint torques not computed"
        elif plant.holding:
            level, message = DiagnosticStatus.WARN, "holding: no fresh ipk/joint_command"
        elif len(self.truth) == 0:
            level, message = DiagnosticStatus.WARN, "tracking; waiting for truth/vehicle_pose"
        elif len(self.desired) == 0:
            level, message = DiagnosticStatus.WARN, "tracking; waiting for fps/target"
        else:
            level, message = DiagnosticStatus.OK, "tracking"
        self.status.update(level, message)

    def _status_values(self) -> dict[str, str]:
        plant = self.plant
        values = {k: str(v) for k, v in self.counts.items()}
        values.update({f"refused ({r.name.lower()})": str(n) for r, n in plant.refused.items()})
        values["accepted commands"] = str(plant.accepted)
        values["control law"] = self.control_law
        values["steps"] = str(plant.steps)
        values["skipped steps"] = str(plant.skipped_steps)
        values["limit events"] = str(plant.limit_events)
        values["voltage clips"] = str(plant.actuator.clip_count)
        values["worst timer interval [s]"] = f"{self.worst_interval:.6f}"
        values["deviation [m]"] = f"{self.last_deviation:.6g}"
        values["truth/imu"] = "received" if len(self.body_rates) else "none: torques for a still base"
        if plant.initialized:
            state = plant.state()
            values["tracking error [rad]"] = (
                f"{float(np.max(np.abs(state.reference.position - state.position))):.3g}"
            )
        self.worst_interval = 0.0
        return values


def main(args: list[str] | None = None) -> None:
    """Console entry point ``arm_plant``."""
    main_entry(ArmPlantNode, args)


if __name__ == "__main__":
    main()
