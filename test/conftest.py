"""Test-wide fixtures: DDS confined to this machine, one private domain per session."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest

from uvm_correction.reporting.accuracy_table import AccuracyRow
from uvm_correction.ros.local_dds import default_domain, use_local_dds

if TYPE_CHECKING:  # the core's imports load pinocchio: only in the tests that ask for them
    from uvm_correction.core.arm.serial_arm import SerialArm
    from uvm_correction.core.runners.scenario import Scenario

# Set before any test imports rclpy: Fast DDS reads these at rclpy.init().
TEST_ROS_LOG_DIR = Path(tempfile.gettempdir()) / "uvm_correction_test_ros_log"
use_local_dds(domain=default_domain(), log_dir=str(TEST_ROS_LOG_DIR))
os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = Path(__file__).resolve().parents[1]

SERIAL_GROUP = "dds_and_processes"
"""The xdist group of the tests that start DDS or processes (``scripts/test.sh`` runs ``-n 2 --dist
loadgroup``): they run on one worker, one after the other, since their figures are timed and two
graphs at once would measure each other; the plain-core tests fill the other core meanwhile, as
the busy process beside a run that every timed bound allows for."""
_STARTS_DDS_OR_PROCESSES = re.compile(
    r"\b(rclpy|subprocess|install_prefix|ros_helpers|cmt_harness|graph_run|run_graph|run_corrected"
    r"|start_process|dive_bags|doubles|dask)\b"
)


_RUNS_A_PIPELINE = re.compile(
    r"\b(install_prefix|run_graph|run_corrected|graph_run|composed|pipeline|PIPELINE)\b"
)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Every test of a module that names rclpy, a process, a graph helper or a Dask cluster joins
    :data:`SERIAL_GROUP`; the modules that run a whole pipeline go last, so that
    they mostly run after the other worker has finished the plain-core tests."""
    kinds: dict[Path, int] = {}
    for item in items:
        path = item.path
        if path not in kinds:
            text = path.read_text()
            kinds[path] = (
                2 if _RUNS_A_PIPELINE.search(text) else 1 if _STARTS_DDS_OR_PROCESSES.search(text) else 0
            )
        if kinds[path]:
            item.add_marker(pytest.mark.xdist_group(SERIAL_GROUP))
    items.sort(key=lambda item: kinds[item.path])  # stable: each module's order kept


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    """The default scenario (``config/scenario.yaml``), once per module."""
    from uvm_correction.core.runners.scenario import load_scenario

    return load_scenario()


@pytest.fixture(scope="module")
def arm(scenario: Scenario) -> SerialArm:
    """The default scenario's arm; a module that tests another arm defines its own ``arm``."""
    from uvm_correction.core.runners.simulator import load_arm

    return load_arm(scenario)


def colcon() -> str:
    found = shutil.which("colcon", path=str(Path(sys.executable).parent))
    if found is None:
        pytest.fail("colcon is not installed next to this interpreter (scripts/setup_venv.sh installs it)")
    return found


@pytest.fixture(scope="session")
def install_prefix(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The package built by colcon into the layout ``ros2 run`` uses (one build per test session)."""
    ws = tmp_path_factory.mktemp("colcon")
    subprocess.run(
        [
            colcon(),
            "--log-base",
            str(ws / "log"),
            "build",
            "--base-paths",
            str(ROOT),
            "--build-base",
            str(ws / "build"),
            "--install-base",
            str(ws / "install"),
        ],
        check=True,
        capture_output=True,
        timeout=180,
    )
    return ws / "install" / "uvm_correction"


def installed_env(prefix: Path) -> dict[str, str]:
    """The environment of ``source install/setup.sh`` for this package's prefix."""
    env = dict(os.environ)
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(prefix), env.get("AMENT_PREFIX_PATH", "")]).rstrip(
        os.pathsep
    )
    return env


def run_graph(
    install_prefix: Path,
    cwd: Path,
    *,
    plan_source: str | None = None,
    timeout: float = 240.0,
    **arguments: object,
) -> subprocess.CompletedProcess[str]:
    """``graph_run.run_once(**arguments)`` in a process of its own with the installed package, as a user's
    script would call it; ``plan_source`` is Python source of its ``plan`` (a list of ``LaunchStep``)."""
    call = ", ".join(f"{name}={value!r}" for name, value in arguments.items())
    if plan_source is not None:
        call += f", plan={plan_source}"
    script = (
        "from pathlib import Path, PosixPath; "
        "from uvm_correction.tools.graph_run import LaunchStep, run_once; "
        f"print(run_once({call}))"
    )
    return subprocess.run(
        [sys.executable, "-c", script],
        env=installed_env(install_prefix),
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def run_corrected(
    install_prefix: Path,
    tmp_path: Path,
    params: Path,
    duration: float,
    *,
    plan_source: str | None = None,
    timeout: float = 240.0,
    **arguments: object,
) -> subprocess.CompletedProcess[str]:
    """The corrected graph with the params file ``params`` for ``duration`` s (:func:`run_graph`), its bag
    recorded to ``tmp_path / "run"`` and the nodes' logs written to ``tmp_path / "logs"``."""
    return run_graph(
        install_prefix,
        tmp_path,
        plan_source=plan_source,
        timeout=timeout,
        corrected=True,
        params_file=params,
        bag_path=tmp_path / "run",
        duration=duration,
        log_dir=tmp_path / "logs",
        **arguments,
    )


def eps_row(
    tmp_path: Path, label: str, params: Path, duration: float, scenario: Path | None = None
) -> AccuracyRow:
    """The accuracy row (``report.load_run``) of the bag :func:`run_corrected` recorded, printed."""
    return eps_of_run(tmp_path, label, params, duration, scenario)[0]


def eps_of_run(
    tmp_path: Path, label: str, params: Path, duration: float, scenario: Path | None = None
) -> tuple[AccuracyRow, np.ndarray]:
    """:func:`eps_row` and the point error's samples [m] over [0, ``duration``], printed with their
    99th percentile and median."""
    from uvm_correction.reporting.report import arm_of_params_file, load_run

    scenario_path = None if scenario is None else str(scenario)
    run = load_run(tmp_path / "run", label, scenario_path=scenario_path, run_arm=arm_of_params_file(params))
    row = run.row(duration)
    errors = run.point_error[(run.times >= 0.0) & (run.times <= duration)]
    print(
        f"{label}: eps_max {row.point.maximum * 1e3:.3f} mm, eps_rms {row.point.rms * 1e3:.3f} mm, "
        f"p99 {np.percentile(errors, 99) * 1e3:.3f} mm, median {np.median(errors) * 1e3:.3f} mm"
    )
    return row, errors


def wait_until_spinning(node_name: str, process: subprocess.Popen[bytes], timeout: float = 60.0) -> None:
    """Until the node's status says ``spinning: yes`` (its executor runs); fails naming what is missing."""
    from uvm_correction.ros.readiness import GraphWatch

    def alive() -> None:
        if process.poll() is not None:
            pytest.fail(f"{node_name} exited with code {process.returncode} before it was spinning")

    watch = GraphWatch()
    try:
        watch.wait(
            lambda: not watch.not_spinning([node_name]),
            timeout,
            lambda: f"{node_name}: no status saying spinning: yes",
            alive,
        )
    finally:
        watch.close()
