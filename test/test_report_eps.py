"""The report's eps reconstruction against an independent computation, on a synthetic bag.

Every graph figure comes from ``report``: the effector rebuilt from the recorded
``joint_states`` by the arm's direct kinematics, moved to the world by the recorded
``truth/vehicle_pose``, and compared with ``fps/target``. Here a bag is written with
known streams for the Alpha 5 arm of ``config/alpha5_graph.yaml``, and eps is computed
again by a forward chain of this file's own, read from the URDF with ``xml.etree`` and
composed with numpy (the report uses pinocchio through ``SerialArm``). The arm is the
params file's (``arm_of_params_file``): the run's own, not the offline scenario's copy.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.serialization import serialize_message
from ros_helpers import REPO_ROOT
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import Header

from uvm_correction.core.runners.scenario import load_scenario
from uvm_correction.core.runners.simulator import load_arm
from uvm_correction.reporting.report import ReportError, arm_of_params_file, load_run
from uvm_correction.ros.conversions import joint_state_to_msg, pose_to_msg

PARAMS = REPO_ROOT / "config" / "alpha5_graph.yaml"
JOINTS = ("axis_e", "axis_d", "axis_c", "axis_b")
T0_NS = 1_700_000_000_000_000_000
PERIOD_NS = 10_000_000  # 100 Hz, as the plant publishes
SAMPLES = 301
START = 20
"""Index of the sample announced on fps/program_start (t = 0)."""
TOLERANCE = 1e-9  # [m]


# -- an independent forward chain: URDF joints composed as 4x4 matrices ---------------------------


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF / REP 103 fixed-axis roll-pitch-yaw: Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula."""
    k = axis / np.linalg.norm(axis)
    skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * skew + (1 - math.cos(angle)) * skew @ skew


def homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rotation, translation
    return out


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation of a unit quaternion (xyzw)."""
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _link(joint: ET.Element, end: str) -> str:
    """The link a URDF joint's ``<parent>`` or ``<child>`` names."""
    element = joint.find(end)
    link = None if element is None else element.get("link")
    assert link is not None, f"joint {joint.get('name')} has no <{end} link=...>"
    return link


class UrdfChain:
    """The joints from ``base`` to ``tip`` of a URDF, each ``origin * motion(q)``."""

    def __init__(self, urdf: Path, base: str, tip: str) -> None:
        by_child = {_link(j, "child"): j for j in ET.parse(urdf).getroot().iter("joint")}
        chain = []
        link = tip
        while link != base:
            joint = by_child[link]
            chain.append(joint)
            link = _link(joint, "parent")
        self.joints = list(reversed(chain))

    def tip_in_base(self, q: dict[str, float]) -> np.ndarray:
        transform = np.eye(4)
        for joint in self.joints:
            origin = joint.find("origin")
            xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
            rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
            transform = transform @ homogeneous(rpy_matrix(*rpy), np.array(xyz))
            kind = joint.get("type")
            if kind == "fixed":
                continue
            axis_element = joint.find("axis")
            axis_xyz = "1 0 0" if axis_element is None else axis_element.get("xyz", "1 0 0")  # URDF's default
            axis = np.array([float(v) for v in axis_xyz.split()])
            value = q[str(joint.get("name"))]
            if kind in ("revolute", "continuous"):
                transform = transform @ homogeneous(axis_angle(axis, value), np.zeros(3))
            else:  # prismatic
                transform = transform @ homogeneous(np.eye(3), axis / np.linalg.norm(axis) * value)
        return transform[:3, 3]


def ipk_section(params: Path) -> dict[str, object]:
    section: dict[str, object] = yaml.safe_load(params.read_text())["ipk"]["ros__parameters"]
    return section


# -- the synthetic run ----------------------------------------------------------------------------


def joint_values(t: np.ndarray) -> np.ndarray:
    """(N, 4) [rad] inside the Alpha 5's limits, every joint moving."""
    return np.stack(
        [
            math.pi + 0.3 * np.sin(1.1 * t),
            1.2 + 0.4 * np.sin(0.7 * t + 0.3),
            -1.5 + 0.5 * np.cos(0.9 * t),
            0.8 * np.sin(1.7 * t),
        ],
        axis=1,
    )


