"""The vehicle-state estimator: analytic cases, a late fix, covariance consistency (NEES),
outlier gating and recovery, a random band-limited drift, the output's smoothness, input checks."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

from uvm_correction.core.rotation import (
    Quaternion4,
    quaternion_exp,
    quaternion_log,
    quaternion_product,
    quaternion_rotate_inverse,
)
from uvm_correction.core.vehicle.estimator import Admission, EstimatorConfig, VehicleEstimator, VehicleState
from uvm_correction.core.vehicle.motion import SineSeries, SineTerm, VehicleMotion
from uvm_correction.core.vehicle.sensor_model import (
    EXACT_VARIANCE,
    NS_PER_S,
    ImuSample,
    PositionFix,
    SensorParameters,
    SensorStreams,
    load_sensor_preset,
    sensor_streams,
)

MS = 1_000_000
G = 9.81
Vector = tuple[float, float, float]


def feed(estimator: VehicleEstimator, sample: PositionFix | ImuSample) -> Admission:
    return estimator.add(sample)


def exact_feed(
    estimator: VehicleEstimator,
    position: Callable[[float], Vector],
    quaternion: Callable[[float], tuple[float, float, float, float]],
    rate: Vector,
    acceleration: Vector,
    end_s: float,
) -> None:
    """Noise-free IMU at 100 Hz and fixes at 10 Hz of a motion with constant body rate and
    constant world acceleration, in stamp order, from t = 0 to ``end_s``."""
    for k in range(round(end_s * 100) + 1):
        t = k / 100.0
        q = quaternion(t)
        force = quaternion_rotate_inverse(q, (acceleration[0], acceleration[1], acceleration[2] + G))
        estimator.add_imu(k * 10 * MS, q, EXACT_VARIANCE, rate, EXACT_VARIANCE, force, EXACT_VARIANCE)
        if k % 10 == 0:
            estimator.add_fix(k * 10 * MS, position(t), EXACT_VARIANCE)


def angle_between(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    d = quaternion_log(quaternion_product((-a[0], -a[1], -a[2], a[3]), (b[0], b[1], b[2], b[3])))
    return math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)


def truth_at(motion: VehicleMotion, stamp_ns: int) -> tuple[np.ndarray, Quaternion4]:
    from uvm_correction.core.rotation import quaternion_from_angles

    s = motion.sample(stamp_ns / NS_PER_S)
    q = quaternion_from_angles(float(s.angles[0, 0]), float(s.angles[0, 1]), float(s.angles[0, 2]))
    x, y, z, w = q.tolist()
    return s.position[0], (x, y, z, w)


def run_streams(estimator: VehicleEstimator, streams: SensorStreams) -> list[Admission]:
    return [feed(estimator, sample) for sample in streams.deliveries()]


# -- analytic cases -------------------------------------------------------------------------------


def test_constant_velocity_is_predicted_exactly_past_the_newest_sample() -> None:
    v, p0 = (0.2, -0.1, 0.05), (1.0, 2.0, -3.0)
    tilt = quaternion_exp(0.05, -0.03, 0.4)
    estimator = VehicleEstimator()
    assert estimator.estimate(0) is None and not estimator.ready
    exact_feed(
        estimator,
        lambda t: (p0[0] + v[0] * t, p0[1] + v[1] * t, p0[2] + v[2] * t),
        lambda t: tilt,
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        5.0,
    )
    t = 5.1  # 0.1 s past the newest sample
    state = estimator.estimate(round(t * NS_PER_S))
    assert state is not None and state.horizon == pytest.approx(0.1)
    error = math.dist(state.position, (p0[0] + v[0] * t, p0[1] + v[1] * t, p0[2] + v[2] * t))
    assert error < 1.2e-10  # measured 4.1e-11 m
    assert math.dist(state.velocity, v) < 2e-9  # measured 6.7e-10 m/s
    assert angle_between(state.quaternion, tilt) < 1e-12  # exact to rounding
    assert max(map(abs, state.acceleration)) < 1.5e-8  # measured 4.5e-9 m/s^2


def test_a_constant_acceleration_is_followed() -> None:
    a = (0.1, 0.0, -0.05)
    estimator = VehicleEstimator()
    exact_feed(
        estimator,
        lambda t: (0.5 * a[0] * t * t, 0.0, 0.5 * a[2] * t * t),
        lambda t: (0.0, 0.0, 0.0, 1.0),
        (0.0, 0.0, 0.0),
        a,
        5.0,
    )
    state = estimator.estimate(round(5.05 * NS_PER_S))
    assert state is not None
    t = 5.05
    assert (
        math.dist(state.position, (0.5 * a[0] * t * t, 0.0, 0.5 * a[2] * t * t)) < 1e-12
    )  # exact to rounding (2e-16)
    assert math.dist(state.acceleration, a) < 1e-12


def test_a_pure_rotation_at_constant_rate_is_integrated_past_the_newest_sample() -> None:
    rate = (0.3, -0.2, 0.5)
    q0 = quaternion_exp(0.1, 0.2, -0.1)

    def attitude(t: float) -> tuple[float, float, float, float]:
        return quaternion_product(q0, quaternion_exp(rate[0] * t, rate[1] * t, rate[2] * t))

    estimator = VehicleEstimator()
    exact_feed(estimator, lambda t: (0.0, 0.0, 0.0), attitude, rate, (0.0, 0.0, 0.0), 3.0)
    state = estimator.estimate(round(3.2 * NS_PER_S))
    assert state is not None
    assert angle_between(state.quaternion, attitude(3.2)) < 1e-12  # exact to rounding (7e-16 rad)
    assert math.dist(state.angular_velocity, rate) < 1e-12
    assert math.dist(state.position, (0.0, 0.0, 0.0)) < 1e-12  # gravity removed through the turning R


def test_a_late_fix_gives_the_same_state_as_in_stamp_order() -> None:
    params = replace(load_sensor_preset("dvl_ins"), latency_jitter=0.0)
    streams = sensor_streams(params, VehicleMotion.paper(), 0.0, 3.0)
    samples: list[PositionFix | ImuSample] = [*streams.nav, *streams.imu]
    ordered = sorted(samples, key=lambda s: (s.stamp_ns, isinstance(s, PositionFix)))
    in_order, late = VehicleEstimator(), VehicleEstimator()
    for sample in ordered:
        feed(in_order, sample)
    # every fix arrives after the IMU samples of the next 80 ms
    delayed = sorted(ordered, key=lambda s: s.stamp_ns + (80 * MS if isinstance(s, PositionFix) else 0))
    for sample in delayed:
        feed(late, sample)
    assert late.replays > 0 and in_order.replays == 0
    stamp = ordered[-1].stamp_ns + 50 * MS
    a, b = in_order.estimate(stamp), late.estimate(stamp)
    assert a is not None and b is not None
    assert math.dist(a.position, b.position) < 1e-12
    assert angle_between(a.quaternion, b.quaternion) < 1e-12
    assert a.position_std == pytest.approx(b.position_std, rel=1e-12)


def test_a_sample_older_than_the_kept_history_is_refused() -> None:
    streams = sensor_streams(load_sensor_preset("dvl_ins"), VehicleMotion.paper(), 0.0, 4.0)
    estimator = VehicleEstimator(EstimatorConfig(history=1.0))
    run_streams(estimator, streams)
    answer = estimator.add_fix(round(1.0 * NS_PER_S), (0.0, 0.0, 0.0), 1e-4)
    assert not answer.accepted and "history" in answer.reason
    assert estimator.kept() < 400  # 4 s of samples at 210 Hz would be 840
    assert estimator.estimate(round(0.5 * NS_PER_S)) is None


def test_a_past_stamp_is_answered_from_the_kept_history() -> None:
    motion = VehicleMotion.paper()
    streams = sensor_streams(load_sensor_preset("paper"), motion, 0.0, 3.0)
    estimator = VehicleEstimator()
    run_streams(estimator, streams)
    stamp = round(2.5 * NS_PER_S) + 3 * MS
    state = estimator.estimate(stamp)
    assert state is not None and state.horizon == pytest.approx(0.003)  # from the kept 2.5 s state
    true_position, _ = truth_at(motion, stamp)
    assert math.dist(state.position, true_position) < 3e-7  # measured 9.4e-8 m


# -- consistency ----------------------------------------------------------------------------------


def _chi2_bounds(dof: int, z: float = 2.576) -> tuple[float, float]:
    """Two-sided 99 % chi-square quantiles (Wilson-Hilferty; ample for dof >= 30)."""
    c = 2.0 / (9.0 * dof)
    return dof * (1.0 - c - z * math.sqrt(c)) ** 3, dof * (1.0 - c + z * math.sqrt(c)) ** 3


def test_nees_of_position_and_attitude_is_within_chi_square_bounds() -> None:
    """One normalised error squared per run, at the newest sample's stamp, over 60 seeds."""
    motion = VehicleMotion.paper()
    base = replace(load_sensor_preset("paper_accuracy"), latency=0.0, gyro_rate=100.0)
    runs = 60
    nees_position, nees_attitude = 0.0, 0.0
    for seed in range(runs):
        params = replace(base, seed=seed)
        streams = sensor_streams(params, motion, 0.0, 6.0)
        estimator = VehicleEstimator(EstimatorConfig.for_sensors(params))
        run_streams(estimator, streams)
        stamp = streams.imu[-1].stamp_ns
        state = estimator.estimate(stamp)
        assert state is not None
        true_position, true_q = truth_at(motion, stamp)
        e = np.array(state.position) - true_position
        nees_position += float(np.sum((e / np.array(state.position_std)) ** 2))
        qe = state.quaternion
        d = quaternion_log(quaternion_product((-qe[0], -qe[1], -qe[2], qe[3]), true_q))
        nees_attitude += float(np.sum((np.array(d) / np.array(state.attitude_std)) ** 2))
    low, high = _chi2_bounds(3 * runs)
    # measured: position 174, attitude 153 (bounds 135-233 for 180 degrees of freedom)
    assert low <= nees_position <= high
    assert low <= nees_attitude <= high


