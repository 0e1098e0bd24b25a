"""Offline simulator: the whole Fig. 3 loop in one process, deterministic and fast.

Per control tick ``t_k = k h`` (h = the scenario's control period):

1. FPS: the desired point P(t_k) of eq. (1), world frame.
2. NS + H: the vehicle's offset Pc and attitude as the correction knows them at t_k.
   By default (``measurement.estimator``) the sensor model produces the navigation
   fixes and IMU samples at their own rates, stamped and delivered late, and the
   vehicle-state estimator, fed every sample delivered by t_k, gives its smoothed
   pose at t_k (its prediction past the newest sample compensates the delays); the
   sensors run from ``WARM_UP`` seconds before the run so that the filter has
   settled. With ``estimator: false`` the motion sampled ``latency`` late at every
   tick, plus white noise, is used as measured (the direct path).
3. CMT: ``P* = R^T (P - Pc)`` (eq. 2), or ``P* = P`` without correction.
4. IPK: joint targets ``q*`` by the arm's closed-form IK, branch-continuous (an
   arm without a closed form: its numeric IK warm-started from the sample
   before; in ``pose`` mode with the tool's target rotation ``R* = R^T R_target``,
   ``R_target`` from ``trajectory.orientation_rpy``, or ``R_target`` itself
   without correction).
5. CS + actuators: the reference estimator turns the stream of ``q*`` into
   ``(q*, q*', q*'')`` as the plant node does, the control law gives the motor
   voltages, and the exact zero-order-hold actuator model advances the joints.
6. The effector's true world position ``Pk = Pc_true + R_true DK(q)`` and the
   deviations from P(t) and from the path curve; in pose mode also the angle
   [rad] of ``R_target^T R_true R_tool(q)``, the tool's orientation error.
   The joint torques are computed only when the URDF has inertials.

Stages 1-4 do not depend on the arm's state, so they are computed for the whole
run at once (vectorised over time); only stage 5 is stepped. The run starts
``lead_in`` seconds before t = 0 with the program held at its first point, so
that at t = 0 the arm is already holding that point on the drifting vehicle
(with correction) or holding it as if the vehicle were still (without); the
accuracy window is [0, duration].

Two code paths give the same run. :func:`simulate` is the fast one: eq. (1)
solved through its arc length, the IK's branch choice on whole arrays, the
reference estimator as a fixed filter, the control loop on plain floats per
joint (the joints are decoupled) and the torques' water forces for all
samples at once. :func:`simulate_reference` steps the library objects
(``ReferenceEstimator``, the controller, ``DiscreteActuator``,
``inverse_dynamics``) tick by tick, as the ROS nodes do; it is kept to check
the fast path against (same effector to ~1e-15 m).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from uvm_correction.core.arm.closed_form import arm_from_description
from uvm_correction.core.arm.dynamics import (
    BaseMotion,
    WaterProperties,
    _Links,
    _skews,
    _water_forces,
    floating_arm,
    inverse_dynamics,
)
from uvm_correction.core.arm.serial_arm import SerialArm
from uvm_correction.core.correction.law import weighted_series
from uvm_correction.core.correction.transform import correct, uncorrect
from uvm_correction.core.drives.actuator import ActuatorParameters, DiscreteActuator, joint_array
from uvm_correction.core.drives.control import (
    FeedforwardControl,
    ProportionalControl,
    Reference,
    ReferenceEstimator,
)
from uvm_correction.core.program.trajectory import TrajectorySamples
from uvm_correction.core.rotation import matrix_from_quaternion, rotation_matrix
from uvm_correction.core.runners.metrics import ErrorSummary, point_deviation, summarize
from uvm_correction.core.runners.scenario import Scenario, ScenarioError, measurement_rng
from uvm_correction.core.vehicle.estimator import EstimatorConfig, VehicleEstimator
from uvm_correction.core.vehicle.motion import VehicleMotion, VehicleSamples
from uvm_correction.core.vehicle.recorded import RecordedMotion
from uvm_correction.core.vehicle.sensor_model import NS_PER_S, SensorStreams, sensor_streams

FloatArray = np.ndarray
ProgressCallback = Callable[[int, int], None]

LEAD_IN = 1.0
"""[s] time before t = 0 during which the arm holds the path's first point."""

