"""The joint servo of real arms' firmware (core/drives/servo.py): limits, tracking, command-rate hold."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from uvm_correction.core.drives.servo import (
    JointServo,
    ServoLimits,
    ServoParameters,
    arm_joint_inertia,
    joint_inertia,
)

DT = 1e-3


def _limits(joints: int = 1, velocity: float = math.inf, effort: float = math.inf) -> ServoLimits:
    inf = np.full(joints, math.inf)
    return ServoLimits(-inf, inf, np.full(joints, velocity), np.full(joints, effort))


def _run(
    servo: JointServo,
    inertia: float,
    command: Callable[[float], np.ndarray | None],
    seconds: float,
    load: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One rigid joint (J q'' = tau + load), semi-implicit Euler at 1 ms as the engine steps."""
    q = np.zeros(1)
    qd = np.zeros(1)
    times, positions, velocities, torques = [], [], [], []
    for k in range(round(seconds / DT)):
        t = k * DT
        tau = servo.torque(t, q, qd, command(t))
        qd = qd + DT * (tau + load) / inertia
        q = q + DT * qd
        times.append(t + DT)
        positions.append(q[0])
        velocities.append(qd[0])
        torques.append(tau[0])
    return np.array(times), np.array(positions), np.array(velocities), np.array(torques)


def test_step_settles_without_overshoot_and_integral_removes_a_constant_load() -> None:
    inertia = 0.02
    limits = _limits(velocity=1.0, effort=2.0)  # 50 rad/s^2 for the setpoint on this inertia
    servo = JointServo(ServoParameters(command_rate=100.0, bandwidth=30.0), limits, [inertia])
    t, q, _, _ = _run(servo, inertia, lambda _t: np.array([0.1]), 1.0, load=-0.5)
    # A triple pole at -30 rad/s settles in about 6/30 = 0.2 s; under the load (0.5 N m, 25 rad/s^2
    # on this inertia) the integral takes it back to the command.
    assert abs(q[-1] - 0.1) < 1e-10  # measured 4.5e-12 rad
    assert q.max() < 0.1 + 1e-7  # measured overshoot 6e-9 rad
    settled = t[np.argmax(np.abs(q - 0.1) < 0.002)]
    assert 0.1 < settled < 0.35  # measured 0.18 s
    unloaded = JointServo(ServoParameters(command_rate=100.0, bandwidth=30.0), limits, [inertia])
    _, q, _, _ = _run(unloaded, inertia, lambda _t: np.array([0.1]), 1.0)
    assert q.max() < 0.1 + 5e-4  # measured overshoot 1.7e-4 rad


def test_ramp_commanded_at_100_hz_is_followed_without_the_staircase_lag() -> None:
    inertia = 0.02
    rate = 0.2  # [rad/s]
    ramp = lambda t: np.array([rate * t])  # noqa: E731 - the host's stream at the physics' times
    extrapolate = JointServo(ServoParameters(command_rate=100.0), _limits(), [inertia])
    hold = JointServo(ServoParameters(command_rate=100.0, interpolation="hold"), _limits(), [inertia])
    t, q_extrapolated, _, _ = _run(extrapolate, inertia, ramp, 2.0)
    _, q_held, _, _ = _run(hold, inertia, ramp, 2.0)
    late = t > 1.0
    error_extrapolated = np.abs(q_extrapolated[late] - rate * t[late]).max()
    error_held = np.abs(q_held[late] - rate * t[late]).max()
    assert error_extrapolated < 1e-10  # measured 2.2e-12 rad
    # The staircase lags half a period on average (1 mrad at 0.2 rad/s and 100 Hz).
    assert 3e-4 < error_held < 3e-3  # measured 9.0e-4 rad
    assert error_extrapolated < error_held / 100


def test_speed_and_torque_limits_hold() -> None:
    inertia = 0.02
    servo = JointServo(ServoParameters(), _limits(velocity=0.5, effort=0.3), [inertia])
    _, q, qd, tau = _run(servo, inertia, lambda _t: np.array([1.0]), 4.0)
    assert np.abs(tau).max() <= 0.3  # measured 0.16 N m: the setpoint asks for half the limit
    assert servo.saturated.sum() == 0  # at rest at the end
    # The setpoint moves at the speed limit; the joint follows it within the loop's overshoot.
    assert qd.max() < 0.5 * 1.05  # measured 0.508 rad/s
    assert qd.max() > 0.5 * 0.98
    assert abs(q[-1] - 1.0) < 1e-9  # measured 0
    # A load beyond the torque limit: the torque stays on it, the joint gives way, nothing diverges.
    loaded = JointServo(ServoParameters(), _limits(velocity=0.5, effort=0.3), [inertia])
    _, q, _, tau = _run(loaded, inertia, lambda _t: np.array([0.0]), 1.0, load=-0.4)
    assert np.abs(tau).max() == 0.3 and loaded.saturated.all()
    assert np.isfinite(q).all() and q[-1] < -0.5  # sliding down under the 0.1 N m excess


