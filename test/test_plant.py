"""Arm plant stage: settling, tracking per control law, fixed grid, hold, command checks, limits."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from numpy.typing import ArrayLike

from uvm_correction.core.arm.closed_form import ArmModel, default_urdf_path
from uvm_correction.core.drives.actuator import ActuatorParameters
from uvm_correction.core.drives.control import FeedforwardControl, ProportionalControl
from uvm_correction.core.drives.plant import (
    ArmPlant,
    CommandResult,
    HoldReason,
    PlantLimits,
    PlantState,
    PointHistory,
    PoseHistory,
)
from uvm_correction.core.rotation import matrix_from_quaternion, quaternion_from_angles

H = 1e-3
PARAMS = ActuatorParameters()
JointPath = Callable[[float], np.ndarray]
"""q*(t) [rad] of time [s]."""


def feedforward_plant(**kwargs: Any) -> ArmPlant:
    return ArmPlant(FeedforwardControl(PARAMS, H), period=H, **kwargs)


def proportional_plant(gain: float, **kwargs: Any) -> ArmPlant:
    """A P-controlled plant at rest at q = 0 from t = 0."""
    return ArmPlant(
        ProportionalControl(gain, PARAMS),
        period=H,
        initial_position=np.zeros(3),
        start_time=0.0,
        **kwargs,
    )


def run_stream(plant: ArmPlant, q_of_t: JointPath, duration: float, command_period: float = H) -> list[float]:
    """Feed q*(t) every command_period, advance to each command time; return max |q - q*(t)| per step."""
    errors = []
    n = round(duration / command_period)
    for k in range(1, n + 1):
        t = k * command_period
        assert plant.command(t, q_of_t(t)).accepted
        plant.advance_to(t)
        errors.append(float(np.max(np.abs(plant.state().position - q_of_t(t)))))
    return errors


def test_horizon_waits_for_late_commands_up_to_wait() -> None:
    plant = feedforward_plant(command_timeout=0.25, initial_position=[0.0, 0.0, 0.0])
    plant.advance_to(0.0)
    assert plant.horizon(0.3, 0.25) == 0.3  # holding (no command yet): the clock
    assert plant.command(0.1, [0.0, 0.1, 0.0]).accepted and plant.command(0.11, [0.0, 0.1, 0.0]).accepted
    plant.advance_to(0.111)
    assert not plant.holding
    assert plant.horizon(0.115, 0.25) == pytest.approx(0.11)  # the newest command's stamp
    assert plant.horizon(0.5, 0.25) == pytest.approx(0.25)  # never more than wait behind
    assert plant.horizon(0.115, 0.0) == 0.115  # wait 0: the clock
    assert plant.horizon(0.105, 0.25) == 0.105  # never past the clock


def test_constant_command_settles_to_it() -> None:
    plant = feedforward_plant(initial_position=[0.0, 0.0, 0.0], start_time=0.0)
    target = np.array([0.2, -0.1, 0.3])
    errors = run_stream(plant, lambda t: target, 1.0)
    state = plant.state()
    assert errors[-1] < 1e-4
    assert np.max(np.abs(state.velocity)) < 1e-3
    assert math.isclose(state.time, 1.0, abs_tol=1e-12)


def test_ramp_is_tracked_far_better_with_feedforward_than_proportional() -> None:
    rate = np.array([0.3, -0.2, 0.5])

    def ramp(t: float) -> np.ndarray:
        return rate * t

    def steady_error(plant: ArmPlant) -> float:
        errors = run_stream(plant, ramp, 2.0)
        return max(errors[1000:])  # after the start-up transient

    ff = steady_error(feedforward_plant(initial_position=np.zeros(3), start_time=0.0))
    p = steady_error(proportional_plant(10.0))
    # P control lags a ramp by rate / (k kp) = 0.5 / 5 = 0.1 rad on the fastest joint.
    assert 0.09 < p < 0.11
    assert ff < 1e-6
    assert p / ff > 1e4


def test_sine_with_latency_is_compensated_by_the_extrapolated_reference() -> None:
    """Commands arrive 10 ms after their stamp; the reference is predicted to the plant's time."""
    latency = 0.010

    def q_star(t: float) -> np.ndarray:
        return 0.3 * np.sin(1.3 * t + np.array([0.0, 1.0, 2.0]))

    plant = feedforward_plant(initial_position=q_star(0.0), start_time=latency)
    worst = 0.0
    for k in range(1, 3001):
        now = latency + k * H
        plant.command(now - latency, q_star(now - latency))
        plant.advance_to(now)
        if now > 1.0:
            worst = max(worst, float(np.max(np.abs(plant.state().position - q_star(now)))))
    lag_without_compensation = 0.3 * 1.3 * latency  # |q*'| max times the latency
    assert worst < 0.05 * lag_without_compensation


