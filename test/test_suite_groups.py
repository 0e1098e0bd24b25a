"""scripts/test.sh runs two xdist workers: the modules that start DDS or processes must all be in
conftest's serial group (timed figures), and the plain-core ones outside it (else no gain)."""

from __future__ import annotations

from pathlib import Path

from conftest import _STARTS_DDS_OR_PROCESSES

TEST_DIR = Path(__file__).resolve().parent


def _grouped(name: str) -> bool:
    return bool(_STARTS_DDS_OR_PROCESSES.search((TEST_DIR / name).read_text()))


def test_graph_node_and_cluster_modules_run_serially_and_core_ones_do_not() -> None:
    for name in (
        "test_integration.py",
        "test_graph_sensors.py",
        "test_node_cmt.py",
        "test_envelope.py",
        "test_startup.py",
        "test_recorder.py",
        "test_stop_nodes.py",
    ):
        assert _grouped(name), f"{name} starts DDS, processes or a cluster but is not in the serial group"
    for name in ("test_rotation.py", "test_expression.py", "test_serial_arm.py"):
        assert not _grouped(name), f"{name} is plain core but would run in the serial group"
