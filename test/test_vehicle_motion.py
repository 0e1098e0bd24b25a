"""Vehicle displacement laws: paper values, exact derivatives, configuration."""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle

import numpy as np
import pytest

from uvm_correction.core import rotation
from uvm_correction.core.vehicle.motion import AXES, SineSeries, SineTerm, VehicleMotion


def test_paper_values_at_zero() -> None:
    s = VehicleMotion.paper().sample([0.0])
    np.testing.assert_allclose(s.position[0], [0.0, 0.0, 0.0], atol=1e-18)
    assert s.angles[0, 0] == 0.0
    assert s.angles[0, 1] == pytest.approx(0.04, abs=1e-17)  # beta(0) = 0.04 cos 0
    assert s.angles[0, 2] == pytest.approx(0.06, abs=1e-17)  # gamma(0) = 0.06 cos 0
    np.testing.assert_allclose(s.velocity[0], [0.1, -0.06, 0.06], atol=1e-17)
    np.testing.assert_allclose(s.angle_rates[0], [0.15, 0.0, 0.0], atol=1e-17)
    np.testing.assert_allclose(s.angle_accelerations[0], [0.0, -0.16, -0.24], atol=1e-17)


def test_paper_laws_over_time() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    s = VehicleMotion.paper().sample(t)
    expected_position = np.stack([0.05 * np.sin(2 * t), -0.04 * np.sin(1.5 * t), 0.03 * np.sin(2 * t)], 1)
    expected_angles = np.stack([0.06 * np.sin(2.5 * t), 0.04 * np.cos(2 * t), 0.06 * np.cos(2 * t)], 1)
    np.testing.assert_allclose(s.position, expected_position, atol=1e-15)
    np.testing.assert_allclose(s.angles, expected_angles, atol=1e-15)
    assert s.times.shape == (1001,)
    for name in ("position", "velocity", "acceleration", "angles", "angle_rates", "angle_accelerations"):
        assert getattr(s, name).shape == (1001, 3)


def test_derivatives_match_finite_differences() -> None:
    motion = VehicleMotion.paper()
    t = np.linspace(0.0, 5.0, 5001)
    s = motion.sample(t)
    h = t[1] - t[0]
    for value, rate, acceleration in (
        (s.position, s.velocity, s.acceleration),
        (s.angles, s.angle_rates, s.angle_accelerations),
    ):
        np.testing.assert_allclose(rate[1:-1], (value[2:] - value[:-2]) / (2 * h), rtol=0, atol=1e-6)
        np.testing.assert_allclose(acceleration[1:-1], (rate[2:] - rate[:-2]) / (2 * h), rtol=0, atol=1e-6)
    series = SineSeries(0.3, (SineTerm(0.2, 3.0, 0.4), SineTerm(-0.1, 0.7, -1.0)))
    ts = np.random.default_rng(1).uniform(-5, 5, 40)
    eps = 1e-5
    np.testing.assert_allclose(
        series.rate(ts), (series.value(ts + eps) - series.value(ts - eps)) / (2 * eps), atol=1e-9
    )
    np.testing.assert_allclose(
        series.acceleration(ts), (series.rate(ts + eps) - series.rate(ts - eps)) / (2 * eps), atol=1e-9
    )
    assert series.value(0.0) == pytest.approx(0.3 + 0.2 * math.sin(0.4) - 0.1 * math.sin(-1.0))


def test_rotation_and_angular_velocity_use_the_rotation_module() -> None:
    s = VehicleMotion.paper().sample(np.linspace(0.0, 3.0, 3001))
    R = s.rotation()
    assert R.shape == (3001, 3, 3)
    np.testing.assert_allclose(R, rotation.rotation_matrix(*s.angles.T), atol=0)
    # omega_body from the rotation's rate: skew(omega) = R^T dR/dt
    h = s.times[1] - s.times[0]
    dR = (R[2:] - R[:-2]) / (2 * h)
    skew = np.einsum("nji,njk->nik", R[1:-1], dR)
    omega_fd = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], 1)
    omega = s.angular_velocity_body()
    np.testing.assert_allclose(omega[1:-1], omega_fd, rtol=0, atol=1e-6)
    domega = s.angular_acceleration_body()
    np.testing.assert_allclose(domega[1:-1], (omega[2:] - omega[:-2]) / (2 * h), rtol=0, atol=1e-6)
    assert np.abs(omega).max() > 0.1


def test_still_vehicle_does_not_move() -> None:
    s = VehicleMotion.still().sample(np.linspace(0, 2, 5))
    for name in ("position", "velocity", "acceleration", "angles", "angle_rates", "angle_accelerations"):
        np.testing.assert_array_equal(getattr(s, name), 0.0)
    np.testing.assert_array_equal(s.rotation(), np.broadcast_to(np.eye(3), (5, 3, 3)))
    assert VehicleMotion.from_config({}) == VehicleMotion.still()


