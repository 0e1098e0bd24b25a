"""Offline simulator: the whole Fig. 3 loop in one process, deterministic and fast.

Per control tick ``t_k = k h`` (h = the scenario's control period):

1. FPS: the desired point P(t_k) of eq. (1), world frame.
2. NS + H: the vehicle's measured offset Pc and attitude (alpha, beta, gamma),
   optionally late by ``latency`` and noisy.
3. CMT: ``P* = R^T (P - Pc)`` (eq. 2), or ``P* = P`` without correction.
4. IPK: joint targets ``q*`` by the arm's closed-form IK, branch-continuous.
5. CS + actuators: the reference estimator turns the stream of ``q*`` into
   ``(q*, q*', q*'')`` as the plant node does, the control law gives the motor
   voltages, and the exact zero-order-hold actuator model advances the joints.
6. The effector's true world position ``Pk = Pc_true + R_true DK(q)`` and the
   deviations from P(t) and from the path curve.

Stages 1-4 do not depend on the arm's state, so they are computed for the whole
run at once (vectorised over time); only stage 5 is stepped. The run starts
``lead_in`` seconds before t = 0 with the program held at its first point, so
that at t = 0 the arm is already holding that point on the drifting vehicle
(with correction) or holding it as if the vehicle were still (without); the
accuracy window is [0, duration].
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from uvm_correction.core.actuator import ActuatorParameters, DiscreteActuator
from uvm_correction.core.arm import ArmModel
from uvm_correction.core.control import (
    FeedforwardControl,
    ProportionalControl,
    ReferenceEstimator,
)
from uvm_correction.core.correction import correct, uncorrect
from uvm_correction.core.dynamics import BaseMotion, WaterProperties, inverse_dynamics
from uvm_correction.core.metrics import ErrorSummary, point_deviation, summarize
from uvm_correction.core.rotation import rotation_matrix
from uvm_correction.core.scenario import Scenario, measurement_rng

FloatArray = np.ndarray
ProgressCallback = Callable[[int, int], None]

LEAD_IN = 1.0
"""[s] time before t = 0 during which the arm holds the path's first point."""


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
    joint_targets: FloatArray  # (N, 3) q* [rad]
    joint_positions: FloatArray  # (N, 3) q [rad]
    voltages: FloatArray  # (N, 3) [V]
    point_error: FloatArray  # (N,) |Pk - P| [m]
    path_error: FloatArray  # (N,) distance from Pk to the path curve [m]
    torque_times: FloatArray  # (M,) [s]
    torques: FloatArray  # (M, 3) joint torques by inverse dynamics [N m]
    saturated_ticks: int
    wall_time: float  # [s] spent in simulate()

    def window(self, start: float = 0.0, end: float | None = None) -> tuple[float, float]:
        """The accuracy window, by default the program's run [0, duration]."""
        return (start, float(self.times[-1]) if end is None else end)

    def point_summary(self, window: tuple[float, float] | None = None) -> ErrorSummary:
        return summarize(self.times, self.point_error, window or self.window())

    def path_summary(self, window: tuple[float, float] | None = None) -> ErrorSummary:
        return summarize(self.times, self.path_error, window or self.window())


def make_controller(
    scenario: Scenario, actuator: ActuatorParameters
) -> ProportionalControl | FeedforwardControl:
    """The scenario's control law (see README: CS law and gains)."""
    if scenario.control_law == "proportional":
        return ProportionalControl(scenario.proportional_gain, actuator)
    return FeedforwardControl(actuator, scenario.control_period)


def load_arm(scenario: Scenario) -> ArmModel:
    return ArmModel.from_urdf(
        scenario.urdf_path, scenario.mount_position, acceleration_limits=scenario.acceleration_limits
    )


