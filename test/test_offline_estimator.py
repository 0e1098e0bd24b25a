"""The offline simulator with the sensor model and the estimator: the accuracy per preset, a random
drift, and the scenario's ``measurement`` keys (presets, overrides, refusals)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from test_estimator import random_drift

from uvm_correction.core.arm.closed_form import ArmModel
from uvm_correction.core.runners.metrics import ErrorSummary
from uvm_correction.core.runners.scenario import MeasurementModel, Scenario, ScenarioError, load_scenario
from uvm_correction.core.runners.simulator import RunResult, simulate
from uvm_correction.core.vehicle.sensor_model import SensorParameters, load_sensor_preset
from uvm_correction.paths import config_file
from uvm_correction.tools.offline_sim import estimate_lines, parse_args, scenario_for

MM = 1e-3


@pytest.fixture(scope="module")
def uncorrected(scenario: Scenario, arm: ArmModel) -> ErrorSummary:
    return simulate(scenario, corrected=False, arm=arm).point_summary()  # 115.2 / 73.9 mm


def run(scenario: Scenario, arm: ArmModel, params: SensorParameters) -> RunResult:
    return simulate(
        scenario.with_changes(measurement=MeasurementModel.from_sensors(params, estimator=True)), arm=arm
    )


# (preset, changes, seed, eps_max bound, eps_rms bound); the measured figures in the comments
CASES = [
    ("paper", {}, 1, 0.05 * MM, None),  # 0.015 / 0.007 mm (target 0.3 mm)
    ("paper", {"latency": 0.05}, 1, 0.3 * MM, None),  # 0.095 / 0.062 mm (target 0.5 mm)
    ("paper", {"latency": 0.1}, 1, 1.0 * MM, None),  # 0.41 / 0.27 mm (target 1 mm)
    ("dvl_ins", {}, 1, 8.0 * MM, 2.5 * MM),  # 3.75 / 1.86 mm; seeds 2-4: 2.9-4.0 / 1.5-2.1 mm
    ("dvl_ins", {}, 2, 8.0 * MM, 2.5 * MM),
    ("paper_accuracy", {}, 1, 20.0 * MM, 7.0 * MM),  # 9.4 / 5.7 mm; seeds 2-4: 8.1-9.0 / 4.7-5.2 mm
    ("paper_accuracy", {}, 2, 20.0 * MM, 7.0 * MM),
    ("usbl", {}, 1, 110.0 * MM, 60.0 * MM),  # 73.7 / 41.7 mm; seeds 2-4: 71-86 / 39-47 mm
    ("usbl", {}, 2, 110.0 * MM, 60.0 * MM),
]


@pytest.mark.parametrize(("preset", "changes", "seed", "max_bound", "rms_bound"), CASES)
def test_each_preset_meets_its_bound_and_beats_no_correction(
    scenario: Scenario,
    arm: ArmModel,
    uncorrected: ErrorSummary,
    preset: str,
    changes: dict[str, Any],  # SensorParameters fields
    seed: int,
    max_bound: float,
    rms_bound: float | None,
) -> None:
    result = run(scenario, arm, replace(load_sensor_preset(preset), seed=seed, **changes))
    summary = result.point_summary()
    assert np.all(np.isfinite(result.effector)) and np.all(np.isfinite(result.voltages))
    assert summary.maximum <= max_bound
    if rms_bound is not None:
        assert summary.rms <= rms_bound
    assert summary.maximum < uncorrected.maximum and summary.rms < uncorrected.rms
    assert result.saturated_ticks == 0
    assert result.vehicle is not None and np.all(result.vehicle.position_std > 0.0)


def test_the_shipped_scenario_reads_the_estimator_with_perfect_sensors(scenario: Scenario) -> None:
    measurement = scenario.measurement
    assert measurement.estimator and measurement.preset == "paper"
    assert measurement.sensor_parameters() == load_sensor_preset("paper")


@pytest.mark.parametrize("seed", [11, 12])
def test_a_random_band_limited_drift_is_corrected(scenario: Scenario, arm: ArmModel, seed: int) -> None:
    drifting = scenario.with_changes(
        vehicle_motion=random_drift(seed),
        measurement=MeasurementModel.from_sensors(
            replace(load_sensor_preset("dvl_ins"), seed=seed), estimator=True
        ),
    )
    corrected = simulate(drifting, arm=arm).point_summary()
    plain = simulate(drifting, corrected=False, arm=arm).point_summary()
    # measured: 4.4 / 1.9 and 4.4 / 2.2 mm corrected, 170-180 / 106 mm without
    assert corrected.maximum <= 12.0 * MM and corrected.rms <= 6.0 * MM
    assert corrected.maximum < 0.1 * plain.maximum and corrected.rms < 0.1 * plain.rms


def test_the_direct_path_is_kept(scenario: Scenario, arm: ArmModel) -> None:
    short = scenario.with_changes(duration=2.0)
    direct = simulate(short.with_changes(measurement=MeasurementModel(latency=0.05)), arm=arm).point_summary()
    estimated = simulate(
        short.with_changes(measurement=MeasurementModel(latency=0.05, estimator=True)), arm=arm
    ).point_summary()
    # measured over 2 s: 12.2 mm direct, 0.095 mm through the estimator's prediction
    assert direct.maximum > 5.0 * MM
    assert estimated.maximum < 0.05 * direct.maximum


# -- the scenario's measurement section ---------------------------------------------------------


def paper_with_measurement(tmp_path: Path, measurement: dict[str, object]) -> Path:
    data = yaml.safe_load(config_file("paper_scenario.yaml").read_text())
    data["arm"]["urdf"] = str(config_file("puma3.urdf"))
    data["measurement"] = measurement
    path = tmp_path / "edited.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_preset_is_read_and_the_sections_keys_override_it(tmp_path: Path) -> None:
    path = paper_with_measurement(
        tmp_path, {"preset": "dvl_ins", "latency": 0.1, "seed": 9, "estimator": True}
    )
    measurement = load_scenario(path).measurement
    expected = replace(load_sensor_preset("dvl_ins"), latency=0.1, seed=9)
    assert measurement.sensor_parameters() == expected and measurement.preset == "dvl_ins"
    # a preset given as a path, relative to the scenario's folder
    (tmp_path / "mine.yaml").write_text("nav_rate: 5.0\nposition_noise: 0.003\n")
    mine = load_scenario(paper_with_measurement(tmp_path, {"preset": "./mine.yaml"})).measurement
    assert (mine.nav_rate, mine.position_noise, mine.gyro_rate) == (5.0, 0.003, 100.0)
    assert not mine.estimator  # the default: a scenario without the key keeps the direct path


@pytest.mark.parametrize(
    ("measurement", "message"),
    [
        ({"latncy": 0.1}, r"measurement\.latncy: unknown key \(allowed: .*latency"),
        ({"position_noise": "big"}, r"measurement\.position_noise: expected a number"),
        ({"outlier_probability": 0.1}, r"measurement\.outlier_probability: a dvl_ins fix has no outliers"),
        ({"gyro_rate": -1.0}, r"measurement\.gyro_rate: must be in"),
        ({"preset": "nope"}, r"measurement\.preset: sensor preset 'nope'.*nope\.yaml"),
        ({"preset": 3}, r"measurement\.preset: expected a preset name or path"),
        ({"estimator": "yes"}, r"measurement\.estimator: expected true or false"),
        ({"blend_time": -0.1}, r"measurement\.blend_time: must be >= 0"),
    ],
)
def test_bad_measurement_keys_are_refused_naming_the_key(
    tmp_path: Path, measurement: dict[str, object], message: str
) -> None:
    with pytest.raises(ScenarioError, match=message):
        load_scenario(paper_with_measurement(tmp_path, measurement))


def test_a_preset_with_an_unknown_key_names_the_file_and_the_key(tmp_path: Path) -> None:
    (tmp_path / "bad.yaml").write_text("nav_rate: 5.0\nwobble: 1\n")
    with pytest.raises(
        ScenarioError, match=r"measurement\.preset: sensor preset .*bad\.yaml: wobble: unknown key"
    ):
        load_scenario(paper_with_measurement(tmp_path, {"preset": str(tmp_path / "bad.yaml")}))


def test_offline_sim_takes_a_preset_and_a_seed_and_reports_the_estimate(
    scenario: Scenario, arm: ArmModel
) -> None:
    args = parse_args(["--sensors", "usbl", "--seed", "4"])
    chosen = scenario_for(args)
    assert chosen.measurement.sensor_parameters() == replace(load_sensor_preset("usbl"), seed=4)
    assert chosen.measurement.estimator
    result = simulate(chosen.with_changes(duration=1.0), arm=arm)
    (line,) = estimate_lines({"corrected": result, "uncorrected": simulate(chosen, corrected=False, arm=arm)})
    assert line.startswith("vehicle estimate (corrected): C error RMS") and "gated out" in line
