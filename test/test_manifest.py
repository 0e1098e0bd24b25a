"""package.xml declares, as rosdep keys, every ROS package and Python module that ``uvm_correction/`` imports.

The imports are read with :mod:`ast` (``import`` and ``from`` at any depth, lazy ones in functions
included), mapped to rosdep keys through :data:`IMPORT_KEYS` and compared with the manifest's
``exec_depend`` both ways, so an integrator's ``rosdep install`` brings everything the nodes load.
A new third-party import fails here until it has a key in the mapping and in package.xml.
"""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "uvm_correction"
LOCAL_SOURCE = ROOT / "rosdep" / "uvm_correction.yaml"

IMPORT_KEYS: dict[str, str] = {
    # ROS packages: the key is the package's name.
    "ament_index_python": "ament_index_python",
    "builtin_interfaces": "builtin_interfaces",
    "diagnostic_msgs": "diagnostic_msgs",
    "eigenpy": "eigenpy",
    "geometry_msgs": "geometry_msgs",
    "nav_msgs": "nav_msgs",
    "pinocchio": "pinocchio",
    "rcl_interfaces": "rcl_interfaces",
    "rclpy": "rclpy",
    "rosgraph_msgs": "rosgraph_msgs",
    "sensor_msgs": "sensor_msgs",
    "std_msgs": "std_msgs",
    "std_srvs": "std_srvs",
    "tf2_msgs": "tf2_msgs",
    "trajectory_msgs": "trajectory_msgs",
    "visualization_msgs": "visualization_msgs",
    # Python modules: the system package's key, or python3-<name>-pip where only pip has it.
    "distributed": "python3-distributed",
    "matplotlib": "python3-matplotlib",
    "mcap": "python3-mcap-pip",
    "mujoco": "python3-mujoco-core-pip",
    "numpy": "python3-numpy",
    "rosbags": "python3-rosbags-pip",
    "threadpoolctl": "python3-threadpoolctl",
    "tqdm": "python3-tqdm",
    "yaml": "python3-yaml",
}
"""Top-level import name -> rosdep key."""

NOT_IMPORTED: dict[str, str] = {
    "rmw_fastrtps_cpp": "the middleware scripts/ros_local_env.sh selects (RMW_IMPLEMENTATION)",
}
"""Keys the package needs at run time without importing them, and why."""


def _imports(path: Path) -> set[str]:
    """The top-level names of the absolute imports in ``path``."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def _third_party_imports() -> dict[str, list[str]]:
    """Import name -> the package's modules that import it (standard library and itself left out)."""
    found: dict[str, list[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        for name in _imports(path) - set(sys.stdlib_module_names) - {"uvm_correction", "__future__"}:
            found.setdefault(name, []).append(str(path.relative_to(ROOT)))
    return found


def _manifest(tag: str) -> list[str]:
    return [str(element.text).strip() for element in ET.parse(ROOT / "package.xml").getroot().iter(tag)]


def test_every_import_has_a_rosdep_key() -> None:
    unmapped = {name: where for name, where in _third_party_imports().items() if name not in IMPORT_KEYS}
    assert not unmapped, f"imports without a rosdep key in test_manifest.IMPORT_KEYS: {unmapped}"


def test_package_xml_declares_every_imported_key() -> None:
    declared = set(_manifest("exec_depend")) | set(_manifest("depend"))
    missing = {
        IMPORT_KEYS[name]: where[:3]
        for name, where in _third_party_imports().items()
        if name in IMPORT_KEYS and IMPORT_KEYS[name] not in declared
    }
    assert not missing, f"package.xml lacks <exec_depend> for (key: importing modules) {missing}"


def test_package_xml_declares_nothing_the_package_does_not_use() -> None:
    used = {IMPORT_KEYS[name] for name in _third_party_imports() if name in IMPORT_KEYS} | set(NOT_IMPORTED)
    stale = sorted(set(_manifest("exec_depend")) - used)
    assert not stale, f"package.xml declares keys nothing imports (add to NOT_IMPORTED with why): {stale}"
    unused = sorted(set(IMPORT_KEYS) - set(_third_party_imports()))
    assert not unused, f"IMPORT_KEYS maps names nothing imports: {unused}"


def test_the_keys_the_manifest_declares_are_unique() -> None:
    for tag in ("exec_depend", "test_depend"):
        keys = _manifest(tag)
        assert len(keys) == len(set(keys)), f"a <{tag}> is declared twice: {sorted(keys)}"


def test_the_local_rosdep_source_defines_its_keys_for_debian_and_ubuntu() -> None:
    rules = yaml.safe_load(LOCAL_SOURCE.read_text())
    declared = set(_manifest("exec_depend")) | set(_manifest("test_depend"))
    assert set(rules) <= declared, f"{LOCAL_SOURCE.name} defines keys package.xml does not use"
    for key, platforms in rules.items():
        assert {"debian", "ubuntu"} <= set(platforms), f"{key}: no rule for debian and ubuntu"
        if key.endswith("-pip"):
            assert all("pip" in rule for rule in platforms.values()), f"{key}: a -pip key installs with pip"