def measured_vehicle(scenario: Scenario, times: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(Pc, R) as the navigation system and gyros report them at ``times``."""
    measurement = scenario.measurement
    sensed = scenario.vehicle_motion.sample(times - measurement.latency)
    position, angles = sensed.position.copy(), sensed.angles.copy()
    rng = measurement_rng(scenario)
    if measurement.position_noise > 0.0:
        position += rng.normal(0.0, measurement.position_noise, position.shape)
    if measurement.attitude_noise > 0.0:
        angles += rng.normal(0.0, measurement.attitude_noise, angles.shape)
    return position, rotation_matrix(angles[:, 0], angles[:, 1], angles[:, 2])


def simulate(
    scenario: Scenario,
    *,
    corrected: bool = True,
    arm: ArmModel | None = None,
    progress: ProgressCallback | None = None,
) -> RunResult:
    """Run one scenario offline, with or without the correction."""
    started = time.perf_counter()
    arm = arm if arm is not None else load_arm(scenario)
    period = scenario.control_period
    lead_ticks = round(LEAD_IN / period)
    run_ticks = round(scenario.duration / period)
    times = (np.arange(-lead_ticks, run_ticks + 1)) * period

    program = scenario.trajectory().sample(times)
    truth = scenario.vehicle_motion.sample(times)
    true_rotation = truth.rotation()
    body_rates, body_accelerations = truth.angular_velocity_body(), truth.angular_acceleration_body()
    if corrected:
        measured_position, measured_rotation = measured_vehicle(scenario, times)
        target_body = correct(program.position, measured_position, measured_rotation)
    else:
        target_body = program.position.copy()
    joint_targets = arm.inverse_many(target_body)

    actuator = ActuatorParameters(voltage_limit=scenario.voltage_limit)
    plant = DiscreteActuator(actuator, period, joints=3)
    controller = make_controller(scenario, actuator)
    estimator = ReferenceEstimator(joints=3)

    count = len(times)
    positions = np.empty((count, 3))
    voltages = np.zeros((count, 3))
    q = joint_targets[0].copy()
    qd = np.zeros(3)
    torque_stride = max(1, round(scenario.torque_period / period))
    torque_rows: list[int] = []
    torques: list[FloatArray] = []
    water = WaterProperties()
    saturated = 0
    report_every = max(1, count // 100)
    for k in range(count):
        positions[k] = q
        estimator.add(float(times[k]), joint_targets[k])
        reference = estimator.reference(float(times[k]))
        u = controller.voltage(reference, q, qd)
        saturated += bool(np.any(controller.saturated))
        voltages[k] = u
        if k % torque_stride == 0 and times[k] >= 0.0:
            qdd = (actuator.gain * u - qd) / actuator.time_constant
            base = BaseMotion(
                rotation=true_rotation[k],
                angular_velocity=body_rates[k],
                angular_acceleration=body_accelerations[k],
                linear_velocity=truth.velocity[k],
                linear_acceleration=truth.acceleration[k],
            )
            torque_rows.append(k)
            torques.append(inverse_dynamics(arm, q, qd, qdd, base, water))
        q, qd = plant.step(q, qd, u)
        if progress is not None and (k % report_every == 0 or k == count - 1):
            progress(k + 1, count)

    effector = uncorrect(arm.forward_many(positions), truth.position, true_rotation)
    point_error = point_deviation(effector, program.position)
    path_error, _ = scenario.trajectory().distance_to_path(effector, program.y)
    keep = times >= 0.0
    rows = np.asarray(torque_rows, dtype=int)
    return RunResult(
        scenario=scenario.name,
        corrected=corrected,
        control_law=scenario.control_law,
        times=times[keep],
        desired=program.position[keep],
        effector=effector[keep],
        target_body=target_body[keep],
        joint_targets=joint_targets[keep],
        joint_positions=positions[keep],
        voltages=voltages[keep],
        point_error=point_error[keep],
        path_error=path_error[keep],
        torque_times=times[rows] if len(rows) else np.zeros(0),
        torques=np.asarray(torques) if torques else np.zeros((0, 3)),
        saturated_ticks=saturated,
        wall_time=time.perf_counter() - started,
    )
