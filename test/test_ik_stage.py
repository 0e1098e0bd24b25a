"""IPK stage: round trip, branch continuity, unreachable targets, limits, step limiting, numeric solver."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvm_correction.core.arm import ArmModel, default_urdf_path
from uvm_correction.core.ik_stage import IkStage

MOUNT = [0.1, -0.2, 0.6]


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel.from_urdf(default_urdf_path(), MOUNT)


def test_round_trip_of_a_known_configuration(arm: ArmModel) -> None:
    stage = IkStage(arm)
    q = np.array([0.3, 0.4, -0.9])
    outcome = stage.solve(arm.forward(q))
    assert outcome.reachable and outcome.miss_distance == 0.0
    np.testing.assert_allclose(arm.forward(outcome.q), arm.forward(q), atol=1e-9)
    np.testing.assert_allclose(outcome.q, q, atol=1e-9)


def test_branch_is_kept_along_a_path(arm: ArmModel) -> None:
    """Start on the elbow-down branch; a smooth path must stay on it (no jump of q)."""
    stage = IkStage(arm)
    q_down = np.array([0.2, -0.3, 1.0])  # elbow down (q3 > 0 when facing)
    stage.reset(q_down)
    previous = q_down
    for s in np.linspace(0.0, 1.0, 200):
        q_true = q_down + s * np.array([0.3, 0.2, -0.4])
        outcome = stage.solve(arm.forward(q_true))
        assert np.max(np.abs(outcome.q - previous)) < 0.01
        np.testing.assert_allclose(outcome.q, q_true, atol=1e-9)
        previous = outcome.q


def test_unreachable_target_gives_the_nearest_configuration_and_miss(arm: ArmModel) -> None:
    stage = IkStage(arm)
    far = arm.shoulder_position + np.array([0.0, 2.0, 0.0])
    outcome = stage.solve(far)
    assert not outcome.reachable
    assert np.all(np.isfinite(outcome.q))
    assert math.isclose(outcome.miss_distance, 2.0 - arm.outer_radius, abs_tol=1e-9)
    assert np.all(outcome.q >= arm.limits.lower) and np.all(outcome.q <= arm.limits.upper)
    assert math.isclose(
        float(np.linalg.norm(arm.forward(outcome.q) - far)), outcome.miss_distance, abs_tol=1e-9
    )


def test_non_finite_target_is_refused(arm: ArmModel) -> None:
    stage = IkStage(arm)
    with pytest.raises(ValueError, match="finite"):
        stage.solve([math.nan, 0.5, 0.5])
    assert stage.previous is None


def test_step_limiting_keeps_the_direction(arm: ArmModel) -> None:
    stage = IkStage(arm, max_joint_step=0.01)
    start = np.array([0.0, 0.3, -0.6])
    stage.reset(start)
    goal = np.array([0.5, 0.1, -0.6])
    outcome = stage.solve(arm.forward(goal))
    assert outcome.step_limited
    step = outcome.q - start
    assert math.isclose(float(np.max(np.abs(step))), 0.01, rel_tol=1e-9)
    np.testing.assert_allclose(
        step / np.linalg.norm(step), (goal - start) / np.linalg.norm(goal - start), atol=1e-9
    )


def test_velocity_limit_bounds_the_step_per_stamp_difference(arm: ArmModel) -> None:
    stage = IkStage(arm, limit_velocity=True)
    start = np.array([0.0, 0.3, -0.6])
    stage.reset(start)
    stage.solve(arm.forward(start), stamp=0.0)
    outcome = stage.solve(arm.forward(np.array([1.0, 0.3, -0.6])), stamp=0.01)
    assert outcome.step_limited
    assert math.isclose(float(outcome.q[0]), 0.01 * arm.limits.velocity[0], rel_tol=1e-9)


def test_numeric_solver_round_trip(arm: ArmModel) -> None:
    stage = IkStage(arm, solver="numeric")
    q = np.array([0.3, 0.4, -0.9])
    stage.reset(q + 0.05)
    outcome = stage.solve(arm.forward(q))
    assert outcome.reachable
    np.testing.assert_allclose(arm.forward(outcome.q), arm.forward(q), atol=1e-9)
    far = stage.solve(arm.shoulder_position + np.array([0.0, 3.0, 0.0]))
    assert not far.reachable and far.miss_distance > 1.0
    assert np.all(np.isfinite(far.q))