def test_config_round_trip() -> None:
    paper = VehicleMotion.paper()
    config = paper.to_config()
    assert set(config) == set(AXES)
    assert config["x"] == {
        "offset": 0.0,
        "terms": [{"amplitude": 0.05, "angular_frequency": 2.0, "phase": 0.0}],
    }
    assert VehicleMotion.from_config(config) == paper
    assert VehicleMotion.from_config(copy.deepcopy(config)).to_config() == config
    custom = VehicleMotion(
        z=SineSeries(-0.5, (SineTerm(0.1, 0.3), SineTerm(0.02, 4.0, 1.0))), alpha=SineSeries(0.01)
    )
    assert VehicleMotion.from_config(custom.to_config()) == custom


def test_config_defaults_and_ints() -> None:
    motion = VehicleMotion.from_config(
        {"beta": {"terms": [{"amplitude": 1, "angular_frequency": 2}]}, "z": {"offset": -1}}
    )
    assert motion.beta == SineSeries(0.0, (SineTerm(1.0, 2.0, 0.0),))
    assert motion.z == SineSeries(-1.0)
    assert motion.x == SineSeries()


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"x": {"terms": [{"amplitde": 0.05, "angular_frequency": 2.0}]}},
         "vehicle_motion.x.terms[0].amplitde: unknown key"),
        ({"roll": {}}, "vehicle_motion.roll: unknown key"),
        ({"x": {"ofset": 0.0}}, "vehicle_motion.x.ofset: unknown key"),
        ({"y": {"terms": [{"amplitude": 0.1, "angular_frequency": 1.0}, {"amplitude": 0.1}]}},
         "vehicle_motion.y.terms[1].angular_frequency: missing key"),
        ({"z": {"offset": "0.1"}}, "vehicle_motion.z.offset: expected a number"),
        ({"z": {"offset": True}}, "vehicle_motion.z.offset: expected a number"),
        ({"alpha": {"terms": [{"amplitude": math.inf, "angular_frequency": 1.0}]}},
         "vehicle_motion.alpha.terms[0].amplitude: expected a finite number"),
        ({"gamma": {"terms": {"amplitude": 0.1}}}, "vehicle_motion.gamma.terms: expected a list"),
        ({"gamma": {"terms": ["sin"]}}, "vehicle_motion.gamma.terms[0]: expected a mapping"),
        ({"beta": 0.04}, "vehicle_motion.beta: expected a mapping"),
    ],
)  # fmt: skip
def test_config_errors_name_the_key_path(config: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError) as raised:
        VehicleMotion.from_config(config)
    assert message in str(raised.value)


def test_config_error_prefix_and_direct_validation() -> None:
    with pytest.raises(ValueError, match=r"^sim\.vehicle\.x: expected a mapping"):
        VehicleMotion.from_config({"x": []}, name="sim.vehicle")
    with pytest.raises(ValueError, match="amplitude"):
        SineTerm(math.nan, 1.0)
    assert SineSeries(terms=[SineTerm(1.0, 1.0)]).terms == (SineTerm(1.0, 1.0),)  # type: ignore[arg-type]  # a list on purpose: kept as a tuple


_SAMPLE_FIELDS = ("position", "velocity", "acceleration", "angles", "angle_rates", "angle_accelerations")


def _mixed_motion() -> VehicleMotion:
    """Several terms on one axis, a zero frequency, an offset-only axis and still axes."""
    return VehicleMotion(
        x=SineSeries(0.2, (SineTerm(0.05, 2.0), SineTerm(0.01, 7.0, 0.3), SineTerm(-0.02, 0.5, -2.0))),
        z=SineSeries(-0.5),
        alpha=SineSeries(terms=(SineTerm(0.06, 2.5),)),
        beta=SineSeries(0.1, (SineTerm(0.04, 0.0, 0.7),)),
        gamma=SineSeries(terms=(SineTerm(0.06, 2.0, math.pi / 2), SineTerm(0.01, 11.0))),
    )


