"""Offline runs on the engine (core/runners/world_run.py, world_envelope.py, online_sensors.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uvm_correction.core.rotation import matrix_from_quaternion, rotation_matrix
from uvm_correction.core.runners.online_sensors import quaternion_xyzw
from uvm_correction.core.runners.scenario import load_scenario
from uvm_correction.core.runners.simulator import load_arm
from uvm_correction.core.runners.world_envelope import binding_limit
from uvm_correction.core.runners.world_run import WorldFigures, simulate_on_world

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
    # measured 0.45 mm over the first 0.3 s (1.12 mm over the whole 10 s run)
    assert result.point_summary().maximum < 1.3e-3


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
