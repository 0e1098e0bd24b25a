"""docs/parameters.md is what the nodes declare: regenerated in memory and compared."""

from __future__ import annotations

from uvm_correction.ros.params import ParameterSpec
from uvm_correction.tools import parameter_tables


def test_the_generated_page_is_current() -> None:
    current = parameter_tables.DOC.read_text(encoding="utf-8") if parameter_tables.DOC.is_file() else ""
    assert current == parameter_tables.render(), (
        f"docs/parameters.md is stale (or missing): run `{parameter_tables.COMMAND}` and commit the page"
    )


def test_every_declared_parameter_has_a_row_under_its_node() -> None:
    text = parameter_tables.render()
    for node in parameter_tables.NODES:
        section = text.split(f"\n## {node}\n", 1)[1].split("\n## ", 1)[0]
        for spec in parameter_tables.node_parameters(node):
            assert f"| `{spec.name}` |" in section, f"{node}: no row for {spec.name}"


def test_a_row_carries_type_default_range_unit_and_read_only() -> None:
    spec = ParameterSpec("rate", 200.0, "[Hz] publication rate", minimum=0.1, maximum=2000.0, read_only=True)
    assert parameter_tables.table([spec])[2] == (
        "| `rate` | float | `200` | [0.1, 2000] | Hz | publication rate | yes |"
    )
    trailing = ParameterSpec("mode", "a", "how it runs [-]", choices=("a", "b"))
    row = parameter_tables.table([trailing])[2]
    assert row == "| `mode` | string | `'a'` | a, b | - | how it runs | no |"