@pytest.mark.parametrize("motion", [VehicleMotion.paper(), _mixed_motion(), VehicleMotion.still()])
def test_sample_equals_the_series_one_by_one(motion: VehicleMotion) -> None:
    t = np.concatenate([[0.0, -1.5], np.random.default_rng(2).uniform(-100.0, 100.0, 300)])
    s = motion.sample(t)
    for getter, fields in (
        (SineSeries.value, ("position", "angles")),
        (SineSeries.rate, ("velocity", "angle_rates")),
        (SineSeries.acceleration, ("acceleration", "angle_accelerations")),
    ):
        expected = np.stack([getter(series, t) for series in motion.series()], -1)
        np.testing.assert_allclose(np.hstack([getattr(s, f) for f in fields]), expected, rtol=0, atol=1e-14)
    for i in (0, 1, 7):  # one time, as a scalar or a list, is the same row
        for one in (motion.sample(t[i]), motion.sample([t[i]]), motion.sample(float(t[i]))):
            assert one.times.shape == (1,) and one.angles.shape == (1, 3)
            for name in _SAMPLE_FIELDS:
                np.testing.assert_allclose(getattr(one, name)[0], getattr(s, name)[i], rtol=0, atol=1e-15)
    assert motion.sample(np.zeros(0)).position.shape == (0, 3)


def test_axes_without_terms_do_not_depend_on_time() -> None:
    s = _mixed_motion().sample([np.nan, 1.0])
    assert np.isnan(s.position[0, 0]) and np.isnan(s.angles[0]).all()
    np.testing.assert_array_equal(
        [s.position[0, 1:], s.velocity[0, 1:], s.acceleration[0, 1:]], [[0.0, -0.5], [0.0, 0.0], [0.0, 0.0]]
    )
    np.testing.assert_array_equal(VehicleMotion.still().sample([np.inf]).angles, [[0.0, 0.0, 0.0]])


def test_cached_terms_leave_equality_hashing_and_pickling_alone() -> None:
    motion, twin = _mixed_motion(), _mixed_motion()
    before = motion.sample([0.3]).angles
    assert motion == twin and hash(motion) == hash(twin)
    restored = pickle.loads(pickle.dumps(motion))
    assert restored == motion
    np.testing.assert_array_equal(restored.sample([0.3]).angles, before)
    changed = dataclasses.replace(motion, z=SineSeries(terms=(SineTerm(1.0, 1.0),)))
    assert changed.sample([math.pi / 2]).position[0, 2] == pytest.approx(1.0)
    assert changed.to_config()["x"] == motion.to_config()["x"]


def test_a_started_vehicle_joins_the_law_smoothly_and_its_derivatives_are_consistent() -> None:
    from uvm_correction.core.vehicle.motion import started_sample

    motion = VehicleMotion.paper()
    lead = 1.0
    for t in (0.0, 0.3, 2.0):  # the law itself from t = 0 on
        a, b = started_sample(motion, t, lead), motion.sample(t)
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.angle_rates, b.angle_rates)
    rest = started_sample(motion, -1.5, lead)
    np.testing.assert_array_equal(rest.position, motion.sample(-lead).position)
    assert not rest.velocity.any() and not rest.acceleration.any() and not rest.angle_rates.any()
    # Continuous at both joints: values, rates and accelerations from either side agree.
    for joint in (-lead, 0.0):
        before, after = started_sample(motion, joint - 1e-7, lead), started_sample(motion, joint + 1e-7, lead)
        for f in ("position", "velocity", "acceleration", "angles", "angle_rates", "angle_accelerations"):
            np.testing.assert_allclose(getattr(before, f), getattr(after, f), atol=1e-5, err_msg=f)
    # The jerk too (the estimator predicts across t = 0): one-sided differences of the acceleration.
    d = 1e-5
    for joint in (-lead, 0.0):
        samples = [started_sample(motion, joint + k * d, lead) for k in (-2, -1, 1, 2)]
        for f in ("acceleration", "angle_accelerations"):
            jerk_before = (getattr(samples[1], f) - getattr(samples[0], f)) / d
            jerk_after = (getattr(samples[3], f) - getattr(samples[2], f)) / d
            # 1.0e-3 rad/s^3 and 5.7e-4 m/s^3 apart measured at t = 0, shrinking with d (the
            # quintic smoothstep's jerk step there was 5.1 rad/s^3 and 2.7 m/s^3)
            np.testing.assert_allclose(jerk_before, jerk_after, atol=3e-3, err_msg=f)
    # Inside the ramp the rates are the derivatives of the values (central differences, h = 1e-5 s).
    h = 1e-5
    for t in (-0.9, -0.5, -0.1):
        lo, mid, hi = (started_sample(motion, t + d, lead) for d in (-h, 0.0, h))
        np.testing.assert_allclose(mid.velocity, (hi.position - lo.position) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(mid.acceleration, (hi.velocity - lo.velocity) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(mid.angle_rates, (hi.angles - lo.angles) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(
            mid.angle_accelerations, (hi.angle_rates - lo.angle_rates) / (2 * h), atol=1e-7
        )
