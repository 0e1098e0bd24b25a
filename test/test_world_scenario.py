"""The scenario's world: section: parsed, checked naming the key, and the shipped files load."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from uvm_correction.core.runners.scenario import ScenarioError, load_scenario, scenario_from_mapping
from uvm_correction.core.runners.world_scenario import world_section

CONFIG = Path(__file__).resolve().parents[1] / "config"


def test_the_shipped_world_scenarios_load() -> None:
    paper = load_scenario(CONFIG / "paper_engine_scenario.yaml")
    assert paper.world is not None and paper.world.vehicle == "prescribed" and paper.world.drive == "paper"
    sea = load_scenario(CONFIG / "bluerov2_heavy_alpha5_sea_scenario.yaml")
    assert sea.world is not None and sea.world.vehicle == "free" and sea.world.drive == "servo"
    assert sea.world.sea.significant_height == 0.2 and sea.world.sea.peak_period == 5.0
    assert sea.world.sea.current == (0.1, 0.0, 0.0) and sea.world.servo_rate == 100.0
    assert load_scenario(CONFIG / "paper_scenario.yaml").world is None


@pytest.mark.parametrize(
    "section, words",
    [
        ({"engine": "bullet"}, "world.engine"),
        ({"drive": "hydraulic"}, "world.drive"),
        ({"sea": {"height": 1.0}}, "world.sea.height"),
        ({"sea": {"significant_height": -1.0}}, "sea.significant_height"),
        ({"vehicle": "towed"}, "world.vehicle"),
        ({"load_feedforward": "guess"}, "world.load_feedforward"),
        ({"cs_integral": "yes"}, "world.cs_integral"),
        ({"colour": "red"}, "world.colour"),
    ],
)
def test_a_bad_world_key_is_named(section: dict[str, object], words: str) -> None:
    with pytest.raises(ValueError, match=words.replace(".", r"\.")):
        world_section(section)


def test_a_bad_world_section_is_a_scenario_error() -> None:
    data = yaml.safe_load((CONFIG / "paper_engine_scenario.yaml").read_text())
    data["world"]["drive"] = "steam"
    with pytest.raises(ScenarioError, match=r"world\.drive"):
        scenario_from_mapping(data, base_dir=CONFIG)