def test_fixed_grid_is_independent_of_how_advance_to_calls_are_split() -> None:
    rng = np.random.default_rng(3)

    def build() -> ArmPlant:
        plant = feedforward_plant(initial_position=np.zeros(3), start_time=0.0, max_lead=2.0)
        for k in range(1, 601):
            t = k * 2e-3
            assert plant.command(t, 0.4 * np.sin(np.array([1.0, 2.0, 3.0]) * t)).accepted
        return plant

    one = build()
    assert one.advance_to(1.0) == 1000
    split = build()
    t, total = 0.0, 0
    while t < 1.0:
        t = min(1.0, t + float(rng.uniform(0.0, 7e-3)))
        total += split.advance_to(t)
    assert total == 1000
    a, b = one.state(), split.state()
    assert a.time == b.time
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.velocity, b.velocity)
    np.testing.assert_array_equal(a.voltage, b.voltage)


def test_grid_points_are_reached_without_drift() -> None:
    plant = feedforward_plant(initial_position=np.zeros(3), start_time=100.0)
    assert plant.advance_to(100.0 + 0.0099999) == 9
    assert plant.advance_to(100.0 + 0.01) == 1
    assert plant.advance_to(100.0 + 0.01) == 0
    assert plant.advance_to(99.0) == 0  # time never goes back
    assert math.isclose(plant.time, 100.01, abs_tol=1e-12)


def test_no_command_holds_the_initial_position() -> None:
    q0 = np.array([0.5, -0.3, 1.0])
    plant = feedforward_plant(initial_position=q0, start_time=0.0)
    plant.advance_to(1.0)
    state = plant.state()
    assert state.holding
    np.testing.assert_array_equal(state.position, q0)
    np.testing.assert_array_equal(state.velocity, np.zeros(3))
    np.testing.assert_array_equal(state.voltage, np.zeros(3))


def test_without_initial_position_the_first_command_is_the_initial_state() -> None:
    plant = feedforward_plant(start_time=0.0)
    assert not plant.initialized
    with pytest.raises(LookupError):
        plant.state()
    assert plant.advance_to(0.5) == 0  # no state: the grid moves on, no physics
    q0 = np.array([0.1, 0.2, 0.3])
    assert plant.command(0.5, q0).accepted
    np.testing.assert_array_equal(plant.state().position, q0)
    plant.advance_to(0.6)
    np.testing.assert_allclose(plant.state().position, q0, atol=1e-12)


def test_stream_that_stops_is_held_without_a_jump() -> None:
    plant = feedforward_plant(initial_position=np.zeros(3), start_time=0.0, command_timeout=0.05)
    rate = np.array([0.4, -0.4, 0.2])
    run_stream(plant, lambda t: rate * t, 1.0)
    at_stop = plant.state().position.copy()
    previous = at_stop.copy()
    biggest_step = 0.0
    for k in range(1, 1001):
        plant.advance_to(1.0 + k * H)
        q = plant.state().position
        biggest_step = max(biggest_step, float(np.max(np.abs(q - previous))))
        previous = q.copy()
    state = plant.state()
    assert state.holding
    assert np.max(np.abs(state.velocity)) < 1e-3
    assert np.all(np.abs(state.reference.velocity) == 0.0)
    # Held where the extrapolated reference stopped: at most timeout * rate beyond the last command.
    assert np.max(np.abs(state.position - at_stop)) < 0.05 * 0.4 + 1e-3
    assert biggest_step < 0.4 * H * 1.5  # never faster than the stream was moving


