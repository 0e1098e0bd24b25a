"""The three arms' scenarios offline: accuracy with and without correction, pose mode, --json records."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from uvm_correction.core.runners.scenario import ScenarioError, load_scenario, scenario_from_mapping
from uvm_correction.core.runners.simulator import RunResult, load_arm, simulate
from uvm_correction.reporting.accuracy_table import AccuracyRow, format_table
from uvm_correction.tools.offline_sim import rate_lines, run_records

SHORT = 3.0
"""[s] of each scenario: keeps this file fast; the corrected eps_max over 3 s is within 25 % of the
whole 10 s run's (alpha5: 7.5e-6 against 9.8e-6 m)."""


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[RunResult, RunResult]]:
    out = {}
    for name in ("alpha5", "eca5e", "bravo7"):
        scenario = load_scenario(f"{name}_scenario.yaml").with_changes(duration=SHORT)
        arm = load_arm(scenario)
        out[name] = (
            simulate(scenario, corrected=True, arm=arm),
            simulate(scenario, corrected=False, arm=arm),
        )
    return out


# Measured over the first 3 s: corrected eps_max 7.5e-6, 1.1e-5, 1.2e-5 m; uncorrected 80, 101, 122 mm.
@pytest.mark.parametrize(("name", "bound"), [("alpha5", 2.2e-5), ("eca5e", 3.3e-5), ("bravo7", 3.7e-5)])
def test_each_arm_follows_the_world_path_on_the_drifting_vehicle(
    runs: dict[str, tuple[RunResult, RunResult]], name: str, bound: float
) -> None:
    corrected, uncorrected = runs[name]
    with_, without = corrected.point_summary().maximum, uncorrected.point_summary().maximum
    assert with_ <= bound  # the target is 0.5 mm
    assert without > 0.05  # the drift the correction removes
    assert without / with_ >= 1000.0  # the target is 100; measured 9000 to 10700


def test_pose_mode_holds_the_tool_orientation(runs: dict[str, tuple[RunResult, RunResult]]) -> None:
    corrected, uncorrected = runs["bravo7"]
    assert corrected.rotation_error is not None and uncorrected.rotation_error is not None
    assert float(np.max(corrected.rotation_error)) <= 3.4e-5  # measured 1.13e-5 rad; target 1 mrad
    assert float(np.max(uncorrected.rotation_error)) > 0.05  # the vehicle's own attitude swing
    assert runs["alpha5"][0].rotation_error is None


def test_torques_only_for_arms_with_inertials(runs: dict[str, tuple[RunResult, RunResult]]) -> None:
    assert runs["alpha5"][0].torques.shape == (301, 4)
    assert runs["bravo7"][0].torques.shape == (301, 6)
    assert runs["eca5e"][0].torques.shape == (0, 5)  # the vendor-style file has no inertials
    assert np.all(np.isfinite(runs["bravo7"][0].torques))


def test_json_records_and_the_rotation_column(runs: dict[str, tuple[RunResult, RunResult]]) -> None:
    corrected, uncorrected = runs["bravo7"]
    records = run_records({"with": corrected, "without": uncorrected})
    assert [r["label"] for r in records] == ["with", "without"]
    assert records[0]["corrected"] is True and records[1]["corrected"] is False
    assert records[0]["control_law"] == "feedforward"
    assert records[0]["eps_max_m"] == corrected.point_summary().maximum
    assert corrected.rotation_error is not None  # a pose-mode arm
    assert records[0]["eps_rot_max_rad"] == float(np.max(corrected.rotation_error))
    assert "eps_rot_max_rad" not in run_records({"with": runs["alpha5"][0]})[0]
    rows = [AccuracyRow("with", corrected.point_summary(), corrected.path_summary(), 1.2e-5)]
    table = format_table(rows, [])
    assert "eps_rot_max [mrad] |" in table and "| 0.0120 |" in table
    plain = format_table([AccuracyRow("with", corrected.point_summary(), corrected.path_summary())], [])
    assert "mrad" not in plain


def test_rate_lines_compare_with_the_urdf_limits(runs: dict[str, tuple[RunResult, RunResult]]) -> None:
    scenario = load_scenario("alpha5_scenario.yaml")
    lines = rate_lines(load_arm(scenario), {"with": runs["alpha5"][0]})
    assert lines[0].startswith("joint axis_e: asks up to ")
    assert "velocity limit used 2 rad/s, the URDF's 0.5 rad/s" in lines[0]


def test_scenario_arm_keys() -> None:
    scenario = load_scenario("bravo7_scenario.yaml")
    assert scenario.target_mode == "pose" and scenario.tip_link == "bravo_tool"
    assert scenario.mount_rpy == (math.pi, 0.0, math.pi / 2)
    expected = pin.rpy.rpyToMatrix(*scenario.orientation_rpy)
    np.testing.assert_allclose(scenario.target_rotation(), expected, atol=1e-15)
    base = load_scenario("paper_scenario.yaml")
    assert base.target_mode == "position" and base.joints == () and base.velocity_limits == ()


@pytest.mark.parametrize(
    ("arm", "message"),
    [
        ({"target_mode": "full"}, r"arm\.target_mode: 'full' is not one of position, pose"),
        ({"velocity_limits": ["fast"]}, r"arm\.velocity_limits: expected a number"),
        ({"velocity_limits": [0.0]}, r"arm\.velocity_limits: must be > 0"),
        ({"joints": "axis_e"}, r"arm\.joints: expected a list of joint names"),
        ({"mount_rpy": [0.0, 1.0]}, r"arm\.mount_rpy: expected a list of 3 numbers"),
    ],
)
def test_bad_arm_keys_name_the_key(arm: dict[str, object], message: str) -> None:
    data = {
        "simulation": {"duration": 1.0, "control_period": 0.001},
        "trajectory": {"gx": "0", "gz": "1", "speed": 0.1},
        "arm": {"mount_position": [0.0, 0.0, 0.0], **arm},
    }
    with pytest.raises(ScenarioError, match=message):
        scenario_from_mapping(data)