# -- outliers ---------------------------------------------------------------------------------


def test_usbl_outliers_are_gated_out_and_good_fixes_kept() -> None:
    motion = VehicleMotion.paper()
    params = replace(load_sensor_preset("usbl"), outlier_probability=0.1, seed=5)
    streams = sensor_streams(params, motion, 0.0, 30.0)
    gated, open_gate = (
        VehicleEstimator(EstimatorConfig.for_sensors(params)),
        VehicleEstimator(EstimatorConfig.for_sensors(params, gate=1e12)),
    )
    decisions: dict[int, Admission] = {}
    errors_gated, errors_open = [], []
    for sample in streams.deliveries():
        answer = feed(gated, sample)
        feed(open_gate, sample)
        if isinstance(sample, PositionFix):
            decisions[sample.stamp_ns] = answer
            if sample.delivery_ns > 10 * NS_PER_S:
                true_position, _ = truth_at(motion, sample.delivery_ns)
                a, b = gated.estimate(sample.delivery_ns), open_gate.estimate(sample.delivery_ns)
                assert a is not None and b is not None
                errors_gated.append(math.dist(a.position, true_position))
                errors_open.append(math.dist(b.position, true_position))
    outliers = [f for f in streams.nav if f.outlier and f.stamp_ns > NS_PER_S]
    good = [f for f in streams.nav if not f.outlier and f.stamp_ns > NS_PER_S]
    assert len(outliers) > 5
    rejected_outliers = sum(not decisions[f.stamp_ns].accepted for f in outliers)
    rejected_good = sum(not decisions[f.stamp_ns].accepted for f in good)
    assert rejected_outliers == len(outliers)  # 1 m outliers against 5 cm noise
    assert rejected_good <= 0.02 * len(good)  # measured 0 of 104
    # measured RMS 0.030 m gated, 0.086 m with the gate open
    rms_gated, rms_open = np.sqrt(np.mean(np.square(errors_gated))), np.sqrt(np.mean(np.square(errors_open)))
    assert rms_gated < 0.09 and rms_gated < 0.6 * rms_open


