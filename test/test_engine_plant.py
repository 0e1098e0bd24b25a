"""The arm plant on a physics engine (core/drives/engine_plant.py), against a plain rigid-joint engine."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import ArrayLike

from uvm_correction.core.drives.actuator import ActuatorParameters
from uvm_correction.core.drives.control import FeedforwardControl
from uvm_correction.core.drives.engine_plant import EngineArmPlant, PaperMotorDrive
from uvm_correction.core.drives.plant import ArmPlant, HoldReason, PlantLimits
from uvm_correction.core.drives.servo import JointServo, ServoLimits, ServoParameters

H = 1e-3
JOINTS = 2


class RigidJoints:
    """Decoupled joints of inertia ``inertia + armature`` with viscous ``damping``: the engine's contract
    on the joint side, integrated as MuJoCo does (semi-implicit Euler, damping implicit)."""

    def __init__(self, inertia: ArrayLike, armature: ArrayLike = 0.0, damping: ArrayLike = 0.0) -> None:
        self.mass = np.asarray(inertia, dtype=float) + np.asarray(armature, dtype=float)
        self.damping = np.broadcast_to(np.asarray(damping, dtype=float), self.mass.shape).copy()
        self.q = np.zeros_like(self.mass)
        self.qd = np.zeros_like(self.mass)
        self.steps = 0
        self.resets = 0

    def reset(self, q0: ArrayLike) -> None:
        self.q = np.asarray(q0, dtype=float).copy()
        self.qd = np.zeros_like(self.q)
        self.resets += 1

    def step(self, joint_torque: ArrayLike) -> None:
        tau = np.asarray(joint_torque, dtype=float)
        self.qd = (self.mass * self.qd + H * tau) / (self.mass + H * self.damping)
        self.q = self.q + H * self.qd
        self.steps += 1

    def joint_positions(self) -> np.ndarray:
        return self.q.copy()

    def joint_velocities(self) -> np.ndarray:
        return self.qd.copy()


def _limits() -> PlantLimits:
    return PlantLimits(
        np.full(JOINTS, -3.0), np.full(JOINTS, 3.0), np.full(JOINTS, 3.0), np.full(JOINTS, 20.0)
    )


def _stream(t: float) -> list[float]:
    """A smooth joint program, commanded at 100 Hz."""
    return [0.2 * math.sin(1.5 * t), -0.1 + 0.15 * (1.0 - math.cos(2.0 * t))]


def _drive_both(builtin: ArmPlant, engine: ArmPlant, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    for plant in (builtin, engine):
        plant.command(0.0, _stream(0.0))
        plant.advance_to(0.0)
    builtin_q, engine_q = [], []
    for k in range(1, round(seconds * 100) + 1):
        t = k * 0.01
        for plant in (builtin, engine):
            plant.command(t, _stream(t))
            plant.advance_to(t)
        builtin_q.append(builtin.state().position)
        engine_q.append(engine.state().position)
    return np.array(builtin_q), np.array(engine_q)


def test_paper_drive_on_an_engine_without_load_is_the_builtin_plant() -> None:
    params = ActuatorParameters()
    drive = PaperMotorDrive([params] * JOINTS)
    # The motor alone (no link inertia): the engine's joint is W(s), integrated by Euler instead of exactly.
    engine = RigidJoints(np.zeros(JOINTS), drive.joint_armature, drive.joint_damping)
    common = dict(period=H, actuator=params, limits=_limits(), joints=JOINTS, estimator_degree=3)
    builtin = ArmPlant(FeedforwardControl(params, H, 20.0), **common)  # type: ignore[arg-type]
    on_engine = EngineArmPlant(FeedforwardControl(params, H, 20.0), engine, drive, **common)  # type: ignore[arg-type]
    assert drive.torque_per_volt[0] == pytest.approx(100 * 0.02 / 0.2)
    assert drive.joint_armature[0] == pytest.approx(100**2 * 1e-4)
    assert drive.joint_damping[0] == pytest.approx(100**2 * 0.02 * 0.02 / 0.2)
    q_builtin, q_engine = _drive_both(builtin, on_engine, 3.0)
    assert engine.steps == on_engine.steps == 3000
    assert engine.resets == 1  # the first command's state
    # Semi-implicit Euler against the exact discretisation the CS's model inverse is built for:
    # measured 1.8e-4 rad over the run, ...
    assert np.abs(q_engine - q_builtin).max() < 5e-4
    # ... 1.7e-5 rad from the program once started (the builtin plant's own: 2.6e-6 rad).
    program = np.array([_stream(0.01 * k) for k in range(1, 301)])
    assert np.abs(q_engine[100:] - program[100:]).max() < 5e-5


def test_paper_drive_with_a_link_load_feels_it_and_still_tracks() -> None:
    params = ActuatorParameters()
    drive = PaperMotorDrive([params] * JOINTS)
    engine = RigidJoints(np.full(JOINTS, 0.5), drive.joint_armature, drive.joint_damping)  # half the rotor's
    plant = EngineArmPlant(
        FeedforwardControl(params, H, 20.0),
        engine,
        drive,
        period=H,
        actuator=params,
        limits=_limits(),
        joints=JOINTS,
        estimator_degree=3,
    )
    builtin = ArmPlant(
        FeedforwardControl(params, H, 20.0),
        period=H,
        actuator=params,
        limits=_limits(),
        joints=JOINTS,
        estimator_degree=3,
    )
    q_builtin, q_engine = _drive_both(builtin, plant, 3.0)
    gap = np.abs(q_engine - q_builtin).max()
    assert 1e-3 < gap < 1.5e-2  # measured 5.1e-3 rad: the load the paper neglects, felt on the engine
    program = np.array([_stream(0.01 * k) for k in range(1, 301)])
    assert np.abs(q_engine[100:] - program[100:]).max() < 2e-3  # measured 7.4e-4 rad


def _servo_plant(engine: RigidJoints, rate: float = 100.0) -> EngineArmPlant:
    params = ActuatorParameters()
    limits = _limits()
    servo = JointServo(
        ServoParameters(command_rate=rate),
        ServoLimits(limits.lower, limits.upper, limits.velocity, np.full(JOINTS, 5.0)),
        engine.mass,
        timestep=H,
    )
    return EngineArmPlant(
        FeedforwardControl(params, H, 20.0),
        engine,
        servo,
        period=H,
        actuator=params,
        limits=limits,
        joints=JOINTS,
    )


def test_servo_drive_follows_a_100_hz_command_stream() -> None:
    engine = RigidJoints(np.array([0.02, 0.005]))
    plant = _servo_plant(engine)
    assert plant.drive_name == "servo"
    plant.command(0.0, _stream(0.0))
    plant.advance_to(0.0)
    errors = []
    for k in range(1, 301):
        t = k * 0.01
        plant.command(t, _stream(t))
        plant.advance_to(t)
        if t > 1.0:
            errors.append(np.abs(plant.state().position - _stream(t)).max())
    # The servo's first-order hold of 100 Hz samples: the stream's curvature over a period.
    assert max(errors) < 3e-4  # measured 8.7e-5 rad
    assert np.abs(plant.torque).max() <= 5.0
    assert plant.state().voltage.tolist() == [0.0, 0.0]


def _servo_tracking_error(sampling: str, phase: float) -> float:
    """Worst joint error [rad] after 1 s of the 100 Hz stream stamped ``phase`` s after the bus ticks."""
    engine = RigidJoints(np.array([0.02, 0.005]))
    plant = _servo_plant(engine)
    plant.servo_sampling = sampling
    plant.command(0.0, _stream(0.0))
    plant.advance_to(0.0)
    errors = []
    for k in range(0, 300):
        t = k * 0.01 + phase
        plant.command(t, _stream(t))
        plant.advance_to(t)
        if t > 1.0:
            errors.append(np.abs(plant.state().position - _stream(t)).max())
    return float(max(errors))


def test_servo_is_fed_the_stream_at_its_ticks_not_the_newest_command() -> None:
    # Commands stamped 6 ms after the servo's bus ticks: at each tick the newest is 4 ms old, and
    # forwarding it lags the arm by that (the stream at up to 0.3 rad/s); the stream sampled at the
    # tick does not lag (phases 0, 3, 6, 9 ms: newest 8.7e-5, 2.1e-3, 1.2e-3, 2.6e-4 rad; stream 8.7e-5
    # to 8.9e-5 rad).
    newest = _servo_tracking_error("newest", 0.006)
    stream = _servo_tracking_error("stream", 0.006)
    assert newest > 5e-4  # measured 1.16e-3 rad
    assert stream < 3e-4  # measured 8.8e-5 rad, as in phase
    with pytest.raises(ValueError, match="servo_sampling"):
        EngineArmPlant(
            FeedforwardControl(ActuatorParameters(), H, 20.0),
            RigidJoints(np.array([0.02, 0.005])),
            _servo_plant(RigidJoints(np.array([0.02, 0.005]))).drive,
            period=H,
            joints=JOINTS,
            servo_sampling="latest",
        )


def test_servo_drive_holds_the_last_command_when_the_stream_stops() -> None:
    engine = RigidJoints(np.array([0.02, 0.005]))
    plant = _servo_plant(engine)
    for k in range(0, 51):
        t = k * 0.01
        plant.command(t, _stream(t))
        plant.advance_to(t)
    heading = np.array(_stream(0.51))  # one command period past the last command, 0.5 s
    plant.advance_to(1.5)  # a second without commands
    assert plant.holding and plant.hold_reason is HoldReason.TIMEOUT
    state = plant.state()
    # Held where the stream's fit reached one period on, not carried on for command_timeout (that
    # was 0.029 rad): measured 2.8e-6 rad from the stream there (its fit's extrapolation error).
    assert np.abs(state.position - heading).max() < 1e-5
    assert np.abs(state.velocity).max() < 1e-9  # at rest: measured 6.5e-11 rad/s


def test_a_stall_passed_over_resets_the_engine_at_rest() -> None:
    engine = RigidJoints(np.array([0.02, 0.005]))
    plant = _servo_plant(engine)
    plant.command(0.0, _stream(0.0))
    plant.advance_to(0.0)
    plant.advance_to(0.5)
    resets = engine.resets
    plant.advance_to(5.0, max_steps=100)
    assert engine.resets == resets + 1
    assert plant.skipped_steps > 0
    assert np.isfinite(plant.state().position).all()
