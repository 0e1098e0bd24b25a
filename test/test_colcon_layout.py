"""The package builds with colcon into the layout ``ros2 run`` uses, and its executables start from there."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NODES = ("nav_gyro_sim", "fps", "cmt", "ipk", "arm_plant", "recorder")
TOOLS = ("replay", "report", "offline_sim")
PARAMS = ROOT / "config" / "paper_graph.yaml"


def colcon() -> str:
    found = shutil.which("colcon", path=str(Path(sys.executable).parent))
    if found is None:
        pytest.fail("colcon is not installed next to this interpreter (scripts/setup_venv.sh installs it)")
    return found


@pytest.fixture(scope="module")
def install_prefix(tmp_path_factory: pytest.TempPathFactory) -> Path:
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
    env = dict(os.environ)
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(prefix), env.get("AMENT_PREFIX_PATH", "")]).rstrip(
        os.pathsep
    )
    return env


def test_layout_has_every_executable_and_the_share_files(install_prefix: Path) -> None:
    for name in NODES + TOOLS:
        executable = install_prefix / "lib" / "uvm_correction" / name
        assert executable.is_file() and os.access(executable, os.X_OK), executable
    share = install_prefix / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "uvm_correction").is_file()
    for name in ("package.xml", "config/puma3.urdf", "config/paper_scenario.yaml", "config/paper_graph.yaml"):
        assert (share / "uvm_correction" / name).is_file(), name


def test_ros2_run_lookup_finds_the_installed_executable(install_prefix: Path) -> None:
    probe = (
        "import uvm_correction; from uvm_correction.graph_run import find_executable; "
        "print(find_executable('cmt')); print(uvm_correction.__file__)"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe],
        env=installed_env(install_prefix),
        cwd="/",
        check=True,
        capture_output=True,
        text=True,
        timeout=60,
    )
    executable, module = out.stdout.split()
    assert Path(executable) == install_prefix / "lib" / "uvm_correction" / "cmt"
    # The installed copy of the package is the one imported, not the source tree.
    assert Path(module).is_relative_to(install_prefix)


@pytest.mark.parametrize("name", NODES)
def test_installed_node_starts_with_params_file_and_exits_cleanly(
    install_prefix: Path, name: str, tmp_path: Path
) -> None:
    command = [
        str(install_prefix / "lib" / "uvm_correction" / name),
        "--ros-args",
        "--params-file",
        str(PARAMS),
    ]
    if name == "recorder":
        command += ["-p", f"output:={tmp_path / 'bag'}"]
    process = subprocess.Popen(
        command,
        env=installed_env(install_prefix),
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    time.sleep(2.5)
    alive = process.poll() is None
    process.send_signal(signal.SIGINT)
    try:
        output, _ = process.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        process.kill()
        output, _ = process.communicate()
        pytest.fail(f"{name} did not exit within 20 s of SIGINT:\n{output.decode(errors='replace')}")
    assert alive, f"{name} exited at start-up:\n{output.decode(errors='replace')}"
    assert process.returncode == 0, output.decode(errors="replace")
    assert "Traceback" not in output.decode(errors="replace")


def test_installed_report_and_offline_sim_answer_help(install_prefix: Path) -> None:
    for name in ("report", "offline_sim", "replay"):
        result = subprocess.run(
            [str(install_prefix / "lib" / "uvm_correction" / name), "--help"],
            env=installed_env(install_prefix),
            capture_output=True,
            text=True,
            timeout=60,
        )
        if name == "replay":
            # replay is a node: --help is not a ROS argument, so it must not crash with a traceback.
            assert "Traceback" not in result.stderr
        else:
            assert result.returncode == 0, result.stderr
            assert "usage" in result.stdout