def test_a_filter_that_lost_track_believes_the_fixes_again() -> None:
    estimator = VehicleEstimator(EstimatorConfig(max_rejections=5))
    still = (0.0, 0.0, 0.0, 1.0)
    answers = []
    for k in range(501):
        stamp = k * 10 * MS
        estimator.add_imu(stamp, still, 1e-8, (0.0, 0.0, 0.0), 1e-8, (0.0, 0.0, G), 1e-4)
        if k % 10 == 0:
            jumped = 2.0 if k >= 300 else 0.0  # the vehicle was re-surveyed 2 m away
            answers.append(estimator.add_fix(stamp, (jumped, 0.0, 0.0), 1e-4))
    after = answers[30:]
    assert [a.accepted for a in after[:4]] == [False] * 4
    assert after[4].accepted and "re-initialised" in after[4].reason
    assert all(a.accepted for a in after[5:])
    state = estimator.estimate(500 * 10 * MS)
    assert state is not None and abs(state.position[0] - 2.0) < 0.01


def test_an_imu_outage_longer_than_max_gap_starts_the_filter_again() -> None:
    # A restarted navigation process: nothing from 4 s to 6.5 s while the vehicle moves on. The
    # prediction across 2.5 s is not trusted; the filter is then what a new one fed the samples
    # after the outage would be (the held acceleration and angular acceleration are not carried).
    params = load_sensor_preset("paper")
    streams = sensor_streams(params, VehicleMotion.paper(), 0.0, 9.0)
    outage = (4 * NS_PER_S, 6_500 * MS)
    after = [d for d in streams.deliveries() if d.stamp_ns >= outage[1]]
    before = [d for d in streams.deliveries() if d.stamp_ns < outage[0]]
    config = EstimatorConfig.for_sensors(params)
    restarted, fresh = VehicleEstimator(config), VehicleEstimator(config)
    for sample in before:
        restarted.add(sample)
    answers = [restarted.add(sample) for sample in after]
    for sample in after:
        fresh.add(sample)
    assert any("re-initialised after 2.5" in a.reason for a in answers[:3]), answers[:3]
    for stamp in (7 * NS_PER_S, 8_995 * MS):
        a, b = restarted.estimate(stamp), fresh.estimate(stamp)
        assert a is not None and b is not None
        np.testing.assert_allclose(a.position, b.position, atol=1e-12)
        np.testing.assert_allclose(a.velocity, b.velocity, atol=1e-12)
        np.testing.assert_allclose(a.quaternion, b.quaternion, atol=1e-12)
    # A shorter outage (a stalled process) is bridged by the prediction as before.
    bridged = VehicleEstimator(replace(config, max_gap=3.0))
    for sample in before:
        bridged.add(sample)
    assert not any("without an IMU sample" in bridged.add(sample).reason for sample in after)