def vehicle_pose(t: np.ndarray, constant_attitude: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """((N, 3) [m], (N, 4) xyzw): a drifting vehicle turning about a skew axis (or held at 0.02 rad)."""
    position = np.stack([0.05 * np.sin(2 * t), -0.04 * np.sin(1.5 * t) + 0.01 * t, 0.03 * np.cos(2 * t)], 1)
    angle = 0.02 + (0.0 if constant_attitude else 0.08) * np.sin(2.5 * t)
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    quaternion = np.concatenate([np.sin(angle / 2)[:, None] * axis, np.cos(angle / 2)[:, None]], 1)
    return position, quaternion


def target(t: np.ndarray) -> np.ndarray:
    """(N, 3) [m] the program P(t): a point near the effector, held before t = 0, moving after."""
    moving = np.clip(t, 0.0, None)
    return np.stack([0.02 * np.sin(3 * moving) + 0.01, 0.43 + 0.005 * moving, -0.35 + 0.0 * moving], 1)


def write_bag(
    path: Path,
    names: list[str],
    positions: np.ndarray,
    *,
    truth_every: int = 1,
    constant_attitude: bool = False,
) -> np.ndarray:
    """The bag of a run; returns the sample times [s] relative to t = 0 (fps/program_start)."""
    stamps = T0_NS + np.arange(SAMPLES, dtype=np.int64) * PERIOD_NS
    t = (stamps - stamps[START]) * 1e-9
    vehicle, quaternion = vehicle_pose(t, constant_attitude)
    desired = target(t)
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        joints = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        truth = writer.add_connection("/truth/vehicle_pose", "geometry_msgs/msg/PoseStamped", typestore=store)
        program = writer.add_connection("/fps/target", "geometry_msgs/msg/PoseStamped", typestore=store)
        start = writer.add_connection("/fps/program_start", "std_msgs/msg/Header", typestore=store)
        header = Header(frame_id="world")
        header.stamp.sec, header.stamp.nanosec = divmod(int(stamps[START]), 1_000_000_000)
        writer.write(start, int(stamps[0]), serialize_message(header))
        for i, stamp in enumerate(int(s) for s in stamps):
            zeros = np.zeros(len(names))  # the plant publishes all three arrays
            state = joint_state_to_msg(stamp, names, positions[i], zeros, zeros)
            writer.write(joints, stamp, serialize_message(state))
            if i % truth_every == 0 or i == SAMPLES - 1:
                pose = pose_to_msg(stamp, "world", vehicle[i], quaternion[i])
                writer.write(truth, stamp, serialize_message(pose))
            writer.write(
                program, stamp, serialize_message(pose_to_msg(stamp, "world", desired[i], [0, 0, 0, 1]))
            )
    return t


def independent_eps(
    params: Path, t: np.ndarray, q: np.ndarray, *, constant_attitude: bool = False
) -> np.ndarray:
    """eps = |Pc + R (mount + R_mount tip(q)) - P(t)| [m] with this file's own chain."""
    section = ipk_section(params)
    urdf = REPO_ROOT / "config" / str(section["urdf"])
    chain = UrdfChain(urdf, str(section["base_link"]), str(section["tip_link"]))
    mount = np.array(section["mount_position"], dtype=float)
    mount_rotation = rpy_matrix(*np.array(section["mount_rpy"], dtype=float))
    vehicle, quaternion = vehicle_pose(t, constant_attitude)
    eps = np.empty(len(t))
    for i in range(len(t)):
        body = mount + mount_rotation @ chain.tip_in_base(dict(zip(JOINTS, q[i], strict=True)))
        world = vehicle[i] + quaternion_matrix(*quaternion[i]) @ body
        eps[i] = np.linalg.norm(world - target(t[i : i + 1])[0])
    return eps


# -- the tests ------------------------------------------------------------------------------------


def check_against_independent(bag: Path, params: Path, t: np.ndarray, q: np.ndarray, **kwargs: bool) -> None:
    run = load_run(bag, "synthetic", scenario_path="alpha5_scenario.yaml", run_arm=arm_of_params_file(params))
    on_program = t >= 0.0
    expected = independent_eps(params, t[on_program], q[on_program], **kwargs)
    np.testing.assert_allclose(run.times, t[on_program], atol=1e-12)
    assert len(run.point_error) == len(expected)
    worst = float(np.max(np.abs(run.point_error - expected)))
    assert worst <= TOLERANCE, f"report's eps differs from the independent chain by {worst:.3g} m"
    # Not a trivial agreement: eps is centimetres and varies along the run.
    assert float(np.max(expected)) > 0.01 and float(np.ptp(expected)) > 0.005
    row = run.row(None)
    assert row.point.maximum == pytest.approx(float(np.max(expected)), abs=TOLERANCE)
    assert row.point.rms == pytest.approx(float(np.sqrt(np.mean(expected**2))), abs=TOLERANCE)


def test_report_eps_matches_an_independent_forward_chain(tmp_path: Path) -> None:
    t_all = (np.arange(SAMPLES) - START) * PERIOD_NS * 1e-9
    q = joint_values(t_all)
    bag = tmp_path / "run"
    t = write_bag(bag, list(JOINTS), q)
    check_against_independent(bag, PARAMS, t, q)


def test_truth_between_samples_is_interpolated(tmp_path: Path) -> None:
    """Truth at a third of the joint_states' rate and a fixed attitude: the rebuilt effector agrees
    wherever the truth is sampled, and between samples stays within linear interpolation's error."""
    t_all = (np.arange(SAMPLES) - START) * PERIOD_NS * 1e-9
    q = joint_values(t_all)
    bag = tmp_path / "run"
    t = write_bag(bag, list(JOINTS), q, truth_every=3, constant_attitude=True)
    run = load_run(bag, "synthetic", scenario_path="alpha5_scenario.yaml", run_arm=arm_of_params_file(PARAMS))
    on_program = t >= 0.0
    expected = independent_eps(PARAMS, t[on_program], q[on_program], constant_attitude=True)
    sampled = (np.flatnonzero(on_program) % 3) == 0
    assert float(np.max(np.abs(run.point_error[sampled] - expected[sampled]))) <= TOLERANCE
    # Between truth samples the vehicle's position is interpolated linearly over 30 ms; with its
    # acceleration up to 0.25 m/s^2 that errs by up to a dt^2 / 8 = 28 um. Measured 18.8 um.
    assert float(np.max(np.abs(run.point_error - expected))) <= 30e-6


def test_joints_are_taken_by_name_with_the_params_files_prefix(tmp_path: Path) -> None:
    """joint_states as a controller publishes them: prefixed, another order, extra joints (the jaws
    and an unprefixed decoy with wrong values); the report picks the arm's joints by name. The
    params file also mounts the arm elsewhere than the scenario does: the run's mount is used."""
    data = yaml.safe_load(PARAMS.read_text())
    data["ipk"]["ros__parameters"]["joint_prefix"] = "alpha/"
    data["ipk"]["ros__parameters"]["mount_position"] = [0.03, 0.2, -0.27]
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(data))
    t_all = (np.arange(SAMPLES) - START) * PERIOD_NS * 1e-9
    q = joint_values(t_all)
    names = ["alpha/axis_a", "alpha/axis_c", "axis_e", "alpha/axis_b", "alpha/axis_e", "alpha/axis_d"]
    columns = {"alpha/axis_c": 2, "alpha/axis_b": 3, "alpha/axis_e": 0, "alpha/axis_d": 1}
    recorded = np.zeros((SAMPLES, len(names)))
    for k, name in enumerate(names):
        recorded[:, k] = q[:, columns[name]] if name in columns else 0.01 + 2.0 * (name == "axis_e")
    bag = tmp_path / "run"
    t = write_bag(bag, names, recorded)
    check_against_independent(bag, params, t, q)


