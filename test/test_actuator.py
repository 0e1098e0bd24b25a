"""Actuator model: parameters, exact ZOH discretisation, voltage limit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvm_correction.core.drives.actuator import ActuatorParameters, DiscreteActuator, discretize

PARAMS = ActuatorParameters()
K = PARAMS.gain
T1 = PARAMS.time_constant


def test_parameters_give_the_paper_values() -> None:
    assert math.isclose(K, 0.5, rel_tol=1e-15)
    assert math.isclose(T1, 0.05, rel_tol=1e-15)
    assert PARAMS.voltage_limit == 48.0


def test_parameters_reject_non_positive_values() -> None:
    with pytest.raises(ValueError, match="rotor_inertia"):
        ActuatorParameters(rotor_inertia=0.0)
    with pytest.raises(ValueError, match="voltage_limit"):
        ActuatorParameters(voltage_limit=math.nan)


def open_loop_step(u: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Analytic step response of W(s) from rest: q = k u (t - T1 (1 - e^-t/T1)), q' = k u (1 - e^-t/T1)."""
    decay = -math.expm1(-t / T1)
    return K * u * (t - T1 * decay), K * u * decay


@pytest.mark.parametrize("period", [1e-4, 1e-3, 5e-3, 0.02, 0.1])
def test_step_response_matches_the_analytic_open_loop_response(period: float) -> None:
    plant = DiscreteActuator(PARAMS, period, joints=3)
    u = np.array([1.0, -2.0, 5.0])
    q, w = np.zeros(3), np.zeros(3)
    steps = round(1.0 / period)
    worst = 0.0
    for n in range(1, steps + 1):
        q, w = plant.step(q, w, u)
        if n % max(1, steps // 50) == 0 or n == steps:
            q_exact, w_exact = open_loop_step(u, n * period)
            worst = max(worst, float(np.max(np.abs(q - q_exact))), float(np.max(np.abs(w - w_exact))))
    assert worst <= 1e-12
    assert plant.clip_count == 0


def euler_flow(x0: np.ndarray, u: float, h: float, substeps: int) -> np.ndarray:
    """Forward-Euler integration of the continuous model over h, for the columns of x0."""
    dt = h / substeps
    x = x0.astype(float).copy()
    for _ in range(substeps):
        q, w = x
        x = np.array([q + dt * w, w + dt * (-w + K * u) / T1])
    return x


@pytest.mark.parametrize("period", [1e-3, 0.05])
def test_a_and_b_match_a_fine_euler_integration(period: float) -> None:
    a, b = discretize(PARAMS, period)
    substeps = 20000
    free = euler_flow(np.eye(2), 0.0, period, substeps)  # columns: A e1, A e2
    forced = euler_flow(np.zeros((2, 1)), 1.0, period, substeps)[:, 0]  # B
    # Euler's global error is O(dt); dt = h / 20000.
    assert np.allclose(a, free, rtol=0.0, atol=2e-4 * period / T1)
    assert np.allclose(b, forced, rtol=2e-4, atol=0.0)
    # the structure of the exact solution
    assert a[0, 0] == 1.0 and a[1, 0] == 0.0
    assert a[1, 1] == pytest.approx(math.exp(-period / T1), rel=1e-15)


def test_b_keeps_its_precision_at_very_short_periods() -> None:
    h = 1e-7
    _, b = discretize(PARAMS, h)
    x = h / T1
    series = K * h * h / (2 * T1) * (1 - x / 3 + x * x / 12)
    assert b[0] == pytest.approx(series, rel=1e-14)


def test_voltage_is_clipped_and_reported() -> None:
    plant = DiscreteActuator(PARAMS, 1e-3, joints=3)
    reference = DiscreteActuator(PARAMS, 1e-3, joints=3)
    q, w = np.array([0.1, 0.2, 0.3]), np.array([0.0, 1.0, -1.0])
    got = plant.step(q, w, np.array([100.0, -1e6, 10.0]))
    expected = reference.step(q, w, np.array([48.0, -48.0, 10.0]))
    assert np.array_equal(got[0], expected[0]) and np.array_equal(got[1], expected[1])
    assert plant.clipped.tolist() == [True, True, False]
    assert plant.clip_count == 2
    plant.step(q, w, np.array([48.0, -48.0, 0.0]))  # at the limit is not clipping
    assert plant.clip_count == 2 and not plant.clipped.any()
    plant.reset_clip_count()
    assert plant.clip_count == 0


def test_steady_speed_under_the_limit_is_k_times_the_limit() -> None:
    plant = DiscreteActuator(PARAMS, 1e-3, joints=1)
    q, w = np.zeros(1), np.zeros(1)
    for _ in range(2000):  # 40 time constants
        q, w = plant.step(q, w, np.array([1000.0]))
    assert w[0] == pytest.approx(K * 48.0, rel=1e-12)


def test_shapes_and_values_are_checked() -> None:
    plant = DiscreteActuator(PARAMS, 1e-3, joints=3)
    with pytest.raises(ValueError, match="shape"):
        plant.step(np.zeros(2), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        plant.step(np.zeros(3), np.zeros(3), np.array([0.0, math.nan, 0.0]))
    with pytest.raises(ValueError, match="period"):
        DiscreteActuator(PARAMS, 0.0)


# -- a motor per joint ------------------------------------------------------------------------------

SHOULDER = ActuatorParameters(gear_ratio=160.0, rotor_inertia=3e-4, voltage_limit=24.0)
WRIST = ActuatorParameters(resistance=0.5, gear_ratio=60.0)


def test_each_joint_steps_as_its_own_motor() -> None:
    both = DiscreteActuator([SHOULDER, WRIST], 1e-3, joints=2)
    alone = [DiscreteActuator(p, 1e-3, joints=1) for p in (SHOULDER, WRIST)]
    q, w = np.array([0.1, -0.2]), np.array([0.0, 0.3])
    singles = [(q[j : j + 1].copy(), w[j : j + 1].copy()) for j in range(2)]
    for k in range(200):
        u = np.array([30.0 * math.sin(0.05 * k), -10.0 + 0.2 * k])  # the shoulder's 24 V limit is hit
        q, w = both.step(q, w, u)
        for j in range(2):
            singles[j] = alone[j].step(*singles[j], u[j : j + 1])
            assert q[j] == singles[j][0][0] and w[j] == singles[j][1][0]  # the same arithmetic
        assert both.clipped.tolist() == [bool(alone[0].clipped[0]), bool(alone[1].clipped[0])]
    assert both.clip_count == alone[0].clip_count + alone[1].clip_count > 0
    assert both.joint_zoh[1] == alone[1].joint_zoh[0] and both.advance(0.1, 0.2, 3.0, 1) == alone[1].advance(
        0.1, 0.2, 3.0
    )


def test_one_motor_per_joint_or_one_for_all() -> None:
    with pytest.raises(ValueError, match=r"one ActuatorParameters per joint \(3\), got 2"):
        DiscreteActuator([SHOULDER, WRIST], 1e-3, joints=3)
    assert DiscreteActuator(SHOULDER, 1e-3, joints=3).joint_params == (SHOULDER,) * 3