def _error_after_a_hole(params: SensorParameters, config: EstimatorConfig) -> float:
    """RMS position error [m] over the 3 s after both streams were cut for 0.34 s at t = 4 s."""
    motion = VehicleMotion.paper()
    streams = sensor_streams(params, motion, -3.0, 7.5)
    estimator = VehicleEstimator(config)
    kept = [d for d in streams.deliveries() if not (4 * NS_PER_S <= d.stamp_ns < 4_340 * MS)]
    errors, j = [], 0
    for tick in range(0, 7_340, 10):
        stamp = tick * MS
        while j < len(kept) and kept[j].delivery_ns <= stamp:
            estimator.add(kept[j])
            j += 1
        state = estimator.output(stamp)
        if tick >= 4_340 and state is not None:
            truth = motion.sample(stamp / NS_PER_S).position[0]
            errors.append(float(np.linalg.norm(np.array(state.position) - truth)))
    return float(np.sqrt(np.mean(np.square(errors))))


def test_a_hole_in_the_streams_widens_the_covariance_and_the_filter_recovers_sooner() -> None:
    # A stalled navigation process: 0.34 s without a sample. With the held model's error in the
    # covariance (gap_jerk_psd) the next fixes are believed as much as they deserve. Measured (3 s
    # after, seeds 1-3 of paper_accuracy): 7.1 / 8.1 / 6.8 mm with it, 6.7 / 18.7 / 10.6 mm without.
    with_term, without = [], []
    for seed in (1, 2, 3):
        params = replace(load_sensor_preset("paper_accuracy"), seed=seed)
        config = EstimatorConfig.for_sensors(params)
        with_term.append(_error_after_a_hole(params, config))
        without.append(_error_after_a_hole(params, replace(config, gap_after=math.inf)))
    assert float(np.mean(with_term)) < 0.8 * float(np.mean(without)), (with_term, without)
    assert float(np.mean(with_term)) < 10e-3, with_term


