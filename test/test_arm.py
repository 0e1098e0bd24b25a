"""Arm model: URDF against the paper, closed-form and numeric IK, Jacobian, workspace."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uvm_correction.core.arm.closed_form import (
    ArmModel,
    JointLimits,
    UnreachableTargetError,
    default_urdf_path,
)

MOUNT = np.array([0.0, 0.2, 0.5])
L1, L2, L3 = 0.05, 0.5, 0.5


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel.from_urdf(default_urdf_path(), MOUNT)


def random_reachable_points(arm: ArmModel, n: int, seed: int) -> np.ndarray:
    """Uniform directions, radii strictly inside the shell, away from the waist axis."""
    rng = np.random.default_rng(seed)
    points: list[np.ndarray] = []
    while len(points) < n:
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        radius = rng.uniform(arm.inner_radius + 1e-6, arm.outer_radius - 1e-6)
        p = arm.shoulder_position + radius * d
        if math.hypot(*(p - MOUNT)[:2]) > 1e-3:
            points.append(p)
    return np.array(points)


def test_urdf_matches_paper(arm: ArmModel) -> None:
    model = arm.model
    assert arm.joint_names == ("joint_1", "joint_2", "joint_3")
    assert arm.link_lengths == pytest.approx((L1, L2, L3), abs=1e-15)
    masses = [model.inertias[j].mass for j in (1, 2, 3)]
    assert masses == pytest.approx([0.4, 3.9, 3.9], abs=1e-15)
    # Inertia about the COM, link frame; the paper's first element is about the link's own axis
    # (Z for link 1, Y for links 2 and 3 at the zero pose).
    expected = {1: (3.3e-4, 3.3e-4, 5e-4), 2: (8.4e-2, 5e-3, 8.4e-2), 3: (8.4e-2, 5e-3, 8.4e-2)}
    for j, diag in expected.items():
        np.testing.assert_allclose(model.inertias[j].inertia, np.diag(diag), atol=1e-15)
    np.testing.assert_allclose(model.inertias[1].lever, [0, 0, L1 / 2], atol=1e-15)
    np.testing.assert_allclose(model.inertias[2].lever, [0, L2 / 2, 0], atol=1e-15)
    np.testing.assert_allclose(model.inertias[3].lever, [0, L3 / 2, 0], atol=1e-15)
    np.testing.assert_allclose(arm.limits.velocity, [3.0, 3.0, 3.0])
    np.testing.assert_allclose(arm.limits.effort, [60.0, 60.0, 60.0])
    np.testing.assert_allclose(arm.limits.lower, [-math.pi, -math.pi / 2, -2.9])
    np.testing.assert_allclose(arm.limits.upper, [math.pi, math.pi, 2.9])
    np.testing.assert_allclose(arm.limits.acceleration, [20.0, 20.0, 20.0])


def test_zero_pose_and_signs(arm: ArmModel) -> None:
    np.testing.assert_allclose(arm.forward([0, 0, 0]), MOUNT + np.array([0, L2 + L3, L1]), atol=1e-15)
    # q1 > 0 turns counter-clockwise seen from above: forward +Y swings towards -X.
    np.testing.assert_allclose(
        arm.forward([math.pi / 2, 0, 0]), MOUNT + np.array([-(L2 + L3), 0, L1]), atol=1e-12
    )
    # q2 > 0 raises the upper arm; q3 > 0 raises the forearm relative to it.
    np.testing.assert_allclose(
        arm.forward([0, math.pi / 2, 0]), MOUNT + np.array([0, 0, L1 + L2 + L3]), atol=1e-12
    )
    np.testing.assert_allclose(
        arm.forward([0, 0, math.pi / 2]), MOUNT + np.array([0, L2, L1 + L3]), atol=1e-12
    )


def test_default_urdf_path_is_the_source_config() -> None:
    path = default_urdf_path()
    assert path.is_file()
    assert path == Path(__file__).resolve().parents[1] / "config" / "puma3.urdf"


def test_acceleration_limits_are_a_parameter() -> None:
    arm = ArmModel.from_urdf(default_urdf_path(), MOUNT, acceleration_limits=[5.0, 6.0, 7.0])
    np.testing.assert_allclose(arm.limits.acceleration, [5.0, 6.0, 7.0])
    with pytest.raises(ValueError):
        JointLimits(lower=np.ones(3), upper=np.zeros(3), velocity=np.ones(3), effort=np.ones(3))


def test_urdf_with_other_kinematics_is_refused(tmp_path: Path) -> None:
    text = default_urdf_path().read_text().replace('<axis xyz="0 0 1"/>', '<axis xyz="0 1 0"/>')
    bad = tmp_path / "bad.urdf"
    bad.write_text(text)
    with pytest.raises(ValueError, match="closed form"):
        ArmModel.from_urdf(bad, MOUNT)


def test_forward_many_equals_pinocchio_forward(arm: ArmModel) -> None:
    Q = np.random.default_rng(1).uniform(arm.limits.lower, arm.limits.upper, size=(300, 3))
    expected = np.array([arm.forward(q) for q in Q])
    np.testing.assert_allclose(arm.forward_many(Q), expected, atol=1e-14)


def test_jacobian_equals_finite_differences(arm: ArmModel) -> None:
    h = 1e-6
    for q in np.random.default_rng(2).uniform(arm.limits.lower, arm.limits.upper, size=(50, 3)):
        fd = np.column_stack([(arm.forward(q + h * e) - arm.forward(q - h * e)) / (2 * h) for e in np.eye(3)])
        np.testing.assert_allclose(arm.jacobian(q), fd, atol=1e-8)


def test_ik_then_dk_round_trip(arm: ArmModel) -> None:
    P = random_reachable_points(arm, 3000, seed=3)
    Q = np.array([arm.inverse(p) for p in P])
    assert np.all(arm.limits.lower <= Q) and np.all(arm.limits.upper >= Q)
    assert np.max(np.linalg.norm(arm.forward_many(Q) - P, axis=1)) < 1e-9
    # Default branch: waist facing the target, elbow up (q3 <= 0).
    assert np.all(Q[:, 2] <= 0.0)
    facing = np.stack([-np.sin(Q[:, 0]), np.cos(Q[:, 0])], axis=1)
    assert np.all(np.einsum("ij,ij->i", facing, (P - MOUNT)[:, :2]) > 0.0)
    for p, q in zip(P[:100], Q[:100], strict=True):
        assert np.linalg.norm(arm.forward(q) - p) < 1e-9


def test_dk_then_ik_recovers_q_on_its_branch(arm: ArmModel) -> None:
    rng = np.random.default_rng(4)
    lower, upper = arm.limits.lower, arm.limits.upper
    checked = 0
    while checked < 1000:
        q = rng.uniform(lower + 0.05, upper - 0.05)
        p = arm.forward(q)
        rho = math.hypot(*(p - MOUNT)[:2])
        if abs(q[2]) < 0.05 or rho < 0.05:  # elbow stretched or near the waist axis: branches merge
            continue
        q_back = arm.inverse(p, q + rng.normal(scale=1e-3, size=3))
        np.testing.assert_allclose(q_back, q, atol=1e-7)
        checked += 1


def test_all_four_branches_are_found(arm: ArmModel) -> None:
    q_up = np.array([0.3, 1.4, -1.0])
    p = arm.forward(q_up)
    q_down = arm.inverse(p, [0.3, 0.5, 0.9])
    q_flip_up = arm.inverse(p, [0.3 - math.pi, math.pi - 1.5, 0.9])
    q_flip_down = arm.inverse(p, [0.3 - math.pi, math.pi - 0.5, -0.9])
    np.testing.assert_allclose(arm.inverse(p), q_up, atol=1e-12)
    np.testing.assert_allclose(q_down, [0.3, 0.4, 1.0], atol=1e-12)
    np.testing.assert_allclose(q_flip_up, [0.3 - math.pi, math.pi - 1.4, 1.0], atol=1e-12)
    np.testing.assert_allclose(q_flip_down, [0.3 - math.pi, math.pi - 0.4, -1.0], atol=1e-12)
    solutions = np.array([q_up, q_down, q_flip_up, q_flip_down])
    np.testing.assert_allclose(arm.forward_many(solutions), np.tile(p, (4, 1)), atol=1e-12)


def test_branch_outside_the_limits_is_never_chosen(arm: ArmModel) -> None:
    # Here the flipped elbow-down solution would need q2 = pi + 0.4, beyond the shoulder's limit.
    p = arm.forward([0.3, 0.6, -1.0])
    q = arm.inverse(p, [0.3 - math.pi, math.pi, -1.0])
    assert np.all(q >= arm.limits.lower) and np.all(q <= arm.limits.upper)
    np.testing.assert_allclose(arm.forward(q), p, atol=1e-12)


def wavy_loop(centre: np.ndarray, n: int = 4000) -> np.ndarray:
    t = np.linspace(0.0, 4.0 * math.pi, n)
    offset = np.stack(
        [0.3 * np.sin(t), 0.2 * np.cos(t) + 0.05 * np.sin(5 * t), 0.25 * np.sin(t) * np.cos(t)], 1
    )
    return centre + offset


@pytest.mark.parametrize(
    ("centre", "q_hint"),
    [
        ((0.0, 0.55, 0.25), None),  # in front of and above the base, default branch
        ((0.0, 0.55, 0.25), (0.0, 0.0, 1.0)),  # same, elbow down
        ((0.45, 0.45, 0.25), (2.4, 2.5, 1.0)),  # to starboard, waist flipped (q1 clear of +-pi)
    ],
)
def test_inverse_many_is_branch_continuous(
    arm: ArmModel, centre: tuple[float, float, float], q_hint: tuple[float, float, float] | None
) -> None:
    P = wavy_loop(arm.shoulder_position + np.array(centre))
    q_initial = None if q_hint is None else arm.inverse(P[0], q_hint)
    Q = arm.inverse_many(P, q_initial)
    np.testing.assert_allclose(arm.forward_many(Q), P, atol=1e-9)
    assert np.max(np.abs(np.diff(Q, axis=0))) < 0.02
    if q_initial is not None:  # stays on the branch it started on
        assert np.all(np.sign(Q[:, 2]) == np.sign(q_initial[2]))
        assert np.all(np.abs(Q[:, 0] - q_initial[0]) < 1.5)


def test_numeric_ik_agrees_with_closed_form(arm: ArmModel) -> None:
    rng = np.random.default_rng(5)
    for p in random_reachable_points(arm, 40, seed=6):
        q = arm.inverse(p)
        if abs(q[2]) < 0.05:
            continue
        result = arm.inverse_numeric(p, q + rng.normal(scale=0.05, size=3))
        assert result.success
        assert result.error < 1e-10
        assert 0 < result.iterations < 200
        np.testing.assert_allclose(result.q, q, atol=1e-8)


def test_numeric_ik_reports_failure(arm: ArmModel) -> None:
    result = arm.inverse_numeric(
        arm.shoulder_position + np.array([0.0, 1.5, 0.0]), np.zeros(3), max_iterations=25
    )
    assert not result.success
    assert result.iterations == 25
    assert result.error >= 0.5 - 1e-12  # never closer than the target's distance outside the shell
    assert np.all(np.isfinite(result.q))


@pytest.mark.parametrize("direction", [(0.0, 1.0, 0.0), (0.6, 0.0, 0.8), (-0.48, 0.6, -0.64)])
def test_unreachable_target_raises_with_miss_distance(
    arm: ArmModel, direction: tuple[float, float, float]
) -> None:
    p = arm.shoulder_position + 1.2 * np.array(direction)
    with pytest.raises(UnreachableTargetError, match=r"miss distance 0\.2 m") as info:
        arm.inverse(p)
    assert info.value.miss_distance == pytest.approx(0.2, abs=1e-12)
    np.testing.assert_allclose(info.value.target, p)
    assert np.all(np.isfinite(info.value.nearest_q))
    assert np.linalg.norm(arm.forward(info.value.nearest_q) - arm.shoulder_position) == pytest.approx(1.0)
    q, miss = arm.inverse_nearest(p)
    assert miss == pytest.approx(0.2, abs=1e-12)
    np.testing.assert_allclose(arm.forward(q), arm.shoulder_position + np.array(direction), atol=1e-9)


def test_target_inside_the_inner_shell(arm: ArmModel) -> None:
    p = arm.shoulder_position + np.array([0.0, 0.03, 0.04])
    with pytest.raises(UnreachableTargetError) as info:
        arm.inverse(p)
    assert info.value.miss_distance == pytest.approx(arm.inner_radius - 0.05, abs=1e-12)
    q, miss = arm.inverse_nearest(p)
    assert miss == pytest.approx(arm.inner_radius - 0.05, abs=1e-12)
    assert np.linalg.norm(arm.forward(q) - arm.shoulder_position) == pytest.approx(arm.inner_radius)
    q0, miss0 = arm.inverse_nearest(arm.shoulder_position)  # the shoulder itself
    assert np.all(np.isfinite(q0)) and miss0 == pytest.approx(arm.inner_radius)


def test_waist_axis(arm: ArmModel) -> None:
    p = MOUNT + np.array([0.0, 0.0, 0.6])
    with pytest.raises(UnreachableTargetError, match="waist axis") as info:
        arm.inverse(p)
    assert info.value.miss_distance == 0.0
    q = arm.inverse(p, [0.7, 1.0, -0.5])
    assert q[0] == pytest.approx(0.7)
    np.testing.assert_allclose(arm.forward(q), p, atol=1e-12)
    q_near, miss = arm.inverse_nearest(p)
    assert miss == 0.0
    np.testing.assert_allclose(arm.forward(q_near), p, atol=1e-12)


def test_inverse_nearest_is_exact_for_reachable_targets(arm: ArmModel) -> None:
    for p in random_reachable_points(arm, 50, seed=7):
        q, miss = arm.inverse_nearest(p)
        assert miss == 0.0
        np.testing.assert_array_equal(q, arm.inverse(p))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(min_value=-5.0, max_value=5.0), min_size=3, max_size=3))
def test_inverse_nearest_never_nan(arm: ArmModel, target: list[float]) -> None:
    q, miss = arm.inverse_nearest(target)
    assert np.all(np.isfinite(q)) and math.isfinite(miss) and miss >= 0.0
    assert np.all(q >= arm.limits.lower) and np.all(q <= arm.limits.upper)
    reach = np.linalg.norm(arm.forward(q) - arm.shoulder_position)
    assert arm.inner_radius - 1e-9 <= reach <= arm.outer_radius + 1e-9
    margin, _ = arm.reach_margin(target)
    assert miss == pytest.approx(max(0.0, -margin), abs=1e-9)


def test_reach_margin(arm: ArmModel) -> None:
    margin, horizontal = arm.reach_margin(arm.shoulder_position + np.array([0.0, 0.7, 0.0]))
    assert margin == pytest.approx(0.3)
    assert horizontal == pytest.approx(0.7)
    margin, horizontal = arm.reach_margin(arm.shoulder_position + np.array([0.0, 0.0, 1.1]))
    assert margin == pytest.approx(-0.1)
    assert horizontal == pytest.approx(0.0)
    P = random_reachable_points(arm, 20, seed=8)
    margins, horizontals = arm.reach_margin_many(P)
    np.testing.assert_allclose(
        np.array([arm.reach_margin(p) for p in P]), np.stack([margins, horizontals], 1)
    )