def test_a_missing_joint_is_a_report_error_naming_it(tmp_path: Path) -> None:
    t_all = (np.arange(SAMPLES) - START) * PERIOD_NS * 1e-9
    q = joint_values(t_all)
    bag = tmp_path / "run"
    write_bag(bag, ["axis_e", "axis_d", "axis_b"], q[:, [0, 1, 3]])
    with pytest.raises(ReportError, match=r"joint_states lack the arm's joints \['axis_c'\]"):
        load_run(bag, "synthetic", scenario_path="alpha5_scenario.yaml", run_arm=arm_of_params_file(PARAMS))


@pytest.mark.parametrize("arm", ["alpha5", "eca5e", "bravo7", "paper"])
def test_each_graph_file_runs_the_arm_of_its_scenario(arm: str, tmp_path: Path) -> None:
    """ipk's and arm_plant's arm in ``<arm>_graph.yaml`` is the one of ``<arm>_scenario.yaml`` (the
    offline figures and the graph's are of one arm): same joints, same tip point at random joints."""
    params = REPO_ROOT / "config" / f"{arm}_graph.yaml"
    plant_as_ipk = tmp_path / "plant.yaml"
    plant_section = yaml.safe_load(params.read_text())["arm_plant"]["ros__parameters"]
    plant_as_ipk.write_text(yaml.safe_dump({"ipk": {"ros__parameters": plant_section}}))
    scenario_arm = load_arm(load_scenario(f"{arm}_scenario.yaml"))
    rng = np.random.default_rng(3)
    lower, upper = scenario_arm.limits.lower, scenario_arm.limits.upper
    finite = np.isfinite(lower) & np.isfinite(upper)
    q = rng.uniform(np.where(finite, lower, -math.pi), np.where(finite, upper, math.pi), (20, len(lower)))
    for source in (params, plant_as_ipk):
        run_arm = arm_of_params_file(source).arm
        assert run_arm.joint_names == scenario_arm.joint_names, source
        np.testing.assert_allclose(run_arm.forward_many(q), scenario_arm.forward_many(q), atol=1e-12)