# -- a random band-limited drift --------------------------------------------------------------------


def random_drift(seed: int, terms: int = 12) -> VehicleMotion:
    """Sums of sines with random frequencies in [0.2, 3] rad/s and random phases on every axis:
    band-limited, no relation to the paper's laws (~5 cm and ~0.05 rad RMS)."""
    rng = np.random.default_rng(seed)

    def series(rms: float) -> SineSeries:
        w = rng.uniform(0.2, 3.0, terms)
        amplitude = rms * math.sqrt(2.0 / terms) * rng.uniform(0.5, 1.5, terms)
        phase = rng.uniform(0.0, 2.0 * math.pi, terms)
        return SineSeries(
            terms=tuple(
                SineTerm(float(a), float(f), float(p)) for a, f, p in zip(amplitude, w, phase, strict=True)
            )
        )

    return VehicleMotion(
        x=series(0.05),
        y=series(0.05),
        z=series(0.03),
        alpha=series(0.05),
        beta=series(0.05),
        gamma=series(0.05),
    )


@pytest.mark.parametrize("seed", [11, 12])
def test_random_band_limited_drift_is_tracked(seed: int) -> None:
    motion = random_drift(seed)
    params = replace(load_sensor_preset("dvl_ins"), seed=seed)
    streams = sensor_streams(params, motion, -5.0, 10.0)
    estimator = VehicleEstimator(EstimatorConfig.for_sensors(params))
    deliveries = streams.deliveries()
    position_errors, attitude_errors, true_sizes = [], [], []
    j = 0
    for tick in range(0, 10_000, 5):  # every 5 ms, only what was delivered by then
        stamp = tick * MS
        while j < len(deliveries) and deliveries[j].delivery_ns <= stamp:
            feed(estimator, deliveries[j])
            j += 1
        state = estimator.output(stamp)
        assert state is not None
        true_position, true_q = truth_at(motion, stamp)
        position_errors.append(math.dist(state.position, true_position))
        attitude_errors.append(angle_between(state.quaternion, true_q))
        true_sizes.append(float(np.linalg.norm(true_position)))
    assert np.all(np.isfinite(position_errors))
    rms = float(np.sqrt(np.mean(np.square(position_errors))))
    # measured RMS 1.8 / 2.2 mm and 0.11 / 0.12 mrad, against a drift of 76 / 82 mm RMS
    assert rms < 5e-3
    assert float(np.sqrt(np.mean(np.square(attitude_errors)))) < 0.35e-3
    assert rms < 0.1 * float(np.sqrt(np.mean(np.square(true_sizes))))