def test_out_of_order_duplicate_stale_future_and_invalid_commands_are_refused() -> None:
    plant = feedforward_plant(
        initial_position=np.zeros(3), start_time=0.0, command_timeout=0.05, max_lead=1.0
    )
    plant.advance_to(1.0)
    assert plant.command(1.0, [0.1, 0.1, 0.1]) is CommandResult.ACCEPTED
    assert plant.command(0.99, [0.2, 0.2, 0.2]) is CommandResult.OUT_OF_ORDER
    assert plant.command(1.0, [0.2, 0.2, 0.2]) is CommandResult.OUT_OF_ORDER
    assert plant.command(1.01, [math.nan, 0.0, 0.0]) is CommandResult.INVALID
    assert plant.command(1.01, [0.0, 0.0]) is CommandResult.INVALID
    assert plant.command(2.5, [0.0, 0.0, 0.0]) is CommandResult.FUTURE
    plant.advance_to(2.6)
    assert plant.command(1.5, [0.0, 0.0, 0.0]) is CommandResult.STALE  # more than max_age behind
    assert plant.accepted == 1
    assert plant.refused[CommandResult.OUT_OF_ORDER] == 2
    assert plant.refused[CommandResult.INVALID] == 2
    # The refused commands left no trace: the plant settled at the accepted one.
    np.testing.assert_allclose(plant.state().position, [0.1, 0.1, 0.1], atol=1e-4)


def test_position_and_velocity_limits_are_enforced() -> None:
    limits = PlantLimits(
        lower=np.array([-1.0, -1.0, -1.0]),
        upper=np.array([1.0, 0.5, 1.0]),
        velocity=np.array([3.0, 3.0, 0.5]),
        acceleration=np.array([20.0, 20.0, 20.0]),
    )
    plant = feedforward_plant(initial_position=np.zeros(3), start_time=0.0, limits=limits)
    top_speed = 0.0
    for k in range(1, 2001):
        t = k * H
        plant.command(t, [0.0, 2.0, 0.8])  # joint 2 beyond its limit; joint 3 a big step
        plant.advance_to(t)
        state = plant.state()
        assert np.all(state.position <= limits.upper) and np.all(state.position >= limits.lower)
        top_speed = max(top_speed, abs(float(state.velocity[2])))
    state = plant.state()
    assert math.isclose(state.position[1], 0.5, abs_tol=1e-3)  # reference clipped to the limit
    assert math.isclose(state.position[2], 0.8, abs_tol=1e-3)
    assert top_speed <= 0.5
    assert plant.limit_events > 0


def test_hard_stop_zeroes_the_velocity_into_it() -> None:
    limits = PlantLimits(np.full(3, -0.1), np.full(3, 0.1), np.full(3, 10.0), np.full(3, 100.0))
    # A proportional loop with a huge gain overshoots; the stop catches it.
    plant = proportional_plant(200.0, limits=limits)
    for k in range(1, 301):
        plant.command(k * H, [0.1, -0.1, 0.0])
        plant.advance_to(k * H)
        s = plant.state()
        assert np.all(np.abs(s.position) <= 0.1)
        assert np.all(np.isfinite(s.acceleration))
    assert plant.limit_events > 0


