"""The core's layout is the paper's block diagram: one subpackage per block, imports one way.

Each module's imports are read with :mod:`ast` (every ``import`` and ``from`` at any depth,
lazy ones in functions included), so an arrow from a lower block to a higher one fails here.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

CORE = Path(__file__).resolve().parents[1] / "uvm_correction" / "core"
# Lowest first: a block may import only the blocks before it (and itself).
BLOCKS = ["rotation", "vehicle", "program", "correction", "arm", "drives", "world", "runners"]
FOUNDATIONS = {"rotation.py", "__init__.py"}


def _core_imports(path: Path) -> set[str]:
    """The core blocks a module imports (``uvm_correction.core.<block>...``)."""
    blocks: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module]
            if node.module == "uvm_correction.core":
                names = [f"uvm_correction.core.{alias.name}" for alias in node.names]
        for name in names:
            parts = name.split(".")
            if parts[:2] == ["uvm_correction", "core"] and len(parts) > 2:
                blocks.add(parts[2])
    return blocks


def _block_of(path: Path) -> str:
    relative = path.relative_to(CORE)
    return relative.parts[0].removesuffix(".py")


def test_the_core_top_level_holds_only_the_blocks_and_the_foundations() -> None:
    files = {p.name for p in CORE.iterdir() if p.is_file() and p.suffix == ".py"}
    folders = {p.name for p in CORE.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    assert files == FOUNDATIONS
    assert folders == set(BLOCKS) - {"rotation"}


@pytest.mark.parametrize("module", sorted(CORE.rglob("*.py")), ids=lambda p: str(p.relative_to(CORE)))
def test_no_import_runs_from_a_lower_block_to_a_higher_one(module: Path) -> None:
    own = BLOCKS.index(_block_of(module)) if _block_of(module) in BLOCKS else 0
    higher = {block for block in _core_imports(module) if BLOCKS.index(block) > own}
    assert not higher, f"{module.relative_to(CORE)} imports the higher block(s) {sorted(higher)}"


def test_every_block_says_which_block_it_is() -> None:
    for block in BLOCKS[1:]:
        doc = ast.get_docstring(ast.parse((CORE / block / "__init__.py").read_text()))
        assert doc, f"core/{block}/__init__.py has no docstring"
        if block not in {"world", "runners"}:  # the paper's own blocks name their box of Fig. 3
            assert "Fig. 3" in doc, f"core/{block}/__init__.py does not name its block of Fig. 3"


def test_the_checker_sees_an_upward_import(tmp_path: Path) -> None:
    """The rule is not vacuous: an arrow from vehicle to runners is found."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from uvm_correction.core.runners import simulator\n")
    assert _core_imports(bad) == {"runners"}