# -- the output ---------------------------------------------------------------------------------


def _series(
    estimator: VehicleEstimator, deliveries: list[PositionFix | ImuSample], smooth: bool
) -> np.ndarray:
    out, j = [], 0
    for tick in range(0, 4000):
        stamp = tick * MS
        while j < len(deliveries) and deliveries[j].delivery_ns <= stamp:
            feed(estimator, deliveries[j])
            j += 1
        state = estimator.output(stamp) if smooth else estimator.estimate(stamp)
        assert isinstance(state, VehicleState)
        out.append(state.position)
    return np.array(out)


def test_the_output_blends_the_filters_jumps_in() -> None:
    params = load_sensor_preset("paper_accuracy")
    deliveries = sensor_streams(params, VehicleMotion.paper(), -3.0, 4.0).deliveries()
    raw = _series(VehicleEstimator(EstimatorConfig.for_sensors(params)), deliveries, smooth=False)
    smooth = _series(VehicleEstimator(EstimatorConfig.for_sensors(params)), deliveries, smooth=True)
    second_raw = np.max(np.abs(np.diff(raw, 2, axis=0))) / 1e-6  # [m/s^2] at 1 ms
    second_smooth = np.max(np.abs(np.diff(smooth, 2, axis=0))) / 1e-6
    step_raw, step_smooth = np.max(np.abs(np.diff(raw, axis=0))), np.max(np.abs(np.diff(smooth, axis=0)))
    # measured (blend time 0.022 s): raw 5400 m/s^2 and 5.3 mm steps; blended 10 m/s^2, 0.16 mm per ms
    assert second_smooth < 0.006 * second_raw
    assert step_smooth < 0.1 * step_raw
    assert np.sqrt(np.mean(np.sum((smooth - raw) ** 2, axis=1))) < 5e-3  # the lag it costs, measured 1.9 mm


def test_no_blending_gives_the_estimate() -> None:
    params = load_sensor_preset("dvl_ins")
    deliveries = sensor_streams(params, VehicleMotion.paper(), 0.0, 1.0).deliveries()
    a = VehicleEstimator(EstimatorConfig.for_sensors(params, blend_time=0.0))
    for sample in deliveries:
        feed(a, sample)
    stamp = deliveries[-1].delivery_ns
    assert a.output(stamp) == a.estimate(stamp)