WARM_UP = 5.0
"""[s] the sensors and the estimator run this long before the lead-in starts."""


@dataclass(frozen=True)
class VehicleTrack:
    """The vehicle as the correction knew it at each tick, against the truth (world frame)."""

    position: FloatArray  # (N, 3) [m] the pose the correction used
    rotation: FloatArray  # (N, 3, 3)
    true_position: FloatArray  # (N, 3) [m]
    true_rotation: FloatArray  # (N, 3, 3)
    position_std: FloatArray  # (N, 3) [m] the estimator's own (zeros on the direct path)
    attitude_std: FloatArray  # (N, 3) [rad]
    rejected: int = 0  # samples the estimator gated out
    replays: int = 0  # samples re-run because an older one came after them

    def position_error(self) -> FloatArray:
        """(N,) [m] |estimated - true| of C."""
        return np.asarray(np.linalg.norm(self.position - self.true_position, axis=1))

    def attitude_error(self) -> FloatArray:
        """(N,) [rad] the angle of ``R_true^T R_estimated``."""
        relative = np.einsum("nji,njk->nik", self.true_rotation, self.rotation)
        cosine = np.clip((np.trace(relative, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
        return np.asarray(np.arccos(cosine))


@dataclass(frozen=True)
class RunResult:
    """Time series of one offline run (world frame unless said otherwise)."""

    scenario: str
    corrected: bool
    control_law: str
    times: FloatArray  # (N,) [s]
    desired: FloatArray  # (N, 3) P(t) [m]
    effector: FloatArray  # (N, 3) Pk(t) [m]
    target_body: FloatArray  # (N, 3) P*(t), body frame [m]
    joint_targets: FloatArray  # (N, joints) q* [rad]
    joint_positions: FloatArray  # (N, joints) q [rad]
    voltages: FloatArray  # (N, joints) [V]
    point_error: FloatArray  # (N,) |Pk - P| [m]
    path_error: FloatArray  # (N,) distance from Pk to the path curve [m]
    torque_times: FloatArray  # (M,) [s]
    torques: FloatArray  # (M, joints) joint torques by inverse dynamics [N m] (none without inertials)
    saturated_ticks: int
    wall_time: float  # [s] spent in simulate()
    vehicle: VehicleTrack | None = None  # the corrected runs' vehicle pose, over the window
    rotation_error: FloatArray | None = None  # (N,) [rad] tool orientation error, pose mode only
    target_mode: str = "position"

    def window(self, start: float = 0.0, end: float | None = None) -> tuple[float, float]:
        """The accuracy window, by default the program's run [0, duration]."""
        return (start, float(self.times[-1]) if end is None else end)

    def point_summary(self, window: tuple[float, float] | None = None) -> ErrorSummary:
        return summarize(self.times, self.point_error, window or self.window())

    def path_summary(self, window: tuple[float, float] | None = None) -> ErrorSummary:
        return summarize(self.times, self.path_error, window or self.window())


def make_controller(
    scenario: Scenario, actuator: ActuatorParameters | Sequence[ActuatorParameters]
) -> ProportionalControl | FeedforwardControl:
    """The scenario's control law (see README: CS law and gains)."""
    if scenario.control_law == "proportional":
        return ProportionalControl(scenario.proportional_gain, actuator)
    return FeedforwardControl(actuator, scenario.control_period)


def load_arm(scenario: Scenario) -> SerialArm:
    """The scenario's arm (ArmDescriptionError, a ValueError, if its URDF does not fit the keys)."""
    return arm_from_description(scenario.arm_description())


def checked_motion(scenario: Scenario) -> VehicleMotion | RecordedMotion:
    """The scenario's vehicle motion; ScenarioError for a ``vehicle_bag`` whose bag was not read."""
    if scenario.vehicle_bag is not None and scenario.recording is None:
        raise ScenarioError(
            f"vehicle_bag: {scenario.vehicle_bag.bag} was not read "
            "(uvm_correction.bags.vehicle_bag.with_recording attaches it)"
        )
    return scenario.vehicle_motion


def navigation_streams(scenario: Scenario, start: float, end: float, gravity: float) -> SensorStreams:
    """What the estimator is fed: a recorded dive's own messages, or the sensor model's samples of the
    motion law in ``[start, end]`` [s]."""
    if scenario.recording is not None:
        return scenario.recording.navigation
    motion = checked_motion(scenario)
    assert isinstance(motion, VehicleMotion), "a recorded motion comes with its recording"
    return sensor_streams(scenario.measurement.sensor_parameters(), motion, start, end, gravity)


def measured_vehicle(scenario: Scenario, times: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(Pc, R) as the navigation system and gyros report them at ``times``: the motion sampled
    ``latency`` late plus white noise, or for a recorded dive the newest recorded samples as delivered."""
    if scenario.recording is not None:
        position, quaternion = scenario.recording.direct(times)
        return position, matrix_from_quaternion(quaternion)
    measurement = scenario.measurement
    sensed = checked_motion(scenario).sample(times - measurement.latency)
    position, angles = sensed.position.copy(), sensed.angles.copy()
    rng = measurement_rng(scenario)
    if measurement.position_noise > 0.0:
        position += rng.normal(0.0, measurement.position_noise, position.shape)
    if measurement.attitude_noise > 0.0:
        angles += rng.normal(0.0, measurement.attitude_noise, angles.shape)
    return position, rotation_matrix(angles[:, 0], angles[:, 1], angles[:, 2])


_EstimatedVehicle = tuple[FloatArray, FloatArray, FloatArray, FloatArray, int, int]
_ESTIMATES: dict[tuple[object, ...], _EstimatedVehicle] = {}
"""The last few runs' estimates: a scenario's corrected runs (two control laws) share them."""


def estimated_vehicle(
    scenario: Scenario, times: FloatArray, gravity: float = WaterProperties().gravity
) -> _EstimatedVehicle:
    """(Pc, R, position std, attitude std, rejected, replays) from the estimator at ``times``.

    The sensor model measures the scenario's motion from ``times[0] - WARM_UP``; at each tick
    the estimator is given every sample delivered by then (in delivery order) and its
    smoothed output at the tick is read. The result depends only on the measurement model,
    the motion, ``times`` and gravity, and is kept for the next run of the same (read only).
    """
    key = (
        scenario.measurement,
        scenario.vehicle_motion,
        scenario.recording,
        gravity,
        np.asarray(times).tobytes(),
    )
    if key not in _ESTIMATES:
        if len(_ESTIMATES) >= 4:
            del _ESTIMATES[next(iter(_ESTIMATES))]
        _ESTIMATES[key] = _estimate(scenario, times, gravity)
    return _ESTIMATES[key]


def _estimate(scenario: Scenario, times: FloatArray, gravity: float) -> _EstimatedVehicle:
    measurement = scenario.measurement
    params = measurement.sensor_parameters()
    start, end = float(times[0]) - WARM_UP, float(times[-1])
    streams = navigation_streams(scenario, start, end, gravity)
    changes = {} if measurement.blend_time is None else {"blend_time": measurement.blend_time}
    estimator = VehicleEstimator(EstimatorConfig.for_sensors(params, gravity=gravity, **changes))
    deliveries = streams.deliveries()
    count = len(times)
    position, quaternion = np.empty((count, 3)), np.empty((count, 4))
    position_std, attitude_std = np.empty((count, 3)), np.empty((count, 3))
    add, output = estimator.add, estimator.output
    j, total = 0, len(deliveries)
    for k, tick in enumerate(np.round(np.asarray(times) * NS_PER_S).astype(np.int64).tolist()):
        while j < total and deliveries[j].delivery_ns <= tick:
            add(deliveries[j])
            j += 1
        state = output(tick)
        if state is None:
            raise RuntimeError(f"the estimator has no state at t = {tick / NS_PER_S:.3f} s (too few samples)")
        position[k], quaternion[k] = state.position, state.quaternion
        position_std[k], attitude_std[k] = state.position_std, state.attitude_std
    rotation = matrix_from_quaternion(quaternion)
    for array in (position, rotation, position_std, attitude_std):
        array.flags.writeable = False
    return position, rotation, position_std, attitude_std, estimator.rejected, estimator.replays


@dataclass(frozen=True)
class _Inputs:
    """Stages 1-4 of one run: everything that does not depend on the arm's state."""

    times: FloatArray
    program: TrajectorySamples
    truth: VehicleSamples
    true_rotation: FloatArray  # (N, 3, 3)
    body_rates: FloatArray  # (N, 3) [rad/s], body frame
    body_accelerations: FloatArray  # (N, 3) [rad/s^2], body frame
    target_body: FloatArray
    joint_targets: FloatArray
    vehicle: VehicleTrack | None = None
    target_rotation: FloatArray | None = None  # (3, 3) world, pose mode


@dataclass(frozen=True)
class LoopRecord:
    """Stage 5 per tick: joint state at the tick, the voltage held after it, whether it clipped."""

    positions: FloatArray  # (N, joints) [rad]
    velocities: FloatArray  # (N, joints) [rad/s]
    voltages: FloatArray  # (N, joints) [V], clipped
    saturated: NDArray[np.bool_]  # (N,) any joint clipped


def _inputs(scenario: Scenario, corrected: bool, arm: SerialArm, fast: bool) -> _Inputs:
    """P(t), the vehicle's motion, P* and q* for the whole run (with its lead-in)."""
    period = scenario.control_period
    lead_ticks = round(LEAD_IN / period)
    run_ticks = round(scenario.duration / period)
    times = (np.arange(-lead_ticks, run_ticks + 1)) * period
    trajectory = scenario.trajectory()
    program = trajectory.sample_by_arc_length(times) if fast else trajectory.sample(times)
    truth = checked_motion(scenario).sample(times)
    true_rotation = truth.rotation()
    vehicle = None
    measured_rotation = None
    if corrected:
        if scenario.measurement.estimator:
            measured_position, measured_rotation, pstd, astd, rejected, replays = estimated_vehicle(
                scenario, times
            )
        else:
            measured_position, measured_rotation = measured_vehicle(scenario, times)
            pstd, astd, rejected, replays = np.zeros((len(times), 3)), np.zeros((len(times), 3)), 0, 0
        vehicle = VehicleTrack(
            measured_position, measured_rotation, truth.position, true_rotation, pstd, astd, rejected, replays
        )
        if scenario.measurement.estimator:  # CMT's law: weighted by the estimate's certainty
            target_body, _ = weighted_series(
                np.round(times * NS_PER_S).astype(np.int64),
                program.position,
                measured_position,
                measured_rotation,
                pstd,
                astd,
            )
        else:
            target_body = correct(program.position, measured_position, measured_rotation)
    else:
        target_body = program.position.copy()
    target_rotation = scenario.target_rotation() if arm.target_mode == "pose" else None
    rotations = None
    if target_rotation is not None:
        if measured_rotation is None:
            rotations = np.broadcast_to(target_rotation, (len(times), 3, 3))
        else:
            rotations = np.einsum("nji,jk->nik", measured_rotation, target_rotation)
    if fast:
        joint_targets = arm.inverse_many_vectorised(target_body, rotations=rotations)
    else:
        joint_targets = arm.inverse_many(target_body, rotations=rotations)
    return _Inputs(
        times,
        program,
        truth,
        true_rotation,
        truth.angular_velocity_body(),
        truth.angular_acceleration_body(),
        target_body,
        joint_targets,
        vehicle,
        target_rotation,
    )


def _torque_rows(scenario: Scenario, times: FloatArray) -> NDArray[np.intp]:
    """The ticks at which the joint torques are reported: every torque period from t = 0."""
    stride = max(1, round(scenario.torque_period / scenario.control_period))
    ticks = np.arange(len(times))
    rows: NDArray[np.intp] = ticks[(ticks % stride == 0) & (times >= 0.0)]
    return rows


def _base_motion(inputs: _Inputs, k: int) -> BaseMotion:
    truth = inputs.truth
    return BaseMotion(
        rotation=inputs.true_rotation[k],
        angular_velocity=inputs.body_rates[k],
        angular_acceleration=inputs.body_accelerations[k],
        linear_velocity=truth.velocity[k],
        linear_acceleration=truth.acceleration[k],
    )


def _result(
    scenario: Scenario,
    corrected: bool,
    arm: SerialArm,
    inputs: _Inputs,
    loop: LoopRecord,
    torques: FloatArray,
    started: float,
) -> RunResult:
    """Effector, deviations and the run's record over the accuracy window."""
    times, program, truth = inputs.times, inputs.program, inputs.truth
    keep = times >= 0.0
    rows = _torque_rows(scenario, times) if arm.has_inertials else np.zeros(0, dtype=np.intp)
    arm_positions = loop.positions[keep]
    rotation_error = None
    if inputs.target_rotation is None:
        tool_body = arm.forward_many(arm_positions)
    else:
        tool_body, tool_rotation = arm.forward_pose_many(arm_positions)
        relative = np.einsum(
            "ji,njk,nkl->nil", inputs.target_rotation, inputs.true_rotation[keep], tool_rotation
        )
        cosine = np.clip((np.trace(relative, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
        rotation_error = np.arccos(cosine)
    effector = uncorrect(tool_body, truth.position[keep], inputs.true_rotation[keep])
    trajectory = scenario.trajectory()
    path_error, _ = trajectory.distance_to_path(effector, program.y[keep])
    return RunResult(
        scenario=scenario.name,
        corrected=corrected,
        control_law=scenario.control_law,
        times=times[keep],
        desired=program.position[keep],
        effector=effector,
        target_body=inputs.target_body[keep],
        joint_targets=inputs.joint_targets[keep],
        joint_positions=arm_positions,
        voltages=loop.voltages[keep],
        point_error=point_deviation(effector, program.position[keep]),
        path_error=path_error,
        torque_times=times[rows] if len(rows) else np.zeros(0),
        torques=torques if len(rows) else np.zeros((0, arm.dof)),
        saturated_ticks=int(np.count_nonzero(loop.saturated)),
        wall_time=time.perf_counter() - started,
        vehicle=_window(inputs.vehicle, keep),
        rotation_error=rotation_error,
        target_mode=arm.target_mode,
    )


def _window(vehicle: VehicleTrack | None, keep: NDArray[np.bool_]) -> VehicleTrack | None:
    if vehicle is None:
        return None
    return VehicleTrack(
        vehicle.position[keep],
        vehicle.rotation[keep],
        vehicle.true_position[keep],
        vehicle.true_rotation[keep],
        vehicle.position_std[keep],
        vehicle.attitude_std[keep],
        vehicle.rejected,
        vehicle.replays,
    )


# --------------------------------------------------------------------------------------------
# The fast path.
# --------------------------------------------------------------------------------------------


def simulate(
    scenario: Scenario,
    *,
    corrected: bool = True,
    arm: SerialArm | None = None,
    progress: ProgressCallback | None = None,
    stepwise: bool = False,
) -> RunResult:
    """Run one scenario offline, with or without the correction: the fast path (see the module text),
    or with ``stepwise`` the library objects stepped tick by tick (slow; the check of the fast path)."""
    started = time.perf_counter()
    arm = arm if arm is not None else load_arm(scenario)
    inputs = _inputs(scenario, corrected, arm, fast=not stepwise)
    if stepwise:
        loop, torques = _step_by_tick(scenario, arm, inputs, progress)
        return _result(scenario, corrected, arm, inputs, loop, torques, started)
    if progress is not None:
        progress(0, len(inputs.times))
    actuators = scenario.joint_actuators(arm.dof)
    plant = DiscreteActuator(actuators, scenario.control_period, joints=arm.dof)
    controller = make_controller(scenario, actuators)
    estimator = ReferenceEstimator(joints=arm.dof)
    reference = estimator.reference_series(inputs.times, inputs.joint_targets)
    loop = track(controller, plant, reference, inputs.joint_targets[0], np.zeros(arm.dof))
    rows = _torque_rows(scenario, inputs.times) if arm.has_inertials else np.zeros(0, dtype=np.intp)
    gain, time_constant = _motor_constants(actuators)
    qdd = (gain * loop.voltages[rows] - loop.velocities[rows]) / time_constant
    torques = inverse_dynamics_series(
        arm, loop.positions[rows], loop.velocities[rows], qdd, inputs, rows, WaterProperties()
    )
    result = _result(scenario, corrected, arm, inputs, loop, torques, started)
    if progress is not None:
        progress(len(inputs.times), len(inputs.times))
    return result


def _motor_constants(
    actuators: Sequence[ActuatorParameters],
) -> tuple[float | FloatArray, float | FloatArray]:
    """(k, T1): floats when every joint has the same motor (the single-motor arithmetic kept), else (n,)."""
    if len(set(actuators)) == 1:
        return actuators[0].gain, actuators[0].time_constant
    return joint_array(actuators, "gain"), joint_array(actuators, "time_constant")


def per_joint(value: float | FloatArray, j: int) -> float:
    """Joint ``j``'s value of a per-joint quantity held as one float or one per joint."""
    return float(value) if isinstance(value, float | int) else float(value[j])


class JointLoop(NamedTuple):
    """One joint's loop over a run as plain floats, for the per-tick loops (:func:`joint_loop`)."""

    feedforward: list[float]
    """[V] per tick."""
    ref_q: list[float]
    """[rad] per tick."""
    ref_w: list[float]
    """[rad/s] per tick."""
    law: tuple[float, float, float]
    """(Kp [V/rad], Kd [V s/rad], voltage limit [V])."""
    zoh: tuple[float, float, float, float, float]
    """The drive's exact step (a00, a01, a11, b0, b1)."""


def joint_loop(
    j: int,
    feedforward: FloatArray,
    reference: tuple[FloatArray, FloatArray],
    gains: tuple[float | FloatArray, float | FloatArray],
    limit: float,
    zoh: tuple[float, float, float, float, float],
) -> JointLoop:
    """Joint ``j``'s :class:`JointLoop` from the (ticks, joints) feedforward and reference (q*, q*')
    and the per-joint or common gains (Kp, Kd)."""
    ref_q, ref_w = reference
    kp, kd = gains
    return JointLoop(
        feedforward[:, j].tolist(),
        ref_q[:, j].tolist(),
        ref_w[:, j].tolist(),
        (per_joint(kp, j), per_joint(kd, j), limit),
        zoh,
    )


def _loop_gains(
    controller: object,
) -> tuple[float | FloatArray, float | FloatArray, float | FloatArray] | None:
    """(Kp, Kd, feedforward acceleration gain) of a known linear control law, else None."""
    if isinstance(controller, FeedforwardControl):
        return controller.position_gain, controller.velocity_gain, controller.feedforward_acceleration_gain
    if isinstance(controller, ProportionalControl):
        return controller.gain, 0.0, 0.0
    return None


def track(
    controller: ProportionalControl | FeedforwardControl,
    plant: DiscreteActuator,
    reference: tuple[FloatArray, FloatArray, FloatArray],
    position: FloatArray,
    velocity: FloatArray,
    *,
    stepwise: bool = False,
) -> LoopRecord:
    """Close the loop over a whole reference series ``(q*, q*', q*'')`` (each (N, joints)).

    The same arithmetic, in the same order, as ``controller.voltage`` followed
    by ``plant.step`` at every tick, but on Python floats, one joint at a
    time (the joints are decoupled and the laws are per joint), without the
    per-call checks. The feedforward part does not depend on the state and is
    computed for all ticks at once. For proportional control Kd and the
    feedforward are 0 and add exact zeros. With ``stepwise`` (and for a law of
    unknown gains): ``controller.voltage`` and ``plant.step`` at every tick (the reference).
    """
    gains = None if stepwise else _loop_gains(controller)
    ref_q, ref_w, ref_a = reference
    if gains is None:
        count = ref_q.shape[0]
        positions, velocities, voltages = (np.empty_like(ref_q) for _ in range(3))
        saturated = np.zeros(count, dtype=bool)
        q, qd = np.array(position, dtype=float), np.array(velocity, dtype=float)
        for k in range(count):
            positions[k], velocities[k] = q, qd
            u = controller.voltage(Reference(ref_q[k], ref_w[k], ref_a[k]), q, qd)
            saturated[k] = bool(np.any(controller.saturated))
            voltages[k] = u
            q, qd = plant.step(q, qd, u)
        return LoopRecord(positions, velocities, voltages, saturated)
    kp, kd, acceleration_gain = gains
    if isinstance(controller, ProportionalControl):
        feedforward = np.zeros_like(ref_q)
        law_limit: float | FloatArray = controller.limit
    else:
        feedforward = (ref_w + acceleration_gain * ref_a) / controller.motor_gain
        law_limit = controller.limit
    count, joints = ref_q.shape
    positions, velocities, voltages = (np.empty((count, joints)) for _ in range(3))
    clipped = np.zeros((count, joints), dtype=bool)
    for j in range(joints):
        limit = min(per_joint(law_limit, j), plant.joint_params[j].voltage_limit)
        loop = joint_loop(j, feedforward, (ref_q, ref_w), (kp, kd), limit, plant.joint_zoh[j])
        columns = _track_joint(loop, float(position[j]), float(velocity[j]))
        positions[:, j], velocities[:, j], voltages[:, j], clipped[:, j] = columns
    return LoopRecord(positions, velocities, voltages, np.any(clipped, axis=1))


def _track_joint(
    loop: JointLoop, q: float, w: float
) -> tuple[list[float], list[float], list[float], list[bool]]:
    """One joint's loop: ``u = ff + Kp (q* - q) + Kd (q*' - q')`` clipped, then the exact ZOH step."""
    feedforward, ref_q, ref_w, (kp, kd, limit), (a00, a01, a11, b0, b1) = loop
    count = len(ref_q)
    qs, ws, us = [0.0] * count, [0.0] * count, [0.0] * count
    clipped = [False] * count
    for k in range(count):
        qs[k] = q
        ws[k] = w
        u = feedforward[k] + kp * (ref_q[k] - q) + kd * (ref_w[k] - w)
        if u > limit:
            u, clipped[k] = limit, True
        elif u < -limit:
            u, clipped[k] = -limit, True
        us[k] = u
        q, w = a00 * q + a01 * w + b0 * u, a11 * w + b1 * u
    return qs, ws, us, clipped


track_stepwise = partial(track, stepwise=True)
""":func:`track` by ``controller.voltage`` and ``plant.step`` at every tick (the reference)."""


def inverse_dynamics_series(
    arm: SerialArm,
    q: FloatArray,
    qd: FloatArray,
    qdd: FloatArray,
    inputs: _Inputs,
    rows: NDArray[np.intp],
    water: WaterProperties,
) -> FloatArray:
    """:func:`inverse_dynamics` in water at the ticks ``rows`` (M, joints), the water forces at once.

    Per sample only Pinocchio runs (kinematics, then RNEA with the external
    forces); the free-flyer state and the water forces of every link of
    every sample are numpy arrays, the forces by the same
    ``_water_forces`` on the links repeated M times.
    """
    count = len(rows)
    if count == 0:
        return np.zeros((0, arm.dof))
    fa = floating_arm(arm)
    model, data, ids = fa.model, fa.data, fa.links.joint_ids
    q_full, v_full, a_full = _free_flyer_states(
        fa.model.nq, fa.model.nv, fa.idx_q, fa.idx_v, q, qd, qdd, inputs, rows
    )
    gravity = np.array([0.0, 0.0, -water.gravity])
    model.gravity = pin.Motion(gravity, np.zeros(3))
    v_links, a_links, r_links = (np.empty((count, len(ids), *shape)) for shape in ((6,), (6,), (3, 3)))
    for i in range(count):
        pin.forwardKinematics(model, data, q_full[i], v_full[i], a_full[i])
        for n, j in enumerate(ids):
            v_links[i, n], a_links[i, n], r_links[i, n] = (
                data.v[j].vector,
                data.a[j].vector,
                data.oMi[j].rotation,
            )
    links = _repeated_links(fa.links, count)
    added_mass = np.tile(fa.added_mass(water), (count, 1, 1))
    forces = _water_forces(
        links,
        added_mass,
        v_links.reshape(-1, 6),
        a_links.reshape(-1, 6),
        r_links.reshape(-1, 3, 3),
        water,
        gravity,
    ).reshape(count, len(ids), 6)
    torques = np.empty((count, arm.dof))
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for i in range(count):
        for n, j in enumerate(ids):
            fext[j] = pin.Force(forces[i, n])
        torques[i] = pin.rnea(model, data, q_full[i], v_full[i], a_full[i], fext)[fa.idx_v]
    return torques


def _free_flyer_states(
    nq: int,
    nv: int,
    idx_q: list[int],
    idx_v: list[int],
    q: FloatArray,
    qd: FloatArray,
    qdd: FloatArray,
    inputs: _Inputs,
    rows: NDArray[np.intp],
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The vehicle + arm model's q, v and a at ``rows``, built as ``inverse_dynamics`` builds them."""
    truth = inputs.truth
    rotation = inputs.true_rotation[rows]
    omega = inputs.body_rates[rows]
    v_body = np.einsum("nji,nj->ni", rotation, truth.velocity[rows])
    q_full, v_full, a_full = np.zeros((len(rows), nq)), np.zeros((len(rows), nv)), np.zeros((len(rows), nv))
    q_full[:, 3:7] = [pin.Quaternion(r).coeffs() for r in rotation]
    v_full[:, :3], v_full[:, 3:6] = v_body, omega
    a_full[:, :3] = np.einsum("nji,nj->ni", rotation, truth.acceleration[rows]) - np.einsum(
        "nij,nj->ni", _skews(omega), v_body
    )
    a_full[:, 3:6] = inputs.body_accelerations[rows]
    q_full[:, idx_q], v_full[:, idx_v], a_full[:, idx_v] = q, qd, qdd
    return q_full, v_full, a_full


def _repeated_links(links: _Links, count: int) -> _Links:
    """The links' cylinders repeated ``count`` times, for one vectorised water-force call."""
    return _Links(
        joint_ids=links.joint_ids * count,
        mass=np.tile(links.mass, count),
        centre=np.tile(links.centre, (count, 1)),
        axis=np.tile(links.axis, (count, 1)),
        radius=np.tile(links.radius, count),
        length=np.tile(links.length, count),
    )


# --------------------------------------------------------------------------------------------
# The reference path.
# --------------------------------------------------------------------------------------------


simulate_reference = partial(simulate, stepwise=True)
""":func:`simulate` by stepping the library objects tick by tick (``stepwise=True``)."""


def _step_by_tick(
    scenario: Scenario, arm: SerialArm, inputs: _Inputs, progress: ProgressCallback | None
) -> tuple[LoopRecord, FloatArray]:
    """The loop and the torques of :func:`simulate` with ``stepwise``: ``controller.voltage`` and
    ``plant.step`` called tick by tick, the reference estimated sample by sample."""
    times, joint_targets = inputs.times, inputs.joint_targets
    period = scenario.control_period
    n = arm.dof
    actuators = scenario.joint_actuators(n)
    plant = DiscreteActuator(actuators, period, joints=n)
    controller = make_controller(scenario, actuators)
    gain, time_constant = _motor_constants(actuators)
    estimator = ReferenceEstimator(joints=n)

    count = len(times)
    positions = np.empty((count, n))
    velocities = np.empty((count, n))
    voltages = np.zeros((count, n))
    saturated = np.zeros(count, dtype=bool)
    q = joint_targets[0].copy()
    qd = np.zeros(n)
    torque_rows = set(_torque_rows(scenario, times).tolist()) if arm.has_inertials else set()
    torques: list[FloatArray] = []
    water = WaterProperties()
    report_every = max(1, count // 100)
    for k in range(count):
        positions[k], velocities[k] = q, qd
        estimator.add(float(times[k]), joint_targets[k])
        reference = estimator.reference(float(times[k]))
        u = controller.voltage(reference, q, qd)
        saturated[k] = bool(np.any(controller.saturated))
        voltages[k] = u
        if k in torque_rows:
            qdd = (gain * u - qd) / time_constant
            torques.append(inverse_dynamics(arm, q, qd, qdd, _base_motion(inputs, k), water))
        q, qd = plant.step(q, qd, u)
        if progress is not None and (k % report_every == 0 or k == count - 1):
            progress(k + 1, count)
    loop = LoopRecord(positions, velocities, voltages, saturated)
    return loop, np.asarray(torques) if torques else np.zeros((0, n))
