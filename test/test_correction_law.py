"""CMT's correction law (core/correction/law.py): the weight, its rate limit, and the same law in cmt,
offline_sim and the envelope."""

from __future__ import annotations

import numpy as np
import pytest

from uvm_correction.core.correction.law import (
    WEIGHT_RATE,
    CorrectionLaw,
    CorrectionWeight,
    target_weight,
    weighted_series,
)
from uvm_correction.core.correction.transform import correct
from uvm_correction.core.rotation import rotation_matrix
from uvm_correction.core.runners import simulator
from uvm_correction.core.runners.envelope import CellRunner
from uvm_correction.core.runners.scenario import MeasurementModel, Scenario, load_scenario
from uvm_correction.core.vehicle.sensor_model import NS_PER_S, load_sensor_preset


def test_the_weight_minimises_the_expected_squared_error() -> None:
    # target P + w d with the estimate's error of variance s2 along d: E|err|^2 = (1 - w)^2 d2 + w^2 s2
    d2, s2 = 0.01, 0.0025
    ws = np.linspace(0.0, 1.0, 10001)
    best = ws[np.argmin((1.0 - ws) ** 2 * d2 + ws**2 * s2)]
    assert abs(target_weight(d2, s2) - best) <= 1e-4
    assert target_weight(0.0, s2) == 1.0


def test_the_weight_moves_at_most_its_rate_smoothly_and_says_when_it_ramps() -> None:
    law = CorrectionWeight()
    period = 10_000_000  # 10 ms
    assert law.update(0, 0.01, 1e-12) == pytest.approx(1.0)
    # the std jumps to 10x the correction: the limited weight falls by WEIGHT_RATE per second, and the
    # applied one follows it without a kink, never faster
    limited, weights = [], []
    for k in range(1, 40):
        weights.append(law.update(k * period, 0.01, 1.0))
        limited.append(law.limited)
    assert np.allclose(np.diff([1.0, *limited]), -WEIGHT_RATE * 0.01)
    steps = np.diff([1.0, *weights])
    assert np.all(steps <= 0.0) and np.all(steps >= -WEIGHT_RATE * 0.01 * (1.0 + 1e-9))
    assert np.max(np.abs(np.diff(steps))) < 0.4 * WEIGHT_RATE * 0.01  # measured 0.0036 per tick
    assert law.ramping()
    for k in range(40, 100):
        law.update(k * period, 0.01, 1.0)
    assert law.limited == law.target and not law.ramping()  # arrived at 0.0099
    assert abs(law.weight - law.target) < 1e-3
    # a target that jitters around the weight (noise) is followed at once: no ramp
    for k in range(100, 200):
        law.update(k * period, 0.01, 0.0109 if k % 2 else 0.0111)
    assert law.limited == law.target and not law.ramping()


def test_cmts_law_target_by_target_is_the_runs_series() -> None:
    rng = np.random.default_rng(3)
    n = 500
    stamps = np.arange(n, dtype=np.int64) * 1_000_000
    target = rng.normal(0.0, 0.5, (n, 3)) + (1.0, 0.0, 0.5)
    position = rng.normal(0.0, 0.05, (n, 3))
    rotation = rotation_matrix(*rng.normal(0.0, 0.05, (3, n)))
    pstd = np.abs(rng.normal(0.0, 0.05, (n, 3)))  # measured: weights 0.63 to 0.76
    astd = np.abs(rng.normal(0.0, 0.02, (n, 3)))
    series, weights = weighted_series(stamps, target, position, rotation, pstd, astd)
    law = CorrectionLaw()
    one = [
        law.apply(int(stamps[k]), target[k], position[k], rotation[k], tuple(pstd[k]), tuple(astd[k]))
        for k in range(n)
    ]
    assert np.max(np.abs(np.array([w.target for w in one]) - series)) <= 1e-12
    assert np.max(np.abs(np.array([w.weight for w in one]) - weights)) <= 1e-12
    assert weights.min() < 0.7


@pytest.fixture(scope="module")
def usbl() -> Scenario:
    preset = load_sensor_preset("usbl")
    return load_scenario(None).with_changes(
        measurement=MeasurementModel.from_sensors(preset, preset="usbl", estimator=True)
    )


def test_offline_sim_and_the_envelope_correct_with_the_same_weighted_law(usbl: Scenario) -> None:
    inputs = simulator._inputs(usbl, True, simulator.load_arm(usbl), fast=True)  # what simulate() runs
    vehicle = inputs.vehicle
    assert vehicle is not None
    stamps = np.round(inputs.times * NS_PER_S).astype(np.int64)
    program = inputs.program.position
    # offline_sim's P* is the law's on its own estimate
    law, weights = weighted_series(
        stamps, program, vehicle.position, vehicle.rotation, vehicle.position_std, vehicle.attitude_std
    )
    assert np.max(np.abs(inputs.target_body - law)) <= 1e-12
    # and the weighting matters here: a runner that skipped it would be this far off.
    # Measured (seed 1, over [0, 10] s): weights 0.32 to 0.89, P* up to 29.3 mm from the unweighted one.
    keep = inputs.times >= 0.0
    full = correct(program, vehicle.position, vehicle.rotation)
    assert weights[keep].min() < 0.5
    assert np.max(np.linalg.norm(inputs.target_body[keep] - full[keep], axis=1)) > 10e-3
    # the envelope's 1 x 1 cell corrects with the same P*
    runner = CellRunner(usbl, 1e-3)
    _, _, envelope_target = runner._measured(usbl)
    assert np.max(np.abs(envelope_target - inputs.target_body)) <= 1e-12
