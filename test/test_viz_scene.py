"""The URDF tree drawn by viz and bag_viz places every arm's tool exactly where the arm model does."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uvm_correction.core.arm.kinematic_tree import (
    KinematicTree,
    KinematicTreeError,
    matrix_from_quaternion_xyzw,
    quaternion_from_matrix,
)
from uvm_correction.core.arm.serial_arm import SerialArm
from uvm_correction.core.runners.scene import SceneSettings, VizScene, arm_tree
from uvm_correction.params_file import load_params_file, node_values
from uvm_correction.ros.arm_params import ARM_PARAMETERS, arm_from_parameters
from uvm_correction.ros.params import validate

CONFIG = Path(__file__).resolve().parents[1] / "config"
ARM_KEYS = {spec.name for spec in ARM_PARAMETERS}


def graph_arm(name: str) -> SerialArm:
    values = node_values(load_params_file(CONFIG / f"{name}_graph.yaml"), "arm_plant")
    return arm_from_parameters(validate(ARM_PARAMETERS, {k: v for k, v in values.items() if k in ARM_KEYS}))


@pytest.mark.parametrize("name", ["paper", "alpha5", "eca5e", "bravo7"])
def test_tree_tool_pose_is_the_arm_models(name: str) -> None:
    arm = graph_arm(name)
    tree, mount = arm_tree(arm)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = arm.limits.clip(rng.uniform(-2.0, 2.0, arm.dof))
        position, rotation = arm.forward_pose(q)
        tool = tree.poses(dict(zip(arm.joint_names, q, strict=True)), mount)[arm.effector_frame]
        assert np.linalg.norm(tool[:3, 3] - position) < 1e-12  # measured 2.5e-16
        assert np.max(np.abs(tool[:3, :3] - rotation)) < 1e-12


def test_quaternion_round_trip_covers_every_branch() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        back = quaternion_from_matrix(matrix_from_quaternion_xyzw(q))
        assert min(np.linalg.norm(back - q), np.linalg.norm(back + q)) < 1e-12


def test_a_urdf_with_a_floating_joint_is_refused_naming_it(tmp_path: Path) -> None:
    urdf = tmp_path / "bad.urdf"
    urdf.write_text(
        '<robot name="r"><link name="a"/><link name="b"/>'
        '<joint name="free" type="floating"><parent link="a"/><child link="b"/></joint></robot>'
    )
    with pytest.raises(KinematicTreeError, match="'free'"):
        KinematicTree.from_urdf(urdf)


def test_scene_trace_keeps_only_its_duration_and_clips_a_long_arrow() -> None:
    arm = graph_arm("paper")
    tree, mount = arm_tree(arm)
    settings = SceneSettings(trace_duration=1.0, deviation_scale=100.0, max_arrow=0.5)
    scene = VizScene(tree, mount, arm.effector_frame, np.zeros((2, 3)), settings)
    for i in range(31):  # 3 s at 10 Hz
        sample = scene.update(i * 100_000_000, {}, np.zeros(3), np.eye(3), np.zeros(3))
    assert len(scene.trace) == 11  # t in [2.0, 3.0] s
    shapes = {s.namespace: s for s in scene.shapes()}
    tail, head = shapes["deviation"].points
    assert np.linalg.norm(head - tail) == pytest.approx(0.5)  # 100 x |effector| would be metres
    assert "clipped" in shapes["label"].text
    assert np.linalg.norm(tail) == 0.0 and sample.target is not None
