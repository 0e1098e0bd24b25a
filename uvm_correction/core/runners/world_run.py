"""One offline run on the physics world (the scenario's ``world:`` section, docs/world.md).

Per control tick ``t_k`` (the physics step is the control period):

* prescribed vehicle: stages 1-4 as :mod:`~uvm_correction.core.runners.simulator` computes
  them (the program, the vehicle's motion, what the correction knows of it, ``q*``), the
  vehicle body put on the motion's state before each step;
* free vehicle: the program's point ``P(t_k)``, the vehicle's pose as the engine has it at
  ``t_k`` (perfect sensors: the truth; with ``position_noise`` / ``attitude_noise`` the
  direct path's white noise, seeded; the estimator's sensor streams are not run on a free
  vehicle), ``P* = R^T (P - Pc)`` (or ``P`` uncorrected) and ``q*`` by the arm's IK
  warm-started from the tick before;
* the drive: ``paper``: the reference estimator and the scenario's CS give the voltage, the
  motor's torque ``N km / Ra u`` goes in (its reflected inertia and back-EMF damping are the
  engine's joint armature and damping); ``servo``: the arm's firmware servo takes ``q*`` at
  its own command rate and gives the torque;
* one engine step; the effector's world position is the engine's; the engine's effector
  against the package's FK is logged (largest gap over the run).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uvm_correction.core.arm.dynamics import BaseMotion
from uvm_correction.core.arm.serial_arm import SerialArm
from uvm_correction.core.correction.transform import correct
from uvm_correction.core.drives.actuator import joint_array
from uvm_correction.core.drives.control import (
    Controller,
    FeedforwardControl,
    ProportionalControl,
    Reference,
    ReferenceEstimator,
)
from uvm_correction.core.drives.engine_plant import PaperMotorDrive
from uvm_correction.core.drives.load_feedforward import LoadFeedforward
from uvm_correction.core.drives.servo import JointServo, ServoLimits, ServoParameters, arm_joint_inertia
from uvm_correction.core.rotation import rotation_matrix
from uvm_correction.core.runners.metrics import point_deviation
from uvm_correction.core.runners.online_sensors import OnlineSensors
from uvm_correction.core.runners.scenario import Scenario, measurement_rng
from uvm_correction.core.runners.simulator import (
    LEAD_IN,
    WARM_UP,
    RunResult,
    VehicleTrack,
    _Inputs,
    _inputs,
    make_controller,
)
from uvm_correction.core.runners.world_scenario import WorldSection
from uvm_correction.core.vehicle.sensor_model import NS_PER_S
from uvm_correction.core.world.config import JointDrive, WorldConfig
from uvm_correction.core.world.mujoco_world import MujocoWorld

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class WorldFigures:
    """What the engine adds to a run's figures."""

    fk_gap_max: float
    """[m] largest |engine's effector - the package's FK| over the run (body frame)."""
    vehicle_excursion_max: float
    """[m] largest distance of C from its start over the accuracy window."""
    vehicle_tilt_max: float
    """[rad] largest angle of the vehicle's attitude from its start over the window."""
    thrust_saturated_max: float
    """[s] longest time some thruster stayed at its limit."""
    real_time_factor: float
    """Simulated time over wall time."""
    ik_miss_max: float = 0.0
    """[m] largest distance the IK left to the target over the window (free vehicle; 0 prescribed)."""
    drive_limited_ticks: int = 0
    """Ticks in the window at which the drive clipped (servo torque or the CS's voltage)."""


def world_config(scenario: Scenario, section: WorldSection, drive: JointDrive) -> WorldConfig:
    """The engine's configuration of a scenario's ``world:`` section."""
    return WorldConfig(
        arm=scenario.arm_description(),
        vehicle=section.vehicle,
        timestep=scenario.control_period,
        integrator=section.integrator,
        arm_buoyancy=section.arm_buoyancy,
        vehicle_model=section.vehicle_model,
        sea=section.sea,
        station_keeping=section.station_keeping,
        drive=drive,
    )


def _angle(rotation: FloatArray) -> float:
    return float(math.acos(max(-1.0, min(1.0, (float(np.trace(rotation)) - 1.0) / 2.0))))


def _sensed(sensors: OnlineSensors, t: float, world: MujocoWorld) -> tuple[FloatArray, FloatArray]:
    """Measure the engine's vehicle at ``t``; the estimator's pose at ``t``."""
    tick_ns = round(t * NS_PER_S)
    position, rotation = world.vehicle_pose()
    _, rate = world.vehicle_twist()
    sensors.measure(tick_ns, position, rotation, rate, world.vehicle_specific_force_body())
    pose = sensors.pose(tick_ns)
    if pose is None:
        raise RuntimeError(f"the estimator has no state at t = {t:.3f} s (too few samples)")
    return pose


