"""The package builds with colcon into the layout ``ros2 run`` uses, and its executables start from there."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import installed_env, run_corrected, wait_until_spinning

ROOT = Path(__file__).resolve().parents[1]
NODES = ("nav_gyro_sim", "fps", "cmt", "ipk", "arm_plant", "recorder", "viz")
TOOLS = ("replay", "report", "offline_sim", "envelope", "bag_viz")
PARAMS = ROOT / "config" / "paper_graph.yaml"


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
        "import uvm_correction; from uvm_correction.tools.graph_run import find_executable; "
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
    wait_until_spinning(name, process)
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


EXPECTED_TYPES = {
    "/nav/pose": "geometry_msgs/msg/PoseStamped",
    "/gyro/imu": "sensor_msgs/msg/Imu",
    "/truth/vehicle_pose": "geometry_msgs/msg/PoseStamped",
    "/truth/imu": "sensor_msgs/msg/Imu",
    "/fps/target": "geometry_msgs/msg/PoseStamped",
    "/cmt/target": "geometry_msgs/msg/PoseStamped",
    "/ipk/joint_command": "sensor_msgs/msg/JointState",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/arm/effector_pose": "geometry_msgs/msg/PoseStamped",
    "/arm/deviation": "geometry_msgs/msg/Vector3Stamped",
    "/status": "diagnostic_msgs/msg/DiagnosticArray",
}


def test_whole_graph_as_processes_records_a_readable_bag(install_prefix: Path, tmp_path: Path) -> None:
    """Every node its own installed process; SIGINT; exit 0; the bag read by two independent readers."""
    bag = tmp_path / "run"
    result = run_corrected(install_prefix, tmp_path, PARAMS, 3.0, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert (bag / "metadata.yaml").is_file()

    from uvm_correction.bags.bag_io import bag_summary

    summary = bag_summary(bag)
    for topic, msgtype in EXPECTED_TYPES.items():
        assert topic in summary, f"{topic} not recorded: {summary}"
        assert summary[topic][0] == msgtype
        assert summary[topic][1] > 0

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts: dict[str, int] = {}
    (mcap_file,) = bag.glob("*.mcap")
    with mcap_file.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, _, decoded in reader.iter_decoded_messages():
            assert schema is not None and schema.name == EXPECTED_TYPES.get(channel.topic, schema.name)
            assert decoded is not None
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert counts == {topic: count for topic, (_, count) in summary.items()}

    report = subprocess.run(
        [str(install_prefix / "lib" / "uvm_correction" / "report"), "--corrected", str(bag), "--no-plots"],
        env=installed_env(install_prefix),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert report.returncode == 0, report.stderr
    assert "| graph, corrected |" in report.stdout


def test_replayed_inputs_drive_live_correction_ik_and_plant(install_prefix: Path, tmp_path: Path) -> None:
    """The shipped run's sensor, program and truth streams, replayed on sim time, drive live nodes."""
    bag = tmp_path / "replayed"
    script = (
        "from pathlib import Path; from uvm_correction.tools.graph_run import replay_once; "
        f"print(replay_once(source_bag=Path({str(ROOT / 'bags' / 'paper_corrected')!r}), "
        f"params_file=Path({str(PARAMS)!r}), bag_path=Path({str(bag)!r}), "
        f"log_dir=Path({str(tmp_path / 'logs')!r})))"
    )
    result = subprocess.run(
        [sys.executable, "-c", script],
        env=installed_env(install_prefix),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stdout + result.stderr

    from uvm_correction.bags.bag_io import bag_summary
    from uvm_correction.reporting.report import arm_of_params_file, load_run

    summary = bag_summary(bag)
    for topic in ("/cmt/target", "/ipk/joint_command", "/joint_states"):
        # Every replayed program point is corrected, solved and tracked, but for a few at the start.
        assert summary[topic][1] >= 0.9 * summary["/fps/target"][1], (topic, summary)
    replayed = load_run(bag, "replayed", scenario_path=None, run_arm=arm_of_params_file(PARAMS)).row(10.0)
    print(f"replayed: eps_max {replayed.point.maximum * 1e3:.4f} mm, rms {replayed.point.rms * 1e3:.4f} mm")
    # Without correction this run is 115 mm at worst, 74 mm RMS: the live nodes really corrected it.
    # Measured (load average 3-5 on 2 cores): 0.026 mm RMS, 0.24 mm at worst (0.03 / 0.10 mm calm);
    # a feedforward 15 % off gives 0.28 mm RMS (0.85 T1) and 0.13 mm RMS (1.15 T1).
    assert replayed.point.rms <= 0.08e-3
    assert replayed.point.maximum <= 0.75e-3


def test_installed_node_honours_a_namespace_and_a_remap(install_prefix: Path, tmp_path: Path) -> None:
    """``-r __ns:=/uvm -r nav/pose:=/ins/pose``: the node's relative names follow, the remapped one moves."""
    import rclpy
    from ros_helpers import ros_context

    command = [
        str(install_prefix / "lib" / "uvm_correction" / "cmt"),
        "--ros-args",
        "--params-file",
        str(PARAMS),
        "-r",
        "__ns:=/uvm",
        "-r",
        "nav/pose:=/ins/pose",
    ]
    process = subprocess.Popen(command, env=installed_env(install_prefix), cwd=tmp_path)
    try:
        with ros_context() as ctx:
            probe = rclpy.create_node("namespace_probe", context=ctx)
            wanted = {"/uvm/cmt/target", "/uvm/fps/target", "/uvm/gyro/imu", "/ins/pose", "/uvm/status"}
            deadline = time.monotonic() + 15.0
            names: set[str] = set()
            while time.monotonic() < deadline and not wanted <= names:
                names = {name for name, _ in probe.get_topic_names_and_types()}
                time.sleep(0.1)  # poll interval of a condition wait on the graph, not a fixed delay
            probe.destroy_node()
        assert wanted <= names, f"topics missing after 15 s: {sorted(wanted - names)}; seen {sorted(names)}"
        assert "/uvm/nav/pose" not in names and "/cmt/target" not in names
    finally:
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=20) == 0
