"""docs/world_keys.md: generated from the world's dataclasses, current, one row per key."""

from __future__ import annotations

import dataclasses

from uvm_correction.tools import world_keys


def test_the_generated_page_is_current() -> None:
    assert world_keys.main(["--check"]) == 0, f"run `{world_keys.COMMAND}`"


def test_every_key_has_a_row_with_its_meaning() -> None:
    page = world_keys.render()
    for _, kind in world_keys.SECTIONS:
        docs = world_keys.field_docs(kind)
        for field in dataclasses.fields(kind):
            if field.name in world_keys.SKIPPED:
                continue
            assert f"| `{field.name}` |" in page, field.name
            assert docs.get(field.name), f"{kind.__name__}.{field.name} has no docstring"