def _base_motion(world: MujocoWorld, prescribed: _Inputs | None, k: int) -> BaseMotion:
    """The vehicle's motion at tick ``k`` for the load feedforward: the prescribed motion's
    (what the vehicle is put on), else the engine's vehicle at rest in acceleration."""
    if prescribed is not None:
        truth = prescribed.truth
        return BaseMotion(
            prescribed.true_rotation[k],
            prescribed.body_rates[k],
            prescribed.body_accelerations[k],
            truth.velocity[k],
            truth.acceleration[k],
        )
    _, rotation = world.vehicle_pose()
    velocity, rate = world.vehicle_twist()
    return BaseMotion(rotation, rate, np.zeros(3), rotation @ velocity, np.zeros(3))


def _warm_up(
    world: MujocoWorld,
    sensors: OnlineSensors,
    start: float,
    q_hold: FloatArray,
    servo: JointServo | None,
    controller: Controller,
    motor: PaperMotorDrive,
    period: float,
) -> None:
    """``WARM_UP`` seconds before ``start``: the arm holding ``q_hold``, the sensors and the
    estimator running on the engine's vehicle (as the prescribed path's sensors run from then)."""
    ticks = round(WARM_UP / period)
    estimator = ReferenceEstimator(joints=len(q_hold))
    for i in range(ticks):
        t = start - (ticks - i) * period
        tick_ns = round(t * NS_PER_S)
        position, rotation = world.vehicle_pose()
        _, rate = world.vehicle_twist()
        sensors.measure(tick_ns, position, rotation, rate, world.vehicle_specific_force_body())
        sensors.pose(tick_ns)
        q, qd = world.joint_positions(), world.joint_velocities()
        if servo is not None:
            tau = servo.torque(t, q, qd, q_hold)
        else:
            estimator.add(t, q_hold)
            u = np.asarray(controller.voltage(estimator.reference(t), q, qd), dtype=np.float64)
            tau = motor.torque(u)
        world.step(tau)


