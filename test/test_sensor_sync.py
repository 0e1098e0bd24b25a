"""Plain tests of the measurement buffer: interpolation, slerp, extrapolation bound, order, ages."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvm_correction.core.rotation import (
    canonical_quaternion,
    matrix_from_quaternion,
    quaternion_from_angles,
    rotation_z,
)
from uvm_correction.core.vehicle.sensor_sync import (
    QUATERNION_NORM_TOLERANCE,
    QUATERNION_UNIT_TOLERANCE,
    Failure,
    SampleMode,
    SensorSync,
    integrate_body_rate,
    quaternion_from_rotation_vector,
    repair_quaternion,
    slerp,
)

MS = 1_000_000  # ns
S = 1_000_000_000


def _yaw_quaternion(angle: float) -> np.ndarray:
    return quaternion_from_angles(0.0, angle, 0.0)


def _same_rotation(q1: np.ndarray, q2: np.ndarray, tol: float = 1e-12) -> bool:
    return bool(np.allclose(canonical_quaternion(q1), canonical_quaternion(q2), atol=tol, rtol=0.0))


def test_position_interpolation_is_exact_for_linear_motion() -> None:
    velocity = np.array([0.3, -0.2, 0.05])
    start = np.array([1.0, 2.0, 3.0])
    sync = SensorSync(max_extrapolation=0.05)
    for k in range(10):
        stamp = 1 * S + k * 20 * MS
        assert sync.add_position(stamp, start + velocity * (stamp / S)).accepted
    for stamp in (1 * S + 7 * MS, 1 * S + 20 * MS, 1 * S + 133 * MS, 1 * S + 179_999_999):
        result = sync.position_at(stamp)
        assert result.ok, result.reason
        np.testing.assert_allclose(result.values[0], start + velocity * (stamp / S), rtol=0, atol=1e-12)
    assert sync.position_at(1 * S + 20 * MS).mode is SampleMode.EXACT
    assert sync.position_at(1 * S + 21 * MS).mode is SampleMode.INTERPOLATED


def test_slerp_midpoint_and_ends() -> None:
    q0, q1 = _yaw_quaternion(0.2), _yaw_quaternion(0.8)
    assert _same_rotation(slerp(q0, q1, 0.5), _yaw_quaternion(0.5))
    assert _same_rotation(slerp(q0, q1, 0.25), _yaw_quaternion(0.35))
    assert _same_rotation(slerp(q0, q1, 0.0), q0)
    assert _same_rotation(slerp(q0, q1, 1.0), q1)
    # q and -q: the shortest arc is taken whatever the sign.
    assert _same_rotation(slerp(q0, -q1, 0.5), _yaw_quaternion(0.5))
    # Nearly equal quaternions: no division by ~0.
    q2 = _yaw_quaternion(0.2 + 1e-13)
    assert np.all(np.isfinite(slerp(q0, q2, 0.5)))


def test_attitude_slerp_in_buffer_matches_constant_rate_rotation() -> None:
    rate = 0.7  # yaw rate [rad/s]: slerp is exact for a rotation at constant rate about a fixed axis
    sync = SensorSync()
    for k in range(5):
        stamp = k * 10 * MS
        assert sync.add_attitude(stamp, _yaw_quaternion(rate * stamp / S), [0.0, 0.0, rate]).accepted
    result = sync.attitude_at(15 * MS)
    assert result.ok and result.mode is SampleMode.INTERPOLATED
    assert _same_rotation(result.values[0], _yaw_quaternion(rate * 0.015))
    np.testing.assert_allclose(matrix_from_quaternion(result.values[0]), rotation_z(rate * 0.015), atol=1e-12)
    np.testing.assert_allclose(result.values[1], [0.0, 0.0, rate])


def test_slerp_of_a_general_rotation_at_the_midpoint() -> None:
    q0 = quaternion_from_angles(0.1, -0.3, 0.2)
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    q1 = integrate_body_rate(q0, axis, 0.6)  # 0.6 rad about a body axis
    mid = slerp(q0, q1, 0.5)
    assert _same_rotation(mid, integrate_body_rate(q0, axis, 0.3))


def test_extrapolation_within_bound_and_refused_beyond() -> None:
    sync = SensorSync(max_extrapolation=0.05, timeout=0.2)
    velocity = np.array([0.1, 0.0, -0.2])
    body_rate = np.array([0.0, 0.0, 0.5])
    for k in range(3):
        stamp = k * 20 * MS
        sync.add_position(stamp, velocity * stamp / S)
        sync.add_attitude(stamp, _yaw_quaternion(0.5 * stamp / S), body_rate)
    newest = 40 * MS
    inside = sync.sample_at(newest + 50 * MS)  # exactly at the bound
    assert inside.ok, inside.reason
    assert inside.estimate is not None
    assert inside.estimate.position_mode is SampleMode.EXTRAPOLATED
    assert inside.estimate.attitude_mode is SampleMode.EXTRAPOLATED
    np.testing.assert_allclose(inside.estimate.position, velocity * 0.09, atol=1e-12)
    assert _same_rotation(inside.estimate.quaternion, _yaw_quaternion(0.5 * 0.09))
    assert inside.estimate.position_age_s == pytest.approx(0.05)

    beyond = sync.sample_at(newest + 50 * MS + 1)
    assert not beyond.ok and beyond.estimate is None
    assert beyond.position.failure is Failure.EXTRAPOLATION_LIMIT
    assert beyond.attitude.failure is Failure.EXTRAPOLATION_LIMIT
    assert "extrapolation" in beyond.reason and "position" in beyond.reason

    stale = sync.sample_at(newest + 201 * MS)
    assert stale.position.failure is Failure.STALE
    assert "timeout" in stale.position.reason


def test_attitude_extrapolation_integrates_the_body_rate() -> None:
    q0 = quaternion_from_angles(0.05, 0.3, -0.1)
    w = np.array([0.2, -0.4, 0.9])
    sync = SensorSync(max_extrapolation=0.1)
    sync.add_attitude(0, q0, w)
    result = sync.attitude_at(40 * MS)
    assert result.ok and result.mode is SampleMode.EXTRAPOLATED
    expected = matrix_from_quaternion(q0) @ matrix_from_quaternion(quaternion_from_rotation_vector(w * 0.04))
    np.testing.assert_allclose(matrix_from_quaternion(result.values[0]), expected, atol=1e-12)


def test_position_extrapolation_needs_two_samples() -> None:
    sync = SensorSync(max_extrapolation=0.1)
    sync.add_position(0, [1.0, 2.0, 3.0])
    assert sync.position_at(0).ok
    result = sync.position_at(10 * MS)
    assert result.failure is Failure.TOO_FEW_SAMPLES


def test_out_of_order_and_duplicate_samples_are_refused() -> None:
    sync = SensorSync()
    assert sync.add_position(100 * MS, [0.0, 0.0, 0.0]).accepted
    late = sync.add_position(90 * MS, [9.0, 9.0, 9.0])
    assert not late.accepted and "out of order" in late.reason
    again = sync.add_position(100 * MS, [9.0, 9.0, 9.0])
    assert not again.accepted and "duplicate" in again.reason
    assert sync.position_count == 1
    np.testing.assert_array_equal(sync.position_at(100 * MS).values[0], [0.0, 0.0, 0.0])
    assert sync.add_attitude(5 * MS, [0, 0, 0, 1], [0, 0, 0]).accepted
    assert not sync.add_attitude(4 * MS, [0, 0, 0, 1], [0, 0, 0]).accepted


def test_bad_values_are_refused_with_a_reason() -> None:
    sync = SensorSync()
    assert "not finite" in sync.add_position(0, [math.nan, 0.0, 0.0]).reason
    assert "norm" in sync.add_attitude(0, [0.0, 0.0, 0.0, 0.0], [0, 0, 0]).reason
    assert "not finite" in sync.add_attitude(0, [0.0, 0.0, math.inf, 1.0], [0, 0, 0]).reason
    assert "angular velocity" in sync.add_attitude(0, [0, 0, 0, 1], [0, math.nan, 0]).reason
    assert sync.position_count == 0 and sync.attitude_count == 0
    # A slightly denormalised quaternion is accepted and normalised.
    assert sync.add_attitude(0, [0.0, 0.0, 0.0, 1.001], [0, 0, 0]).accepted
    np.testing.assert_allclose(sync.attitude_at(0).values[0], [0, 0, 0, 1])


def test_ages_and_missing_data() -> None:
    sync = SensorSync(max_extrapolation=0.05)
    assert sync.ages(0) == {"position": None, "attitude": None}
    empty = sync.sample_at(0)
    assert empty.position.failure is Failure.NO_DATA and empty.attitude.failure is Failure.NO_DATA
    sync.add_position(1 * S, [0, 0, 0])
    sync.add_attitude(1 * S + 30 * MS, [0, 0, 0, 1], [0, 0, 0])
    ages = sync.ages(1 * S + 50 * MS)
    assert ages["position"] == pytest.approx(0.05)
    assert ages["attitude"] == pytest.approx(0.02)
    assert sync.ages(1 * S)["attitude"] == pytest.approx(-0.03)
    before = sync.attitude_at(1 * S)
    assert before.failure is Failure.BEFORE_HISTORY


def test_history_is_pruned_but_keeps_two_samples() -> None:
    sync = SensorSync(history=0.1)
    for k in range(100):
        sync.add_position(k * 10 * MS, [k, 0, 0])
    assert sync.position_count == 11  # 0.1 s behind the newest, both ends included
    assert sync.position_at(0).failure is Failure.BEFORE_HISTORY
    sparse = SensorSync(history=0.1)
    sparse.add_position(0, [0, 0, 0])
    sparse.add_position(10 * S, [1, 0, 0])
    assert sparse.position_count == 2


def test_settings_are_checked() -> None:
    with pytest.raises(ValueError):
        SensorSync(max_extrapolation=-1.0)
    with pytest.raises(ValueError):
        SensorSync(timeout=0.0)
    with pytest.raises(ValueError):
        SensorSync(history=0.0)


def test_unit_quaternion_needs_no_repair() -> None:
    q = _yaw_quaternion(0.4)
    result = repair_quaternion(q * (1.0 + 0.5 * QUATERNION_UNIT_TOLERANCE))
    assert result.quaternion is not None and not result.repaired and result.reason == ""
    np.testing.assert_allclose(result.quaternion, q, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "scale", [1.0 + 0.5 * QUATERNION_NORM_TOLERANCE, 1.0 - 0.9 * QUATERNION_NORM_TOLERANCE]
)
def test_near_unit_quaternion_is_normalised_to_the_same_rotation(scale: float) -> None:
    q = _yaw_quaternion(0.4)
    result = repair_quaternion(q * scale)
    assert result.quaternion is not None and result.repaired
    assert "normalised" in result.reason and math.isclose(result.norm, scale, rel_tol=1e-12)
    assert math.isclose(float(np.linalg.norm(result.quaternion)), 1.0, abs_tol=1e-15)
    assert _same_rotation(result.quaternion, q)


@pytest.mark.parametrize(
    ("quaternion", "reason"),
    [
        ([0.0, 0.0, 0.0, 0.0], "zero quaternion"),
        ([0.0, 0.0, 0.0, 1.0 + 2 * QUATERNION_NORM_TOLERANCE], "is not 1"),
        ([0.0, 0.0, 0.0, 0.5], "is not 1"),
        ([math.nan, 0.0, 0.0, 1.0], "not finite"),
        ([0.0, math.inf, 0.0, 1.0], "not finite"),
        ([0.0, 0.0, 1.0], "4 elements"),
    ],
)
def test_bad_quaternion_is_refused(quaternion: list[float], reason: str) -> None:
    result = repair_quaternion(quaternion)
    assert result.quaternion is None and not result.repaired and reason in result.reason
