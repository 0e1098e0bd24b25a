"""config/foxglove_layout.json is valid JSON whose panels exist and name only topics of the shipped bags."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from uvm_correction.bags.bag_io import bag_summary

ROOT = Path(__file__).resolve().parents[1]
LAYOUT = ROOT / "config" / "foxglove_layout.json"
BAGS = [ROOT / "bags" / name for name in ("paper_corrected", "paper_uncorrected")]
TOPIC = re.compile(r"^(/[A-Za-z0-9_/]+?)(?=[.\[{]|$)")


def _panel_ids(node: object) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert isinstance(node, dict) and {"first", "second"} <= set(node), node
    return _panel_ids(node["first"]) + _panel_ids(node["second"])


def _topic_of(path: str) -> str:
    """The topic a message path starts with."""
    match = TOPIC.match(path)
    assert match is not None, f"no topic at the start of the message path {path!r}"
    return match.group(1)


def _topics(config: dict[str, Any]) -> set[str]:
    """Every topic a panel config names: message paths, topic keys, layer topics."""
    found: set[str] = set()
    for path in config.get("paths", []):
        found.add(_topic_of(path["value"]))
    if "topicPath" in config:
        found.add(_topic_of(str(config["topicPath"])))
    found |= set(config.get("topics", {}))
    for layer in config.get("layers", {}).values():
        if layer.get("sourceType") == "topic":
            found.add(layer["topic"])
    return found


def test_layout_is_json_with_every_panel_configured() -> None:
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    ids = _panel_ids(layout["layout"])
    assert sorted(ids) == sorted(layout["configById"])
    kinds = {panel.split("!")[0] for panel in ids}
    assert {"3D", "Plot", "RawMessages"} <= kinds


@pytest.mark.parametrize("bag", BAGS, ids=lambda b: b.name)
def test_layout_names_only_topics_of_the_shipped_bags(bag: Path) -> None:
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    named = set().union(*(_topics(c) for c in layout["configById"].values()))
    assert {"/viz/markers", "/robot_description", "/viz/eps", "/joint_states"} <= named
    present = set(bag_summary(bag))
    assert named <= present, f"topics of the layout missing in {bag}: {sorted(named - present)}"
    assert {"/tf", "/tf_static"} <= present  # the 3D panel's frames