def simulate_on_world(
    scenario: Scenario, *, corrected: bool = True, arm: SerialArm
) -> tuple[RunResult, WorldFigures]:
    """Run ``scenario`` on its ``world:`` (module text)."""
    started = time.perf_counter()
    section = scenario.world
    if section is None:
        raise ValueError("the scenario has no world: section")
    if abs(section.timestep - scenario.control_period) > 1e-12:
        raise ValueError(
            f"world.timestep {section.timestep} s must equal simulation.control_period "
            f"{scenario.control_period} s (one physics step per control tick)"
        )
    n = arm.dof
    actuators = scenario.joint_actuators(n)
    motor = PaperMotorDrive(actuators)
    servo_drive = section.drive == "servo"
    drive = (
        JointDrive() if servo_drive else JointDrive(tuple(motor.joint_armature), tuple(motor.joint_damping))
    )
    world = MujocoWorld(world_config(scenario, section, drive))
    free = section.vehicle == "free"

    period = scenario.control_period
    lead_ticks, run_ticks = round(LEAD_IN / period), round(scenario.duration / period)
    prescribed = None if free else _inputs(scenario, corrected, arm, fast=True)
    if prescribed is not None:
        times = prescribed.times
        program = prescribed.program
        q_start = prescribed.joint_targets[0]
    else:
        times = np.arange(-lead_ticks, run_ticks + 1) * period
        program = scenario.trajectory().sample_by_arc_length(times)
        q_start = arm.inverse_nearest(program.position[0])[0]
    count = len(times)
    world.reset(q_start)
    controller: FeedforwardControl | ProportionalControl | LoadFeedforward = make_controller(
        scenario, actuators
    )
    tick = [0]
    if not servo_drive and (section.load_feedforward != "none" or section.cs_integral):
        controller = LoadFeedforward(
            controller,
            arm,
            motor.torque_per_volt,
            joint_array(actuators, "voltage_limit"),
            lambda: _base_motion(world, prescribed, tick[0]),
            model=section.load_feedforward,
            buoyancy_ratio=section.arm_buoyancy,
            gravity=world.config.gravity,
            integral=section.cs_integral and isinstance(controller, FeedforwardControl),
            actuators=tuple(actuators),
        )
    estimator = ReferenceEstimator(joints=n)
    servo = None
    if servo_drive:
        servo = JointServo(
            ServoParameters(command_rate=section.servo_rate, bandwidth=section.servo_bandwidth),
            ServoLimits.from_joint_limits(arm.limits),
            arm_joint_inertia(arm.model, q_start),
            timestep=period,
        )
        servo.reset(q_start)
    rng = measurement_rng(scenario)
    noise = scenario.measurement

    effector = np.empty((count, 3))
    positions, targets, voltages = np.empty((count, n)), np.empty((count, n)), np.zeros((count, n))
    target_body = np.empty((count, 3))
    true_position, true_rotation = np.empty((count, 3)), np.empty((count, 3, 3))
    used_position, used_rotation = np.empty((count, 3)), np.empty((count, 3, 3))
    torques = np.empty((count, n))
    fk_gap, saturated_for, saturated_ticks, ik_miss = 0.0, 0.0, 0, 0.0
    q_previous = q_start
    sensors = None
    if free and noise.estimator:
        sensors = OnlineSensors(noise.sensor_parameters(), world.config.gravity, noise.blend_time)
        _warm_up(world, sensors, float(times[0]), q_start, servo, controller, motor, period)
    for k in range(count):
        t = float(times[k])
        tick[0] = k
        if prescribed is not None:
            truth = prescribed.truth
            rotation = prescribed.true_rotation[k]
            world.set_vehicle_state(
                truth.position[k],
                rotation,
                rotation.T @ truth.velocity[k],
                prescribed.body_rates[k],
                acceleration=truth.acceleration[k],
                angular_acceleration=prescribed.body_accelerations[k],
            )
            q_target = prescribed.joint_targets[k]
            target_body[k] = prescribed.target_body[k]
            track = prescribed.vehicle
            if track is not None:
                used_position[k], used_rotation[k] = track.position[k], track.rotation[k]
            else:
                used_position[k], used_rotation[k] = truth.position[k], rotation
        else:
            pc, rotation = world.vehicle_pose()
            measured_p, measured_r = pc, rotation
            if sensors is not None:
                measured_p, measured_r = _sensed(sensors, t, world)
            elif noise.position_noise > 0.0:
                measured_p = pc + rng.normal(0.0, noise.position_noise, 3)
            if sensors is None and noise.attitude_noise > 0.0:
                a = rng.normal(0.0, noise.attitude_noise, 3)
                measured_r = rotation @ rotation_matrix(a[0], a[1], a[2])
            used_position[k], used_rotation[k] = measured_p, measured_r
            goal = program.position[k]
            target_body[k] = (
                correct(goal[None, :], measured_p[None, :], measured_r[None, :, :])[0] if corrected else goal
            )
            q_target, miss = arm.inverse_nearest(target_body[k], q_previous)
            if t >= 0.0:
                ik_miss = max(ik_miss, miss)
            q_previous = q_target
        p_now, r_now = world.vehicle_pose()
        true_position[k], true_rotation[k] = p_now, r_now
        q, qd = world.joint_positions(), world.joint_velocities()
        positions[k], targets[k] = q, q_target
        effector[k] = world.effector_pose_world()[0]
        fk_gap = max(fk_gap, world.fk_gap(arm))
        if servo is not None:
            tau = servo.torque(t, q, qd, q_target)
            saturated_ticks += t >= 0.0 and bool(np.any(servo.saturated))
        else:
            estimator.add(t, q_target)
            reference: Reference = estimator.reference(t)
            u = np.asarray(controller.voltage(reference, q, qd), dtype=float)
            saturated_ticks += t >= 0.0 and bool(np.any(controller.saturated))
            voltages[k] = u
            tau = motor.torque(u)
        torques[k] = tau
        world.step(tau)
        saturated_for = max(saturated_for, world.thrust_saturated_for())

    keep = times >= 0.0
    trajectory = scenario.trajectory()
    path_error, _ = trajectory.distance_to_path(effector[keep], program.y[keep])
    stride = max(1, round(scenario.torque_period / period))
    rows = np.flatnonzero(keep)[::stride]
    start_p, start_r = true_position[keep][0], true_rotation[keep][0]
    excursion = float(np.max(np.linalg.norm(true_position[keep] - true_position[0], axis=1)))
    tilt = max(_angle(true_rotation[0].T @ r) for r in true_rotation[keep])
    del start_p, start_r
    wall = time.perf_counter() - started
    track = VehicleTrack(
        used_position[keep],
        used_rotation[keep],
        true_position[keep],
        true_rotation[keep],
        np.zeros((int(keep.sum()), 3)),
        np.zeros((int(keep.sum()), 3)),
    )
    result = RunResult(
        scenario=scenario.name,
        corrected=corrected,
        control_law="servo" if servo_drive else scenario.control_law,
        times=times[keep],
        desired=program.position[keep],
        effector=effector[keep],
        target_body=target_body[keep],
        joint_targets=targets[keep],
        joint_positions=positions[keep],
        voltages=voltages[keep],
        point_error=point_deviation(effector[keep], program.position[keep]),
        path_error=path_error,
        torque_times=times[rows],
        torques=torques[rows],
        saturated_ticks=saturated_ticks,
        wall_time=wall,
        vehicle=track if corrected else None,
        target_mode=arm.target_mode,
    )
    figures = WorldFigures(
        fk_gap_max=fk_gap,
        vehicle_excursion_max=excursion,
        vehicle_tilt_max=tilt,
        thrust_saturated_max=saturated_for,
        real_time_factor=float(times[-1] - times[0]) / wall,
        ik_miss_max=ik_miss,
        drive_limited_ticks=saturated_ticks,
    )
    return result, figures
