"""Offline runs on the engine (core/runners/world_run.py, world_envelope.py, online_sensors.py)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from uvm_correction.core.drives.actuator import ActuatorParameters, discretize
from uvm_correction.core.drives.load_feedforward import place_triple_pole
from uvm_correction.core.rotation import matrix_from_quaternion, rotation_matrix
from uvm_correction.core.runners import world_run
from uvm_correction.core.runners.online_sensors import loop_safe_angular_jerk_psd, quaternion_xyzw
from uvm_correction.core.runners.scenario import MeasurementModel, Scenario, load_scenario
from uvm_correction.core.runners.simulator import load_arm
from uvm_correction.core.runners.world_envelope import binding_limit
from uvm_correction.core.runners.world_run import WorldFigures, simulate_on_world
from uvm_correction.core.vehicle.sensor_model import load_sensor_preset

CONFIG = Path(__file__).resolve().parents[1] / "config"
SEA = CONFIG / "bluerov2_heavy_alpha5_sea_scenario.yaml"


def test_a_free_vehicle_run_is_deterministic_and_the_correction_works() -> None:
    """Two short runs of the shipped sea scenario give the same numbers; the correction removes
    most of what the vehicle's motion does to the tool."""
    scenario = load_scenario(SEA).with_changes(duration=0.5)
    arm = load_arm(scenario)
    first, figures = simulate_on_world(scenario, corrected=True, arm=arm)
    second, _ = simulate_on_world(scenario, corrected=True, arm=arm)
    assert np.array_equal(first.effector, second.effector)
    uncorrected, _ = simulate_on_world(scenario, corrected=False, arm=arm)
    corrected_max, uncorrected_max = first.point_summary().maximum, uncorrected.point_summary().maximum
    # measured over 0.5 s: corrected 0.0070 mm, uncorrected 33.4 mm (the vehicle moved 34.3 mm)
    assert corrected_max < 0.021e-3
    assert uncorrected_max > 11e-3
    assert figures.fk_gap_max <= 1e-9  # measured 2.3e-15 m
    assert figures.vehicle_excursion_max > 11e-3
    assert np.all(np.isfinite(first.effector))


def test_the_paper_drive_runs_on_a_prescribed_vehicle() -> None:
    scenario = load_scenario(CONFIG / "paper_engine_scenario.yaml").with_changes(duration=0.3)
    result, figures = simulate_on_world(scenario, corrected=True, arm=load_arm(scenario))
    assert figures.fk_gap_max <= 1e-9
    assert np.abs(result.voltages).max() > 0.0  # the CS's voltages drive the motors
    # measured 0.183 mm over the first 0.3 s with the load feedforward (0.45 mm without)
    assert result.point_summary().maximum < 0.5e-3


def _paper_engine_second(load_feedforward: str, cs_integral: bool = False) -> Scenario:
    """One second of the paper's scenario on the engine, with the load model and CS given."""
    scenario = load_scenario(CONFIG / "paper_engine_scenario.yaml").with_changes(duration=1.0)
    assert scenario.world is not None
    world = dataclasses.replace(scenario.world, load_feedforward=load_feedforward, cs_integral=cs_integral)
    return dataclasses.replace(scenario, world=world)


def test_the_load_feedforward_removes_what_the_links_add_to_w_of_s() -> None:
    """On the engine the links load the motor; the package's model of that load, fed forward,
    takes most of it away, and all of it but the water's model error (fluid forces off)."""
    with_load = _paper_engine_second("drag")
    arm = load_arm(with_load)
    loaded, _ = simulate_on_world(with_load, corrected=True, arm=arm)
    bare, _ = simulate_on_world(_paper_engine_second("none"), corrected=True, arm=arm)
    # measured over 1 s: 0.251 mm with the feedforward, 0.756 mm without
    assert loaded.point_summary().maximum < 0.75e-3
    assert bare.point_summary().maximum > 0.5e-3


