"""The sensor model: rates, stamps and delays, noise statistics, bias and drift walks, outliers,
determinism, the per-sample class against the whole-stream function, presets and key checks."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from uvm_correction.core.rotation import Quaternion4, quaternion_log, quaternion_product
from uvm_correction.core.vehicle.motion import VehicleMotion
from uvm_correction.core.vehicle.sensor_model import (
    EXACT_VARIANCE,
    NS_PER_S,
    SensorModel,
    SensorParameterError,
    SensorParameters,
    load_sensor_preset,
    sensor_streams,
    true_imu,
)

MOTION = VehicleMotion.paper()
IDENTITY = (0.0, 0.0, 0.0, 1.0)
REST_FORCE = (0.0, 0.0, 9.81)


def _relative_angles(measured: list[Quaternion4], true: np.ndarray) -> np.ndarray:
    """Body-frame rotation vectors of ``true^-1 measured``."""
    return np.array(
        [
            quaternion_log(quaternion_product((-t[0], -t[1], -t[2], t[3]), m))
            for m, t in zip(measured, true.tolist(), strict=True)
        ]
    )


def test_perfect_sensors_report_the_truth_at_their_rates_and_stamps() -> None:
    params = SensorParameters()  # the paper preset's values
    streams = sensor_streams(params, MOTION, 0.0, 2.0)
    assert len(streams.nav) == 101 and len(streams.imu) == 201
    nav_stamps = np.array([f.stamp_ns for f in streams.nav])
    assert np.all(np.diff(nav_stamps) == NS_PER_S // 50) and nav_stamps[0] == 0
    assert all(f.delivery_ns == f.stamp_ns and not f.outlier for f in streams.nav)
    truth = MOTION.sample(nav_stamps / NS_PER_S).position
    np.testing.assert_allclose([f.position for f in streams.nav], truth, rtol=0.0, atol=1e-15)
    assert streams.nav[0].variance == (EXACT_VARIANCE,) * 3
    imu_times = np.array([s.stamp_ns for s in streams.imu]) / NS_PER_S
    exact = true_imu(MOTION, imu_times)
    np.testing.assert_allclose([s.quaternion for s in streams.imu], exact.quaternion, atol=1e-15)
    np.testing.assert_allclose([s.angular_velocity for s in streams.imu], exact.angular_velocity, atol=1e-15)
    np.testing.assert_allclose([s.specific_force for s in streams.imu], exact.specific_force, atol=1e-12)


def test_specific_force_at_rest_is_plus_gravity_on_body_z() -> None:
    exact = true_imu(VehicleMotion.still(), np.array([0.0, 1.0]))
    np.testing.assert_allclose(exact.specific_force, [[0.0, 0.0, 9.81]] * 2, atol=1e-15)


def test_latency_delays_delivery_and_keeps_the_measurement_stamp() -> None:
    params = SensorParameters(latency=0.05, nav_latency=0.3)
    streams = sensor_streams(params, MOTION, 0.0, 1.0)
    assert {f.delivery_ns - f.stamp_ns for f in streams.nav} == {300_000_000}
    assert {s.delivery_ns - s.stamp_ns for s in streams.imu} == {50_000_000}
    order = streams.deliveries()
    assert [s.delivery_ns for s in order] == sorted(s.delivery_ns for s in order)
    # across streams the stamps arrive out of order: a fix comes after newer IMU samples
    stamps = [s.stamp_ns for s in order]
    assert any(b < a for a, b in itertools.pairwise(stamps))


def test_latency_jitter_has_its_std_and_keeps_each_stream_in_order() -> None:
    params = SensorParameters(gyro_rate=50.0, latency=0.05, latency_jitter=0.002)
    streams = sensor_streams(params, MOTION, 0.0, 100.0)
    delays = np.array([s.delivery_ns - s.stamp_ns for s in streams.imu]) / NS_PER_S
    deliveries = [s.delivery_ns for s in streams.imu]
    assert deliveries == sorted(deliveries)
    # the samples are 20 ms apart, so the in-order rule seldom acts (5001 delays)
    assert abs(float(np.mean(delays)) - 0.05) < 0.001
    assert 0.0015 < float(np.std(delays)) < 0.0025


@pytest.mark.parametrize(
    ("key", "std"),
    [
        ("position_noise", 0.01),
        ("attitude_noise", 0.001),
        ("rate_noise", 0.002),
        ("acceleration_noise", 0.02),
    ],
)
def test_white_noise_has_the_stated_std(key: str, std: float) -> None:
    change: dict[str, Any] = {key: std}  # one float field of SensorParameters
    params = replace(SensorParameters(nav_rate=200.0, gyro_rate=200.0), **change)
    streams = sensor_streams(params, MOTION, 0.0, 25.0)  # 5001 samples: the std to ~1 %
    imu_times = np.array([s.stamp_ns for s in streams.imu]) / NS_PER_S
    exact = true_imu(MOTION, imu_times)
    if key == "position_noise":
        truth = MOTION.sample(np.array([f.stamp_ns for f in streams.nav]) / NS_PER_S).position
        errors = np.array([f.position for f in streams.nav]) - truth
        assert streams.nav[0].variance == (std * std,) * 3
    elif key == "attitude_noise":
        errors = _relative_angles([s.quaternion for s in streams.imu], exact.quaternion)
        assert streams.imu[0].orientation_variance == (std * std,) * 3
    elif key == "rate_noise":
        errors = np.array([s.angular_velocity for s in streams.imu]) - exact.angular_velocity
        assert streams.imu[0].rate_variance == (std * std,) * 3
    else:
        errors = np.array([s.specific_force for s in streams.imu]) - exact.specific_force
        assert streams.imu[0].force_variance == (std * std,) * 3
    np.testing.assert_allclose(np.std(errors, axis=0), std, rtol=0.05)
    np.testing.assert_allclose(np.mean(errors, axis=0), 0.0, atol=4.0 * std / math.sqrt(len(errors)))


def test_bias_random_walks_grow_as_the_square_root_of_time() -> None:
    walk, steps, dt_ns = 0.01, 100, 40_000_000  # 4 s at 25 Hz
    finals = []
    for seed in range(300):
        model = SensorModel(SensorParameters(gyro_bias_walk=walk, accel_bias_walk=2.0 * walk, seed=seed))
        for k in range(steps + 1):
            model.imu(k * dt_ns, IDENTITY, (0.0, 0.0, 0.0), REST_FORCE)
        finals.append((*model.gyro_bias, *model.accel_bias))
    spread = np.std(np.array(finals), axis=0)
    expected = walk * math.sqrt(steps * dt_ns / NS_PER_S)  # 0.02 rad/s after 4 s
    # 900 draws per quantity: the std to ~4 % (measured ratios 0.95-1.04)
    np.testing.assert_allclose(spread[:3], expected, rtol=0.15)
    np.testing.assert_allclose(spread[3:], 2.0 * expected, rtol=0.15)


def test_turn_on_biases_are_drawn_once_and_added() -> None:
    model = SensorModel(SensorParameters(gyro_bias=0.01, accel_bias=0.05, seed=7))
    bias_g, bias_a = model.gyro_bias, model.accel_bias
    assert all(b != 0.0 for b in (*bias_g, *bias_a))
    for k in range(3):
        sample = model.imu(k * 10_000_000, IDENTITY, (0.1, 0.2, 0.3), REST_FORCE)
        assert sample.angular_velocity == pytest.approx((0.1 + bias_g[0], 0.2 + bias_g[1], 0.3 + bias_g[2]))
        assert sample.specific_force == pytest.approx(
            tuple(f + b for f, b in zip(REST_FORCE, bias_a, strict=True))
        )
    spread = np.std([SensorModel(SensorParameters(gyro_bias=0.01, seed=s)).gyro_bias for s in range(400)])
    assert 0.009 < spread < 0.011


def test_dvl_ins_drift_is_a_random_walk_of_the_fixes() -> None:
    walk = 0.001
    finals = []
    for seed in range(300):
        model = SensorModel(SensorParameters(position_drift_walk=walk, seed=seed))
        for k in range(101):  # 10 s at 10 Hz
            fix = model.nav(k * 100_000_000, (1.0, 2.0, 3.0))
        finals.append(np.array(fix.position) - (1.0, 2.0, 3.0))
        assert fix.variance == (EXACT_VARIANCE,) * 3  # the source does not know its drift
    np.testing.assert_allclose(np.std(finals, axis=0), walk * math.sqrt(10.0), rtol=0.15)


def test_usbl_outliers_have_the_probability_and_the_magnitude() -> None:
    params = SensorParameters(
        position_fix="usbl",
        nav_rate=10.0,
        position_noise=0.0,
        outlier_probability=0.05,
        outlier_magnitude=2.0,
    )
    streams = sensor_streams(params, VehicleMotion.still(), 0.0, 400.0)
    flagged = [f for f in streams.nav if f.outlier]
    # 4001 fixes: expect 200 +- 14
    assert 150 < len(flagged) < 250
    assert all(abs(math.dist(f.position, (0.0, 0.0, 0.0)) - 2.0) < 1e-12 for f in flagged)
    assert all(f.position == (0.0, 0.0, 0.0) for f in streams.nav if not f.outlier)


def test_the_same_seed_gives_the_same_streams_and_sources_do_not_share_draws() -> None:
    params = SensorParameters(position_noise=0.01, rate_noise=0.001, acceleration_noise=0.02, seed=3)
    a, b = sensor_streams(params, MOTION, 0.0, 1.0), sensor_streams(params, MOTION, 0.0, 1.0)
    assert a == b
    assert sensor_streams(replace(params, seed=4), MOTION, 0.0, 1.0) != a
    # switching on the attitude noise and a delay leaves the other sources' numbers unchanged
    c = sensor_streams(replace(params, attitude_noise=0.001, latency=0.1), MOTION, 0.0, 1.0)
    assert [f.position for f in c.nav] == [f.position for f in a.nav]
    assert [s.angular_velocity for s in c.imu] == [s.angular_velocity for s in a.imu]
    assert [s.specific_force for s in c.imu] == [s.specific_force for s in a.imu]


def test_the_per_sample_class_gives_the_stream_functions_samples() -> None:
    params = load_sensor_preset("dvl_ins")
    streams = sensor_streams(params, MOTION, -0.5, 1.0)
    model = SensorModel(params)
    exact = true_imu(MOTION, np.array([s.stamp_ns for s in streams.imu]) / NS_PER_S)
    truth = MOTION.sample(np.array([f.stamp_ns for f in streams.nav]) / NS_PER_S).position
    for fix, p in zip(streams.nav, truth.tolist(), strict=True):
        assert model.nav(fix.stamp_ns, (p[0], p[1], p[2])) == fix
    for sample, q, w, f in zip(
        streams.imu,
        exact.quaternion.tolist(),
        exact.angular_velocity.tolist(),
        exact.specific_force.tolist(),
        strict=True,
    ):
        assert model.imu(sample.stamp_ns, tuple(q), tuple(w), tuple(f)) == sample


def test_presets_load_with_their_stated_values() -> None:
    assert load_sensor_preset("paper") == SensorParameters()
    dvl = load_sensor_preset("dvl_ins")
    assert (dvl.nav_rate, dvl.position_noise, dvl.attitude_noise, dvl.latency, dvl.acceleration_noise) == (
        10.0,
        0.002,
        0.0002,
        0.05,
        0.02,
    )
    accurate = load_sensor_preset("paper_accuracy")
    assert (accurate.nav_rate, accurate.position_noise, accurate.attitude_noise, accurate.latency) == (
        10.0,
        0.01,
        0.001,
        0.05,
    )
    usbl = load_sensor_preset("usbl")
    assert usbl.position_fix == "usbl" and usbl.outlier_probability > 0.0 and usbl.nav_delay > usbl.gyro_delay


@pytest.mark.parametrize(
    ("mapping", "message"),
    [
        ({"nav_rat": 10.0}, r"nav_rat: unknown key \(allowed: .*nav_rate"),
        ({"position_noise": -1.0}, r"position_noise: must be >= 0"),
        ({"latency": "late"}, r"latency: expected a finite number"),
        ({"nav_rate": 0.0}, r"nav_rate: must be in"),
        ({"outlier_probability": 0.1}, r"outlier_probability: a dvl_ins fix has no outliers"),
        ({"position_fix": "usbl", "position_drift_walk": 0.1}, r"position_drift_walk: a usbl fix"),
        ({"position_fix": "gps"}, r"position_fix: 'gps' is not one of"),
        ({"seed": 1.5}, r"seed: expected an integer"),
    ],
)
def test_bad_parameters_are_refused_naming_the_key(mapping: dict[str, object], message: str) -> None:
    with pytest.raises(SensorParameterError, match=message):
        SensorParameters.from_mapping(mapping)


def test_a_missing_preset_names_the_file() -> None:
    with pytest.raises(SensorParameterError, match=r"sensor preset 'nope'.*nope\.yaml"):
        load_sensor_preset("nope")
