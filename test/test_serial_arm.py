"""Any arm from its URDF: loading, refusals, limits, continuity, round trips of the numeric IK."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from uvm_correction.core.arm.closed_form import ArmModel, arm_from_description, default_urdf_path
from uvm_correction.core.arm.description import ArmDescription, ArmDescriptionError
from uvm_correction.core.arm.serial_arm import REACHED_TOLERANCE, SerialArm, extrapolated_guess
from uvm_correction.paths import config_dir

ARMS = config_dir() / "arms"
ALPHA = ArmDescription(urdf=ARMS / "reach_alpha5.urdf", tip_link="alpha_tool", base_link="alpha_base_link")
ECA = ArmDescription(urdf=ARMS / "eca_arm5e.urdf", tip_link="eca_tool", velocity_limits=(1.5,))
BRAVO = ArmDescription(urdf=ARMS / "reach_bravo7.urdf", tip_link="bravo_tool", target_mode="pose")


def with_changes(description: ArmDescription, **changes: object) -> ArmDescription:
    values = {name: getattr(description, name) for name in description.__dataclass_fields__}
    values.update(changes)
    return ArmDescription(**values)


@pytest.fixture(scope="module")
def alpha() -> SerialArm:
    return SerialArm.from_description(ALPHA)


@pytest.fixture(scope="module")
def eca() -> SerialArm:
    return SerialArm.from_description(ECA)


@pytest.fixture(scope="module")
def bravo() -> SerialArm:
    return SerialArm.from_description(BRAVO)


def in_limits(arm: SerialArm, q: np.ndarray) -> bool:
    return bool(np.all(q >= arm.limits.lower) and np.all(q <= arm.limits.upper))


# ---------------------------------------------------------------------------------------------- loading


def test_controlled_joints_exclude_jaws_mimics_and_dummies(alpha: SerialArm, eca: SerialArm) -> None:
    assert alpha.joint_names == ("axis_e", "axis_d", "axis_c", "axis_b")
    assert eca.joint_names == ("azimuth", "shoulder", "elbow", "wrist_pitch", "wrist_roll")
    for arm in (alpha, eca):
        assert arm.model.nq == arm.model.nv == arm.dof


def test_continuous_joints_are_unbounded_and_one_sided_ranges_kept(alpha: SerialArm) -> None:
    assert alpha.limits.lower.tolist()[:3] == [0.03, 0.0, -3.2]
    assert alpha.limits.upper.tolist()[:3] == [6.0, 3.4, 0.0]
    assert alpha.limits.lower[3] == -math.inf and alpha.limits.upper[3] == math.inf


def test_vendor_file_without_inertials_runs_kinematics_only_with_a_warning(
    eca: SerialArm, bravo: SerialArm
) -> None:
    assert not eca.has_inertials
    assert "kinematics only" in eca.warnings[0] and "azimuth" in eca.warnings[0]
    assert bravo.has_inertials and bravo.warnings == ()


def test_missing_velocity_limit_is_a_start_up_error_naming_the_joints() -> None:
    with pytest.raises(ArmDescriptionError, match=r"\['azimuth', 'shoulder'.*velocity_limits"):
        SerialArm.from_description(with_changes(ECA, velocity_limits=()))


def test_velocity_override_of_the_wrong_length_names_the_key() -> None:
    with pytest.raises(ArmDescriptionError, match=r"velocity_limits: expected 1 or 5 values"):
        SerialArm.from_description(with_changes(ECA, velocity_limits=(1.0, 2.0)))


def two_roots(tmp_path: Path) -> Path:
    text = (ARMS / "reach_alpha5.urdf").read_text(encoding="utf-8")
    path = tmp_path / "two_roots.urdf"
    path.write_text(text.replace("</robot>", '  <link name="loose_gripper"/>\n</robot>'), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"tip_link": "no_such_link"}, r"tip_link: no link named 'no_such_link'"),
        ({"base_link": "nowhere"}, r"base_link: no link named 'nowhere'"),
        (
            {"joints": ("axis_e", "axis_d", "axis_a")},
            r"joints: 'axis_a' is not between base_link and tip_link",
        ),
        ({"joints": ("axis_e", "nope", "axis_c")}, r"joints: no joint named 'nope'"),
        ({"joints": ("axis_d", "axis_e", "axis_c")}, r"base to tip: \['axis_e', 'axis_d', 'axis_c'\]"),
        ({"base_link": "alpha_link_c"}, r"needs 3 or more joints, the arm has 1"),
        ({"tip_link": "alpha_link_d", "base_link": "alpha_link_c"}, r"tip_link 'alpha_link_d' is not below"),
        ({"target_mode": "pose"}, r"target_mode 'pose' needs 6 or more joints"),
    ],
)
def test_refused_descriptions_name_the_input(changes: dict[str, object], message: str) -> None:
    with pytest.raises(ArmDescriptionError, match=message):
        SerialArm.from_description(with_changes(ALPHA, **changes))


def test_a_file_with_two_roots_is_refused_naming_them(tmp_path: Path) -> None:
    with pytest.raises(
        ArmDescriptionError, match=r"one root link, found 2: \['alpha_base_link', 'loose_gripper'\]"
    ):
        SerialArm.from_description(with_changes(ALPHA, urdf=two_roots(tmp_path)))


def test_mimic_and_zero_range_joints_cannot_be_controlled() -> None:
    with pytest.raises(ArmDescriptionError, match=r"'bravo_axis_a_finger' is not between"):
        SerialArm.from_description(with_changes(BRAVO, joints=("bravo_axis_a_finger",)))
    with pytest.raises(ArmDescriptionError, match=r"'cable_twist' has a zero range \[0, 0\]"):
        SerialArm.from_description(with_changes(ECA, joints=("azimuth", "shoulder", "elbow", "cable_twist")))


def test_the_paper_arm_keeps_its_closed_form_and_its_figures() -> None:
    mount = (0.1, -0.2, 0.6)
    arm = arm_from_description(ArmDescription(urdf=default_urdf_path(), mount_position=mount))
    reference = ArmModel.from_urdf(default_urdf_path(), mount)
    assert isinstance(arm, ArmModel)
    q = np.array([0.3, 0.4, -0.5])
    target = reference.forward(q) + 0.01
    assert np.array_equal(arm.inverse(target, q), reference.inverse(target, q))
    rolled = arm_from_description(
        ArmDescription(urdf=default_urdf_path(), mount_position=mount, mount_rpy=(math.pi, 0.0, 0.0))
    )
    assert not isinstance(rolled, ArmModel)  # a rolled mount goes to the numeric IK


# ---------------------------------------------------------------------------------------------- frames


def test_mount_rolled_by_pi_turns_the_arm_upside_down(eca: SerialArm) -> None:
    mount = (0.2, 0.4, -0.3)
    upright = SerialArm.from_description(with_changes(ECA, mount_position=mount))
    hanging = SerialArm.from_description(with_changes(ECA, mount_position=mount, mount_rpy=(math.pi, 0, 0)))
    rng = np.random.default_rng(3)
    for q in rng.uniform(-1.0, 1.0, size=(20, 5)):
        up = upright.forward(q) - mount
        down = hanging.forward(q) - mount
        np.testing.assert_allclose(down, up * [1.0, -1.0, -1.0], atol=1e-12)
    target = hanging.forward(np.array([0.2, 0.5, 1.0, -0.4, 0.0]))
    solution = hanging.solve(target + [0.0, 0.01, 0.0], np.array([0.2, 0.5, 1.0, -0.4, 0.0]))
    assert solution.reached and in_limits(hanging, solution.q)


def test_base_link_below_the_root_puts_base_link_at_the_mount() -> None:
    arm = SerialArm.from_description(
        with_changes(ALPHA, base_link="alpha_link_e", joints=(), mount_position=(1, 2, 3))
    )
    assert arm.joint_names == ("axis_d", "axis_c", "axis_b")
    pin.framesForwardKinematics(arm.model, arm.data, np.zeros(3))
    base = arm.root_in_body * arm.data.oMf[arm.model.getFrameId("alpha_link_e")]
    np.testing.assert_allclose(base.translation, [1, 2, 3], atol=1e-12)
    np.testing.assert_allclose(base.rotation, np.eye(3), atol=1e-12)


# ---------------------------------------------------------------------------------------------- IK


ROUND_TRIPS = 3000
"""Per arm: random configurations within the limits, solved from a start 0.05 rad away."""


@pytest.mark.parametrize(("name", "allowed_misses"), [("alpha", 120), ("eca", 12), ("bravo", 36)])
def test_round_trips_reach_the_point_within_the_limits(
    name: str, allowed_misses: int, request: pytest.FixtureRequest
) -> None:
    arm: SerialArm = request.getfixturevalue(name)
    rng = np.random.default_rng(11)
    low = np.where(np.isfinite(arm.limits.lower), arm.limits.lower, -math.pi)
    high = np.where(np.isfinite(arm.limits.upper), arm.limits.upper, math.pi)
    truth = rng.uniform(low, high, size=(ROUND_TRIPS, arm.dof))
    starts = truth + rng.normal(0.0, 0.05, size=truth.shape)
    positions, rotations = arm.forward_pose_many(truth)
    misses, worst = 0, 0.0
    for i in range(ROUND_TRIPS):
        rotation = rotations[i] if arm.target_mode == "pose" else None
        result = arm.solve(positions[i], starts[i], rotation)
        assert in_limits(arm, result.q)
        if not result.reached:
            misses += 1
            continue
        reached, tool = arm.forward_pose(result.q)
        worst = max(worst, float(np.linalg.norm(reached - positions[i])))
        if rotation is not None:
            worst = max(worst, float(np.linalg.norm(pin.log3(rotation.T @ tool))))
    # Measured (seed 11): 46 / 4 / 12 misses in 3000, near a folded elbow or a wrist singularity,
    # where the damping slows the 30 warm iterations (the nearest reachable is then returned);
    # the reached ones within REACHED_TOLERANCE (worst 9e-7 m).
    assert misses <= allowed_misses
    assert worst <= REACHED_TOLERANCE


def test_unreachable_targets_give_the_nearest_within_the_limits(alpha: SerialArm) -> None:
    q = np.array([3.0, 1.0, -2.0, 0.0])
    for far in ([0.0, 0.0, 5.0], [3.0, -2.0, 0.0], [0.0, 0.0, -4.0]):
        result = alpha.solve(np.array(far), q)
        assert in_limits(alpha, result.q)
        assert not result.reached
        reach = np.linalg.norm(np.array(far) - alpha.forward(result.q))
        assert result.miss_distance == pytest.approx(reach, rel=1e-9)
        # at least the distance beyond the reach (0.45 m from the base); measured 4.68, 3.56, 3.84 m
        assert result.miss_distance > np.linalg.norm(far) - 0.46


def test_one_sided_range_is_not_wrapped(alpha: SerialArm) -> None:
    """axis_e lives in [0.03, 6.0]: a heading of 5.9 rad stays 5.9, not -0.38."""
    q = np.array([5.9, 1.0, -2.0, 0.0])
    target = alpha.forward(q)
    result = alpha.solve(target, np.array([5.8, 1.0, -2.0, 0.0]))
    assert result.reached and result.q[0] == pytest.approx(5.9, abs=1e-6)
    # A heading in the gap (0.1 rad beyond the 6.0 stop): the nearest reachable, on the stop.
    gap = alpha.forward(np.array([6.1, 1.0, -2.0, 0.0]))
    result = alpha.solve(gap, q)
    assert result.q[0] == 6.0 and not result.reached and 0.0 < result.miss_distance < 0.03  # 0.018 m


def test_continuous_joint_crosses_pi_without_a_jump(bravo: SerialArm) -> None:
    q = np.array([0.1, 0.8, 0.3, 0.2, -0.5, 2.9])
    position, rotation = bravo.forward_pose(q)
    previous = q
    for angle in np.linspace(0.0, 0.6, 61):
        about_tool = rotation @ pin.exp3(np.array([angle, 0.0, 0.0]))  # roll about the tool's x axis
        result = bravo.solve(position, previous, about_tool)
        assert result.reached
        assert np.max(np.abs(result.q - previous)) < 0.02  # 0.01 rad per step asked
        previous = result.q
    assert previous[5] == pytest.approx(3.5, abs=1e-6)  # past pi, not wrapped to -2.78


def test_spare_joint_stays_near_the_previous_solution(eca: SerialArm) -> None:
    q = np.array([0.1, 0.6, 1.2, -0.5, 0.3])
    target = eca.forward(q) + [0.0, 0.002, 0.0]
    result = eca.solve(target, q)
    assert result.reached
    # 2 mm asked: the joints move by milliradians, the wrist roll (no effect on the point) not at all
    assert np.max(np.abs(result.q - q)) < 0.02 and result.q[4] == q[4]


def test_extrapolated_guess_is_second_order() -> None:
    assert extrapolated_guess(None, np.zeros(2)) is None
    np.testing.assert_array_equal(extrapolated_guess(np.array([1.0, 2.0]), np.array([0.5, 2.5])), [1.5, 1.5])