# -- input checks ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda e: e.add_fix(0, (0.0, math.nan, 0.0), 1e-4), "position is not finite"),
        (lambda e: e.add_fix(0, (0.0, 0.0), 1e-4), "position must have 3 elements"),
        (lambda e: e.add_fix(0, (0.0, 0.0, 0.0), -1.0), "variance must be finite and >= 0"),
        (
            lambda e: e.add_imu(0, (0.0, 0.0, 0.0, 0.5), 1e-6, (0.0,) * 3, 1e-6, (0.0, 0.0, G), 1e-4),
            "not a unit quaternion",
        ),
    ],
)
def test_bad_samples_raise(call: Callable[[VehicleEstimator], Admission], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        call(VehicleEstimator())


def test_a_fix_before_any_imu_sample_waits() -> None:
    estimator = VehicleEstimator()
    answer = estimator.add_fix(0, (0.0, 0.0, 0.0), 1e-4)
    assert not answer.accepted and "IMU" in answer.reason
    assert estimator.estimate(0) is None and estimator.output(0) is None


def test_covariances_accept_the_row_major_3x3_form() -> None:
    a, b = VehicleEstimator(), VehicleEstimator()
    for e, variance in ((a, (1e-4, 2e-4, 3e-4)), (b, (1e-4, 0.0, 0.0, 0.0, 2e-4, 0.0, 0.0, 0.0, 3e-4))):
        e.add_imu(0, (0.0, 0.0, 0.0, 1.0), 1e-6, (0.0,) * 3, 1e-6, (0.0, 0.0, G), 1e-4)
        e.add_fix(0, (1.0, 2.0, 3.0), variance)
    assert a.estimate(MS) == b.estimate(MS)


# -- distance to the causal limit -----------------------------------------------------------------


def _riccati_position_std(
    accel_psd: float, bias_psd: float, fix_var: float, imu_dt: float, every: int
) -> float:
    """[m] per axis: the steady-state std of the optimal causal (Kalman) filter of the model
    p'' = a_measured - b + w_a, b' = w_b, right after a fix, by iterating the discrete Riccati
    equation with numpy (independent of the estimator's scalar algebra)."""
    dt = imu_dt
    F = np.array([[1.0, dt, -0.5 * dt * dt], [0.0, 1.0, -dt], [0.0, 0.0, 1.0]])
    qa, qb = accel_psd, bias_psd
    Q = np.array(
        [
            [qa * dt**3 / 3 + qb * dt**5 / 20, qa * dt**2 / 2 + qb * dt**4 / 8, -qb * dt**3 / 6],
            [qa * dt**2 / 2 + qb * dt**4 / 8, qa * dt + qb * dt**3 / 3, -qb * dt**2 / 2],
            [-qb * dt**3 / 6, -qb * dt**2 / 2, qb * dt],
        ]
    )
    H = np.array([[1.0, 0.0, 0.0]])
    P = np.diag([1e-2, 1.0, 1e-4])
    for _cycle in range(3000):
        for _ in range(every):
            P = F @ P @ F.T + Q
        K = P @ H.T / (H @ P @ H.T + fix_var)
        P = P - K @ H @ P
    return float(math.sqrt(P[0, 0]))


def test_the_filters_covariance_is_the_riccati_optimum_for_its_model_and_near_the_sensor_sets() -> None:
    """The paper_accuracy sensor set (10 Hz, 10 mm fixes; 200 Hz IMU, 0.02 m/s^2): the
    position std the filter reports right after a fix equals the optimal causal filter's
    for the filter's own process noise (the sensor's plus the floor), and is within 10 % of
    the optimum for the sensor's true noise: no causal estimator can do much better with
    these sensors (measured per axis: 3.239 mm reported, 3.231 mm Riccati for the filter's own
    noise, 3.105 mm for the sensor's: 4 % above the limit)."""
    sensors = load_sensor_preset("paper_accuracy")
    config = EstimatorConfig.for_sensors(sensors, learn_noise=False)  # noise-free samples, stated figures
    imu_dt, every = 1.0 / sensors.gyro_rate, round(sensors.gyro_rate / sensors.nav_rate)
    force_var, fix_var = sensors.acceleration_noise**2, sensors.position_noise**2
    estimator = VehicleEstimator(config)
    level = (0.0, 0.0, 0.0, 1.0)
    step_ns = round(imu_dt * NS_PER_S)
    after_fix: list[float] = []
    for k in range(every * 300 + 1):
        stamp = k * step_ns
        estimator.add_imu(
            stamp, level, sensors.attitude_noise**2, (0.0, 0.0, 0.0), 1e-8, (0.0, 0.0, G), force_var
        )
        if k % every == 0:
            estimator.add_fix(stamp, (0.0, 0.0, 0.0), fix_var)
            state = estimator.estimate(stamp)
            assert state is not None
            after_fix.append(state.position_std[0])
    reported = after_fix[-1]
    assert abs(after_fix[-2] - reported) < 1e-4 * reported  # converged (the bias state converges slowest)
    own_q = force_var * imu_dt + config.acceleration_psd_floor
    own = _riccati_position_std(own_q, config.accel_bias_walk**2, fix_var, imu_dt, every)
    assert reported == pytest.approx(own, rel=0.01)  # 0.25 % apart: the filter discretises Q its own way
    optimum = _riccati_position_std(force_var * imu_dt, sensors.accel_bias_walk**2, fix_var, imu_dt, every)
    assert optimum < reported <= 1.1 * optimum
