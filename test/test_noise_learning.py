"""The sensors' noise learned from the samples (core/vehicle/noise_learning.py) inside the estimator."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from uvm_correction.core.vehicle import noise_learning as nl
from uvm_correction.core.vehicle.estimator import EstimatorConfig, LearnedNoise, VehicleEstimator
from uvm_correction.core.vehicle.motion import VehicleMotion
from uvm_correction.core.vehicle.sensor_model import NS_PER_S, PositionFix, SensorParameters, sensor_streams

DVL_INS_CLASS = SensorParameters(
    nav_rate=10.0,
    gyro_rate=100.0,
    position_noise=0.002,
    attitude_noise=0.0002,
    rate_noise=0.0005,
    acceleration_noise=0.02,
    latency=0.05,
)
"""docs/estimator.md's DVL-aided-INS class stream, with a rate noise to learn too."""


def learned_after(params: SensorParameters, seconds: float) -> tuple[LearnedNoise, float]:
    """(what the estimator learned once ``seconds`` of fixes were fused, the fix std it fuses with)."""
    estimator = VehicleEstimator(EstimatorConfig.for_sensors(params))
    first = None
    for sample in sensor_streams(params, VehicleMotion.paper(), 0.0, seconds + 0.5).deliveries():
        estimator.add(sample)
        if isinstance(sample, PositionFix):
            first = sample.stamp_ns if first is None else first
            if sample.stamp_ns - first >= seconds * NS_PER_S:
                break
    noise = estimator.learned_noise()
    return noise, noise.fix_std_used


def pooled_std(figure: nl.Learned | None) -> float:
    assert figure is not None
    return math.sqrt(sum(v * v for v in figure.std) / 3.0)


def test_the_fixes_noise_is_learned_within_30_percent_after_10_s_on_every_seed() -> None:
    told_nothing = replace(DVL_INS_CLASS, stated_position_noise=0.0)
    errors, per_axis = [], []
    for seed in range(1, 21):
        noise, used = learned_after(replace(told_nothing, seed=seed), 10.0)
        assert noise.fix is not None and noise.fix.settled
        errors.append(pooled_std(noise.fix) / 0.002 - 1.0)
        per_axis += [v / 0.002 - 1.0 for v in noise.fix.std]
        assert used == pytest.approx(max(noise.fix.std), rel=0.35)  # the filter fuses with it
    # Measured over these 20 seeds: pooled over the axes (what the filter fuses with) -8 % to +9 %;
    # per axis -19 % to +20 % (a std of ~10 %, as the learner's own uncertainty says).
    assert max(abs(e) for e in errors) < 0.3, errors
    assert max(abs(e) for e in per_axis) < 0.45, per_axis


def test_the_imus_noise_is_learned_per_axis() -> None:
    noise, _ = learned_after(replace(DVL_INS_CLASS, seed=3), 10.0)
    assert noise.attitude is not None and noise.rate is not None and noise.force is not None
    # Measured: 996 samples, each axis within 6.4 % (the learner's std of the std: 3.4-3.8 %).
    for figure, truth in ((noise.attitude, 0.0002), (noise.rate, 0.0005), (noise.force, 0.02)):
        for value, uncertainty in zip(figure.std, figure.uncertainty, strict=True):
            assert abs(value / truth - 1.0) < 0.1, (figure, truth)
            assert 0.01 < uncertainty / truth < 0.05


def test_perfect_sensors_learn_figures_far_below_any_real_noise() -> None:
    exact = SensorParameters(nav_rate=50.0, gyro_rate=100.0)
    noise, used = learned_after(exact, 3.0)
    # Measured: fixes 0.8-2.3e-7 m (fused with the 1e-6 m floor), attitude 0.7-2e-9 rad, rate 2-5e-9
    # rad/s, force 6e-9-2e-8 m/s^2 (the paper motion's own fourth differences at 100 Hz).
    assert noise.fix is not None and max(noise.fix.std) < 1e-5
    assert used < 1e-5
    assert noise.attitude is not None and max(noise.attitude.std) < 1e-6
    assert noise.rate is not None and max(noise.rate.std) < 1e-7


def test_a_stated_figure_is_the_prior_until_data_and_is_dropped_when_the_data_disagree() -> None:
    s = [0.0] * nl.FIX_SIZE
    stated = (4e-6, 4e-6, 4e-6)
    assert nl.fix_variance(s, 0, stated) == stated  # no data yet: the stated figure
    assert nl.fix_variance(s, 0, (0.0, 0.0, 0.0)) == (nl.DEFAULT_FIX_STD**2,) * 3  # nothing stated
    s[nl.F_N] = 20.0
    s[nl.F_MEAN : nl.F_MEAN + 3] = (2e-6, 2e-6, 2e-6)  # the data: half the stated variance
    weight = nl.PRIOR_SAMPLES / (nl.PRIOR_SAMPLES + 20.0)
    consistent = math.exp(weight * math.log(4e-6) + (1.0 - weight) * math.log(2e-6))
    assert nl.fix_variance(s, 0, stated)[0] == pytest.approx(consistent)  # within 3x: a geometric mean
    assert 2e-6 < consistent < 4e-6
    too_low = (4e-6 / 25.0,) * 3  # 5x too low in std
    assert nl.fix_variance(s, 0, too_low) == (2e-6, 2e-6, 2e-6)  # left out
    assert nl.fix_variance(s, 0, (1.0, 1.0, 1.0)) == (2e-6, 2e-6, 2e-6)  # a placeholder 1.0 m^2


def test_an_outlier_fix_does_not_move_the_learned_figure() -> None:
    params = replace(
        DVL_INS_CLASS, seed=5, outlier_probability=0.03, outlier_magnitude=1.0, position_fix="usbl"
    )
    noise, _ = learned_after(params, 10.0)
    # Measured: 2.18 mm pooled with 3 % outliers of 1 m (each would add ~0.1 m to a plain mean's std).
    assert abs(pooled_std(noise.fix) / 0.002 - 1.0) < 0.3


def test_the_watch_warns_once_after_the_disagreement_held() -> None:
    watch = nl.DisagreementWatch(warn_after=3.0)
    learned = nl.Learned((0.002, 0.002, 0.002), (0.0002,) * 3, 50, True)
    assert watch.check("fix", (0.0004) ** 2, learned, 1e-4, 0) == 0.0  # the first sight of it
    assert watch.check("fix", (0.0004) ** 2, learned, 1e-4, 2_900_000_000) == 0.0
    assert watch.check("fix", (0.0004) ** 2, learned, 1e-4, 3_000_000_000) == pytest.approx(5.0)
    assert watch.check("fix", (0.0004) ** 2, learned, 1e-4, 9_000_000_000) == 0.0  # once
    assert watch.check("rate", (0.0015) ** 2, learned, 1e-4, 0) == 0.0  # within 3x: never
    assert watch.check("attitude", 1e-12, nl.Learned((1e-8,) * 3, (1e-9,) * 3, 50, True), 1e-5, 0) == 0.0
    assert (
        watch.check("att2", 1e-12, nl.Learned((1e-8,) * 3, (1e-9,) * 3, 50, True), 1e-5, 4_000_000_000) == 0.0
    )