def test_without_the_waters_forces_the_rigid_feedforward_meets_the_builtin_figure(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """What is left with the feedforward is the engine's fluid forces the package's water model gets
    wrong: with them off, the rigid-body feedforward is as good as the decoupled plant."""
    plain = world_run.world_config
    monkeypatch.setattr(
        world_run,
        "world_config",
        lambda scenario, section, drive: dataclasses.replace(
            plain(scenario, section, drive), fluid_forces=False
        ),
    )
    scenario = _paper_engine_second("rigid")
    result, _ = simulate_on_world(scenario, corrected=True, arm=load_arm(scenario))
    # measured over 1 s: 0.023 mm (0.542 mm with no feedforward; 0.036 mm over the 10 s run)
    assert result.point_summary().maximum < 0.07e-3


def test_the_cs_with_its_integral_meets_the_paper_target_on_the_engine() -> None:
    """The shipped set-up (drag feedforward, the CS's integral): the water's model error left to the
    integral's three poles at the CS's bandwidth."""
    scenario = _paper_engine_second("drag", cs_integral=True)
    result, _ = simulate_on_world(scenario, corrected=True, arm=load_arm(scenario))
    # measured over 1 s: 0.033 mm (0.251 mm with the PD CS; 0.036 mm over the 10 s run)
    assert result.point_summary().maximum < 0.1e-3


def test_the_integrals_gains_put_every_pole_at_the_bandwidth() -> None:
    params, period, bandwidth = ActuatorParameters(), 1e-3, 20.0
    kp, kd, ki = place_triple_pole(params, period, bandwidth)
    a2, b2 = discretize(params, period)
    closed = np.zeros((3, 3))
    closed[:2, :2] = a2 - np.outer(b2, [kp, kd])
    closed[:2, 2] = b2 * ki
    closed[2] = (-period, 0.0, 1.0)
    poles = np.linalg.eigvals(closed)
    # a triple eigenvalue is sensitive: 1e-5 relative is what double precision gives it
    assert np.allclose(poles, np.exp(-bandwidth * period), atol=1e-4)
    assert kp == pytest.approx(120.0, rel=0.02) and ki == pytest.approx(
        800.0, rel=0.03
    )  # continuous (s + p)^3


@pytest.mark.parametrize(
    "figures, eps, drive, limit",
    [
        (WorldFigures(0.0, 0.0, 0.0, 0.0, 1.0), 1e-4, "servo", "none"),
        (WorldFigures(0.0, 0.0, 0.0, 2.0, 1.0, 0.5, 10), 1e-2, "servo", "thrust"),
        (WorldFigures(0.0, 0.0, 0.0, 0.5, 1.0, 0.5, 10), 1e-2, "servo", "workspace"),
        (WorldFigures(0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 10), 1e-2, "servo", "torque"),
        (WorldFigures(0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 10), 1e-2, "paper", "voltage"),
        (WorldFigures(0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0), 1e-2, "servo", "tracking"),
    ],
)
def test_the_binding_limit_rule(figures: WorldFigures, eps: float, drive: str, limit: str) -> None:
    assert binding_limit(figures, eps, 1e-3, 1.0, drive) == limit


def test_the_sensors_quaternion_is_the_rotation() -> None:
    rng = np.random.default_rng(2)
    for _ in range(50):
        rotation = rotation_matrix(*rng.uniform(-3.0, 3.0, 3))
        q = quaternion_xyzw(rotation)
        assert q[3] >= 0.0
        assert np.allclose(matrix_from_quaternion(np.array(q)), rotation, atol=1e-12)
    half_turn = np.diag([1.0, -1.0, -1.0])
    assert np.allclose(matrix_from_quaternion(np.array(quaternion_xyzw(half_turn))), half_turn, atol=1e-12)


def _sea_with_dvl_ins(duration: float) -> Scenario:
    measurement = MeasurementModel.from_sensors(
        load_sensor_preset("dvl_ins"), preset="dvl_ins", estimator=True
    )
    return load_scenario(SEA).with_changes(duration=duration, measurement=measurement)


def test_the_rate_tracker_is_kept_within_the_imus_latency() -> None:
    dvl_ins = load_sensor_preset("dvl_ins")
    # R dt / tau^4 = 0.0005^2 * 0.005 / 0.05^4
    assert loop_safe_angular_jerk_psd(dvl_ins, 1.0) == pytest.approx(2.0e-4)
    assert loop_safe_angular_jerk_psd(dataclasses.replace(dvl_ins, latency=0.0), 1.0) == 1.0
    assert loop_safe_angular_jerk_psd(dataclasses.replace(dvl_ins, gyro_latency=0.005), 1.0) == 1.0


def test_the_estimated_vehicle_does_not_ring_through_the_arm() -> None:
    """dvl_ins on the free vehicle: the estimate's 50 ms prediction no longer closes a ringing loop
    through the arm's reaction (module text of core/runners/online_sensors.py)."""
    scenario = _sea_with_dvl_ins(3.0)
    result, _ = simulate_on_world(scenario, corrected=True, arm=load_arm(scenario))
    rms = result.point_summary().rms
    # measured over 3 s: 1.96 mm RMS, 2.88 mm max (10.6 mm RMS, the joints at their speed limit,
    # with the estimator's default tracker)
    assert rms < 4e-3
    joint_speed = np.abs(np.diff(result.joint_positions, axis=0)).max() / scenario.control_period
    assert joint_speed < 1.0  # measured 0.46 rad/s (2 rad/s, the limit, while it rang)