def test_position_limits_bound_the_setpoint() -> None:
    limits = ServoLimits(np.array([-0.2]), np.array([0.2]), np.array([1.0]), np.array([2.0]))
    servo = JointServo(ServoParameters(), limits, [0.02])
    _, q, _, _ = _run(servo, 0.02, lambda _t: np.array([1.0]), 1.0)
    assert q.max() < 0.2 + 5e-4  # measured 1.6e-4 rad beyond (the setpoint itself stops on it)
    assert abs(q[-1] - 0.2) < 1e-9  # measured 4e-12 rad


def test_commands_are_sampled_at_the_command_rate_and_held_between_ticks() -> None:
    servo = JointServo(ServoParameters(command_rate=100.0, interpolation="hold"), _limits(), [0.02])
    q = np.zeros(1)
    servo.torque(0.0, q, q, np.array([0.0]))  # first tick at t = 0
    # A command arriving at 3 ms is not seen before the tick at 10 ms ...
    for k in range(1, 10):
        servo.torque(k * DT, q, q, np.array([0.5]))
        assert servo.sample is not None and servo.sample[0] == 0.0
    # ... and of the commands sent before a tick only the latest counts.
    servo.torque(0.010, q, q, np.array([0.7]))
    assert servo.sample is not None and servo.sample[0] == 0.7
    assert servo.sample_time == pytest.approx(0.010)
    servo.torque(0.015, q, q, np.array([0.9]))
    assert servo.sample is not None and servo.sample[0] == 0.7
    # After a stall of several periods the next sample sits on the grid.
    servo.torque(0.0437, q, q, np.array([0.3]))
    assert servo.sample_time == pytest.approx(0.040)


def test_velocity_mode_integrates_the_commanded_speed_within_the_limit() -> None:
    inertia = 0.02
    servo = JointServo(ServoParameters(mode="velocity"), _limits(velocity=0.4), [inertia])
    _, q, qd, _ = _run(servo, inertia, lambda _t: np.array([1.0]), 2.0)
    assert qd[-1] == pytest.approx(0.4, abs=1e-4)  # clipped from 1.0 rad/s
    assert q[-1] == pytest.approx(0.4 * 2.0, abs=1e-6)  # measured 0.8 - 2e-14


def test_bad_commands_are_dropped_and_the_last_good_one_held() -> None:
    servo = JointServo(ServoParameters(interpolation="hold"), _limits(joints=2), [0.02, 0.01])
    q = np.zeros(2)
    servo.torque(0.0, q, q, np.array([0.1, 0.2]))
    tau = servo.torque(0.01, q, q, np.array([math.nan, 0.0]))
    servo.torque(0.02, q, q, np.array([1.0]))
    assert servo.rejected == 2
    assert servo.sample is not None and servo.sample.tolist() == [0.1, 0.2]
    assert np.isfinite(tau).all()
    with pytest.raises(ValueError, match="joint state must be finite"):
        servo.torque(0.03, np.array([math.nan, 0.0]), q, None)
    with pytest.raises(ValueError, match="time went back"):
        servo.torque(0.0, q, q, None)


def test_no_command_holds_the_first_position_seen() -> None:
    servo = JointServo(ServoParameters(), _limits(), [0.02])
    q = np.array([0.3])
    tau = servo.torque(0.0, q, np.zeros(1), None)
    assert tau[0] == 0.0
    assert servo.setpoint is not None and servo.setpoint[0] == 0.3


def test_parameters_and_inertia_are_checked() -> None:
    with pytest.raises(ValueError, match="command_rate"):
        ServoParameters(command_rate=0.0)
    with pytest.raises(ValueError, match="mode"):
        ServoParameters(mode="torque")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="inertia"):
        JointServo(ServoParameters(), _limits(), [0.0])
    with pytest.raises(ValueError, match="without inertia"):
        joint_inertia(np.diag([1.0, 0.0]))


def test_gains_follow_each_joints_inertia_from_the_arm_model() -> None:
    from uvm_correction.core.arm.description import ArmDescription
    from uvm_correction.core.arm.serial_arm import SerialArm
    from uvm_correction.paths import config_file

    arm = SerialArm.from_description(ArmDescription(urdf=config_file("puma3.urdf")))
    q = np.array([0.0, 0.5, -1.5])
    inertia = arm_joint_inertia(arm.model, q)
    assert inertia.shape == (3,) and np.all(inertia > 0.0)
    # The waist carries the whole arm, the elbow only the forearm.
    assert inertia[0] > inertia[2]
    servo = JointServo(ServoParameters(bandwidth=20.0), ServoLimits.from_joint_limits(arm.limits), inertia)
    assert servo.kp == pytest.approx(3.0 * 20.0**2 * inertia)
    assert servo.limits.effort.tolist() == [60.0, 60.0, 60.0]