def test_outputs_give_the_actuator_acceleration_and_clipped_voltage() -> None:
    plant = feedforward_plant(initial_position=np.zeros(3), start_time=0.0)
    plant.command(1e-3, [3.0, 0.0, 0.0])  # a big step saturates joint 1
    plant.advance_to(2e-3)
    s = plant.state()
    assert s.voltage[0] == PARAMS.voltage_limit
    expected = (PARAMS.gain * s.voltage - s.velocity) / PARAMS.time_constant
    np.testing.assert_allclose(s.acceleration, expected, rtol=1e-12)


def test_long_gap_is_skipped_with_max_steps() -> None:
    plant = feedforward_plant(initial_position=np.zeros(3), start_time=0.0)
    assert plant.advance_to(100.0, max_steps=50) == 50
    assert plant.skipped_steps == 100_000 - 50
    assert math.isclose(plant.time, 100.0, abs_tol=1e-9)


def test_restart_rebases_the_grid_and_keeps_the_joints() -> None:
    plant = feedforward_plant(initial_position=np.zeros(3), start_time=10.0)
    plant.advance_to(10.5)
    assert plant.command(0.5, [0.2, 0.2, 0.2]) is CommandResult.STALE  # another clock, behind
    plant.restart(0.0)
    assert plant.time == 0.0
    assert plant.command(0.001, [0.2, 0.2, 0.2]).accepted
    plant.advance_to(1.0)
    np.testing.assert_allclose(plant.state().position, [0.2, 0.2, 0.2], atol=1e-4)


def test_point_history_interpolates_and_extrapolates_with_a_bound() -> None:
    h = PointHistory(size=4, max_extrapolation=0.1)
    with pytest.raises(LookupError):
        h.at(0.0)
    for t in (0.0, 0.1, 0.2):
        assert h.add(t, [t, 2 * t, 1.0])
    assert not h.add(0.3, [math.nan, 0.0, 0.0])
    np.testing.assert_allclose(h.at(0.15), [0.15, 0.3, 1.0])
    np.testing.assert_allclose(h.at(0.25), [0.25, 0.5, 1.0])
    np.testing.assert_allclose(h.at(5.0), [0.3, 0.6, 1.0])  # bounded
    np.testing.assert_allclose(h.at(-1.0), [0.0, 0.0, 1.0])
    assert h.add(0.05, [9.0, 9.0, 9.0])  # clock went back: history restarts
    np.testing.assert_allclose(h.at(1.0), [9.0, 9.0, 9.0])


