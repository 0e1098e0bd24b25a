"""Scenario files: malformed YAML, unknown keys, wrong types, unsafe text: a clear error, no code run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from uvm_correction.core.drives.actuator import ActuatorParameters
from uvm_correction.core.runners.scenario import ScenarioError, load_scenario
from uvm_correction.paths import config_file

PAPER = config_file("paper_scenario.yaml")


def paper_with(tmp_path: Path, edit: dict[str, dict[str, object]]) -> Path:
    """The paper scenario with ``edit`` merged into its sections, written to a file."""
    data = yaml.safe_load(PAPER.read_text())
    data["arm"]["urdf"] = str(config_file("puma3.urdf"))  # the edited copy lives elsewhere
    for section, values in edit.items():
        data.setdefault(section, {}).update(values)
    path = tmp_path / "edited.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_paper_scenario_loads() -> None:
    scenario = load_scenario(PAPER)
    assert scenario.name == "paper" and scenario.duration == 10.0


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ({"trajectory": {"sped": 0.1}}, r"trajectory\.sped: unknown key \(allowed: .*speed"),
        ({"simulation": {"duration": "ten"}}, r"simulation\.duration: expected a number, got 'ten'"),
        ({"simulation": {"duration": float("nan")}}, r"simulation\.duration: must be finite"),
        ({"trajectory": {"gx": "__import__('os').system('true')"}}, r"trajectory\.gx.*not allowed"),
        ({"trajectory": {"gx": "0.3*foo(y)"}}, r"trajectory\.gx.*function 'foo' is not allowed"),
        ({"trajectory": {"gx": "0.3*sin(7*y"}}, r"trajectory\.gx"),
        ({"arm": {"mount_position": [0.1, 0.2]}}, r"arm\.mount_position: expected a list of 3 numbers"),
        ({"control": {"law": "magic"}}, r"control\.law"),
        ({"actuator": {"gear_ratio": [100.0, -1.0, 100.0]}}, r"actuator\.gear_ratio: must be > 0"),
        ({"actuator": {"voltage_limit": []}}, r"actuator\.voltage_limit: expected a number or a list"),
        ({"actuator": {"gear": 100.0}}, r"actuator\.gear: unknown key"),
    ],
)
def test_bad_values_are_refused_naming_the_key(tmp_path: Path, edit: dict, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        load_scenario(paper_with(tmp_path, edit))


def test_malformed_yaml_names_the_file_and_the_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\ntrajectory:\n  gx: [1, 2\n")
    with pytest.raises(ScenarioError, match=r"(?s)broken\.yaml: malformed YAML.*line 3"):
        load_scenario(path)


def test_yaml_tags_are_not_constructed(tmp_path: Path) -> None:
    """safe_load: a Python object tag is refused, so nothing is imported or run."""
    marker = tmp_path / "ran"
    path = tmp_path / "tagged.yaml"
    path.write_text(f"name: !!python/object/apply:os.system ['touch {marker}']\n")
    with pytest.raises(ScenarioError, match="malformed YAML"):
        load_scenario(path)
    assert not marker.exists()


def test_offline_sim_exits_2_with_the_message(tmp_path: Path) -> None:
    path = paper_with(tmp_path, {"trajectory": {"sped": 0.1}})
    result = subprocess.run(
        [sys.executable, "-m", "uvm_correction.tools.offline_sim", "--scenario", str(path), "--quiet"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2, result.stderr
    assert "trajectory.sped: unknown key" in result.stderr


def test_actuator_keys_give_each_joint_its_motor(tmp_path: Path) -> None:
    edit = {
        "actuator": {"gear_ratio": [160.0, 100.0, 60.0], "resistance": 0.3, "voltage_limit": [24.0, 48, 12]}
    }
    scenario = load_scenario(paper_with(tmp_path, edit))
    motors = scenario.joint_actuators(3)
    assert [m.gear_ratio for m in motors] == [160.0, 100.0, 60.0]
    assert [m.resistance for m in motors] == [0.3] * 3
    assert [m.voltage_limit for m in motors] == [24.0, 48.0, 12.0]
    assert load_scenario(PAPER).joint_actuators(3) == (ActuatorParameters(),) * 3  # the paper's motor
    with pytest.raises(
        ScenarioError, match=r"actuator\.gear_ratio: expected one value or one per joint \(6\), got 3"
    ):
        scenario.joint_actuators(6)