def test_pose_history_slerps_and_extrapolates_the_rotation() -> None:
    h = PoseHistory(max_extrapolation=0.5)
    for t in (0.0, 0.1):
        assert h.add(t, [t, 0.0, 0.0], quaternion_from_angles(0.0, 2.0 * t, 0.0))
    assert not h.add(0.2, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0])
    for t in (0.05, 0.3):
        position, q = h.at(t)
        np.testing.assert_allclose(position, [t, 0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(
            matrix_from_quaternion(q),
            matrix_from_quaternion(quaternion_from_angles(0.0, 2.0 * t, 0.0)),
            atol=1e-12,
        )


def test_late_commands_within_max_age_are_kept_and_the_stream_resumes() -> None:
    plant = feedforward_plant(initial_position=np.zeros(3), start_time=0.0, command_timeout=0.1, max_age=1.0)
    rate = np.array([0.2, -0.1, 0.3])
    run_stream(plant, lambda t: rate * t, 1.0)
    plant.advance_to(1.25)  # the commands of (1.0, 1.25] are 250 ms late: the plant holds meanwhile
    assert plant.holding
    for k in range(1, 251):
        assert plant.command(1.0 + k * H, rate * (1.0 + k * H)).accepted
    errors = run_stream_from(plant, lambda t: rate * t, 1.25, 0.5)
    assert not plant.holding
    # The held reference lagged the stream by about rate * 0.15 s; the loop (20 rad/s) has caught up.
    assert max(errors) < 0.3 * 0.25
    assert errors[-1] < 1e-4


def run_stream_from(plant: ArmPlant, q_of_t: JointPath, start: float, duration: float) -> list[float]:
    errors = []
    for k in range(1, round(duration / H) + 1):
        t = start + k * H
        assert plant.command(t, q_of_t(t)).accepted
        plant.advance_to(t)
        errors.append(float(np.max(np.abs(plant.state().position - q_of_t(t)))))
    return errors


# --- limits from the URDF, hold and resume ------------------------------------------------------

URDF_LIMITS = PlantLimits.from_joint_limits(ArmModel.from_urdf(default_urdf_path(), [0.1, -0.2, 0.6]).limits)


def check_state_within(states: list[PlantState], limits: PlantLimits) -> None:
    """Positions, speeds and accelerations (model's and finite-difference) within ``limits``."""
    q = np.array([s.position for s in states])
    qd = np.array([s.velocity for s in states])
    assert np.all(q >= limits.lower) and np.all(q <= limits.upper)
    assert np.all(np.abs(qd) <= limits.velocity * (1 + 1e-12))
    assert np.all(np.abs(np.diff(qd, axis=0)) <= limits.acceleration * H * (1 + 1e-9))
    assert all(np.all(np.abs(s.acceleration) <= limits.acceleration * (1 + 1e-9)) for s in states)


def step_plant(
    plant: ArmPlant,
    start: float,
    duration: float,
    command: ArrayLike | Callable[[float], ArrayLike] | None = None,
) -> list[PlantState]:
    """Advance by H from ``start``, commanding ``command`` (array or callable of t) at each step."""
    states = []
    for k in range(1, round(duration / H) + 1):
        t = start + k * H
        if command is not None:
            q = command(t) if callable(command) else command
            plant.command(t, q)
        plant.advance_to(t)
        states.append(plant.state())
    return states


def test_urdf_limits_hold_for_a_command_beyond_them_and_a_step() -> None:
    lim = URDF_LIMITS
    np.testing.assert_array_equal(lim.velocity, [3.0, 3.0, 3.0])
    plant = feedforward_plant(initial_position=[0.0, 2.5, -2.0], start_time=0.0, limits=lim)
    # Joint 1: a 2 rad step; joint 2 beyond its upper limit (pi); joint 3 beyond its lower one (-2.9).
    states = step_plant(plant, 0.0, 1.5, np.array([2.0, 5.0, -4.0]))
    check_state_within(states, lim)
    np.testing.assert_allclose(states[-1].position, [2.0, math.pi, -2.9], atol=2e-3)
    assert max(abs(s.velocity[0]) for s in states) > 2.9  # the step was fast, at the speed limit
    assert plant.drive_limit_events > 0 and plant.limiter.engagements >= 3


def test_drive_limits_the_acceleration_even_of_a_violent_control_law() -> None:
    plant = proportional_plant(1000.0, limits=URDF_LIMITS)
    states = step_plant(plant, 0.0, 1.0, lambda t: np.full(3, 0.5 * math.sin(6.0 * t)))
    check_state_within(states, URDF_LIMITS)
    assert plant.drive_limit_events > 0


def test_hold_brakes_within_the_limits_and_stays_where_it_stops() -> None:
    plant = feedforward_plant(
        initial_position=np.zeros(3), start_time=0.0, limits=URDF_LIMITS, command_timeout=0.05
    )
    rate = np.array([1.5, -1.0, 0.5])
    states = step_plant(plant, 0.0, 1.0, lambda t: rate * t)
    assert plant.hold_reason is HoldReason.NONE
    states += step_plant(plant, 1.0, 1.0)
    check_state_within(states, URDF_LIMITS)
    assert plant.holding and plant.hold_reason is HoldReason.TIMEOUT
    references = np.array([s.reference.position for s in states[1000:]])
    moves = np.diff(references, axis=0) * np.sign(rate)
    assert np.all(moves >= 0.0)  # braking never turns back
    assert np.max(np.abs(np.diff([s.reference.velocity for s in states], axis=0))) <= 20.0 * H * (1 + 1e-9)
    final = states[-1]
    np.testing.assert_array_equal(final.reference.velocity, np.zeros(3))
    np.testing.assert_allclose(final.position, final.reference.position, atol=1e-6)
    # The reference ran on for command_timeout, then braked at half the acceleration limit.
    expected = rate * (1.0 + 0.05) + np.sign(rate) * rate**2 / (2 * 10.0)
    np.testing.assert_allclose(final.reference.position, expected, atol=2e-3)


def test_a_late_command_from_before_the_hold_does_not_end_it() -> None:
    plant = feedforward_plant(initial_position=np.zeros(3), start_time=0.0, command_timeout=0.05)
    step_plant(plant, 0.0, 0.5, np.array([0.2, 0.2, 0.2]))
    step_plant(plant, 0.5, 0.3)
    assert plant.holding
    held = plant.state().reference.position.copy()
    assert plant.command(0.6, [1.0, 1.0, 1.0]).accepted  # stamped 0.2 s before the plant's time
    states = step_plant(plant, 0.8, 0.3)
    assert plant.holding and plant.hold_reason is HoldReason.TIMEOUT
    for s in states:
        np.testing.assert_array_equal(s.reference.position, held)


def test_commands_resuming_far_away_are_reached_within_the_limits() -> None:
    plant = feedforward_plant(
        initial_position=np.zeros(3), start_time=0.0, limits=URDF_LIMITS, command_timeout=0.05
    )
    states = step_plant(plant, 0.0, 0.3, np.zeros(3))
    states += step_plant(plant, 0.3, 0.3)
    assert plant.holding
    far = np.array([1.0, -0.8, 0.6])
    resumed = step_plant(plant, 0.6, 1.2, lambda t: far + 0.2 * (t - 0.6))
    assert not plant.holding
    check_state_within(states + resumed, URDF_LIMITS)
    references = np.array([states[-1].reference.position, *[s.reference.position for s in resumed]])
    assert np.max(np.abs(np.diff(references, axis=0))) <= 3.0 * H * (1 + 1e-9)  # no step
    np.testing.assert_allclose(resumed[-1].position, far + 0.2 * 1.2, atol=1e-4)


def test_hold_reasons() -> None:
    plant = feedforward_plant(initial_position=np.zeros(3), start_time=0.0, command_timeout=0.05)
    assert plant.holding and plant.hold_reason is HoldReason.NO_COMMAND
    step_plant(plant, 0.0, 0.1, np.zeros(3))
    assert not plant.holding and plant.hold_reason is HoldReason.NONE
    step_plant(plant, 0.1, 0.1)
    assert plant.hold_reason is HoldReason.TIMEOUT
    plant.restart(0.0)
    assert plant.holding and plant.hold_reason is HoldReason.RESTART
    step_plant(plant, 0.0, 0.1)
    assert plant.hold_reason is HoldReason.RESTART  # only a fresh command ends it
    plant.advance_to(50.0, max_steps=0)
    assert plant.hold_reason is HoldReason.STALL


def test_command_timeout_can_change_at_run_time() -> None:
    plant = feedforward_plant(initial_position=np.zeros(3), start_time=0.0, command_timeout=0.05)
    with pytest.raises(ValueError):
        plant.set_command_timeout(0.0)
    assert plant.command_timeout == 0.05
    plant.set_command_timeout(2.0)
    assert plant.command_timeout == 2.0 and plant.max_age == 2.0 and plant.estimator.max_extrapolation == 2.0
    step_plant(plant, 0.0, 0.1, np.zeros(3))
    step_plant(plant, 0.1, 1.0)
    assert not plant.holding  # 1 s without a command is within the new timeout


def test_pose_history_extrapolation_bound_can_change() -> None:
    h = PoseHistory(max_extrapolation=0.1)
    for t in (0.0, 0.1):
        assert h.add(t, [t, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    h.max_extrapolation = 0.5
    np.testing.assert_allclose(h.at(1.0)[0], [0.6, 0.0, 0.0])
    with pytest.raises(ValueError):
        h.max_extrapolation = -1.0
    assert h.max_extrapolation == 0.5


def _arrival_run(delay: float, arrival_lag: np.ndarray) -> np.ndarray:
    """Positions after commands at 100 Hz, each handed over ``arrival_lag[k]`` s after its stamp."""
    plant = ArmPlant(
        FeedforwardControl(PARAMS, H), period=H, command_timeout=0.25, command_delay=delay, estimator_degree=3
    )
    stamps = np.arange(0.0, 1.0, 0.01)
    arrivals = np.maximum.accumulate(stamps + arrival_lag)  # one publisher, reliable: in order
    plant.advance_to(0.0)
    positions = []
    for k in range(stamps.size):
        plant.advance_to(float(arrivals[k]))
        plant.command(float(stamps[k]), np.array([0.3 * math.sin(2 * stamps[k]), 0.2 * stamps[k], -0.5]))
    for t in np.arange(1.0, 1.2, 0.01):
        plant.advance_to(float(t))
        positions.append(plant.state().position)
    return np.array(positions)


def test_command_delay_makes_the_arm_independent_of_arrival_times() -> None:
    rng = np.random.default_rng(3)
    jitter = rng.uniform(0.0, 0.015, 100)  # every command within 15 ms of its stamp
    prompt = np.full(100, 1e-4)
    with_delay = (_arrival_run(0.02, prompt), _arrival_run(0.02, jitter))
    np.testing.assert_array_equal(with_delay[0], with_delay[1])  # to the last bit
    without = (_arrival_run(0.0, prompt), _arrival_run(0.0, jitter))
    assert np.max(np.abs(without[0] - without[1])) > 1e-9  # arrival times show without the delay


def test_command_delay_must_be_below_the_command_timeout() -> None:
    with pytest.raises(ValueError, match="command_delay"):
        ArmPlant(FeedforwardControl(PARAMS, H), period=H, command_timeout=0.1, command_delay=0.1)


def test_each_joint_is_its_own_motor_and_control_loop() -> None:
    # Decoupled joints: a two-joint plant with a motor each moves each joint exactly as a one-joint
    # plant with that motor alone, through the CS, the drive windows and the limits.
    shoulder = ActuatorParameters(gear_ratio=160.0, rotor_inertia=3e-4, voltage_limit=24.0)
    wrist = ActuatorParameters(resistance=0.5, gear_ratio=60.0)

    def plant(params: list[ActuatorParameters], law: str) -> ArmPlant:
        joints = len(params)
        controller = (
            FeedforwardControl(params, H) if law == "feedforward" else ProportionalControl(None, params)
        )
        limits = PlantLimits(*(np.full(joints, v) for v in (-1.0, 1.0, 2.0, 20.0)))
        return ArmPlant(controller, period=H, actuator=params, limits=limits, joints=joints, start_time=0.0)

    def path(t: float) -> np.ndarray:
        return np.array([0.8 * math.sin(2.0 * t), -0.5 + 1.2 * t])  # joint 2 runs into its limit

    for law in ("feedforward", "proportional"):
        both, alone = plant([shoulder, wrist], law), [plant([p], law) for p in (shoulder, wrist)]
        for k in range(1, 1501):
            t = k * H
            both.command(t, path(t))
            both.advance_to(t)
            for j in range(2):
                alone[j].command(t, path(t)[j : j + 1])
                alone[j].advance_to(t)
                assert both.state().position[j] == alone[j].state().position[0], (law, k, j)
                assert both.state().velocity[j] == alone[j].state().velocity[0], (law, k, j)
        if law == "feedforward":
            assert 0.99 < both.state().position[1] <= 1.0  # the wrist stopped at its limit
    # and the two motors are different loops
    gains = FeedforwardControl([shoulder, wrist], H).position_gain
    assert isinstance(gains, np.ndarray) and gains[0] != gains[1]
