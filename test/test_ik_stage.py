"""IPK stage: round trip, branches, unreachable targets, limits, rate limits, hold, numeric solver."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from uvm_correction.core.arm.closed_form import ArmModel, default_urdf_path
from uvm_correction.core.arm.ik_stage import IkOutcome, IkStage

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


# ------------------------------------------------------------- rate limits (velocity, acceleration, hold)

A_MAX = 20.0
H = 0.01


def _limited(arm: ArmModel, **kwargs: Any) -> IkStage:
    return IkStage(arm, limit_velocity=True, max_acceleration=A_MAX, hold_timeout=0.25, **kwargs)


def _run(stage: IkStage, arm: ArmModel, qs: np.ndarray, stamps: np.ndarray) -> list[IkOutcome]:
    return [stage.solve(arm.forward(q), float(t)) for q, t in zip(qs, stamps, strict=True)]


def _velocities_and_accelerations(q: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v = np.diff(q, axis=0) / np.diff(t)[:, None]
    h = np.diff(t)
    return v, np.diff(v, axis=0) / (0.5 * (h[1:] + h[:-1]))[:, None]


def test_a_stream_within_the_limits_passes_bit_for_bit(arm: ArmModel) -> None:
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.002, 0.02, 300))  # irregular stamps
    # From rest, at most 0.6 rad/s and 1.2 rad/s^2: well within 3 rad/s and 20 rad/s^2.
    qs = np.array([0.2, 0.3, -0.9]) + np.outer(0.3 * (1.0 - np.cos(2.0 * (t - t[0]))), [1.0, 0.5, -0.7])
    reference = IkStage(arm)
    limited = _limited(arm)
    for q, stamp in zip(qs, t, strict=True):
        expected = reference.solve(arm.forward(q), float(stamp))
        outcome = limited.solve(arm.forward(q), float(stamp))
        assert not outcome.step_limited and outcome.limit_text == ""
        np.testing.assert_array_equal(outcome.q, expected.q)


def test_acceleration_limit_starts_from_rest(arm: ArmModel) -> None:
    stage = _limited(arm)
    start = np.array([0.0, 0.3, -0.6])
    stage.solve(arm.forward(start), 0.0)
    outcome = stage.solve(arm.forward(np.array([1.0, 0.3, -0.6])), H)
    assert outcome.step_limited and "joint_1" in outcome.limit_text
    assert math.isclose(float(outcome.q[0]), A_MAX * H * H, rel_tol=1e-9)  # v from 0 to a h in one interval
    np.testing.assert_allclose(outcome.q[1:], start[1:], atol=1e-9)
    assert math.isclose(float(outcome.velocity[0]), A_MAX * H, rel_tol=1e-9)
    with pytest.raises(ValueError, match="max_acceleration"):
        IkStage(arm, max_acceleration=0.0)
    with pytest.raises(ValueError, match="max_acceleration"):
        IkStage(arm, max_acceleration=[1.0, 2.0])
    with pytest.raises(ValueError, match="max_acceleration"):
        IkStage(arm, max_acceleration=math.nan)
    with pytest.raises(ValueError, match="hold_timeout"):
        IkStage(arm, hold_timeout=0.0)


@pytest.mark.parametrize("rate", [0.0, 1.0, -2.0])
def test_catching_up_keeps_the_limits_and_never_overshoots(arm: ArmModel, rate: float) -> None:
    """A jump of 0.6 rad on the waist, the solution then moving at ``rate``: limited, no overshoot, exact."""
    stage = _limited(arm)
    q0 = np.array([0.0, 0.3, -0.9])
    t = np.arange(120) * H
    qs = np.array([q0 + (np.array([0.6 + rate * (s - t[5]), 0.1, 0.0]) if s >= t[5] else 0.0) for s in t])
    outcomes = _run(stage, arm, qs, t)
    q = np.array([o.q for o in outcomes])
    v, a = _velocities_and_accelerations(q, t)
    assert np.max(np.abs(v)) <= 3.0 * (1 + 1e-12)
    assert np.max(np.abs(a)) <= A_MAX * (1 + 1e-9)
    lag = qs[:, 0] - q[:, 0]
    assert np.all(lag[5:] >= -1e-12)  # the waist never passes the solution
    assert any(o.step_limited for o in outcomes)
    np.testing.assert_allclose(q[-1], qs[-1], rtol=0, atol=1e-12)
    assert not outcomes[-1].step_limited


def test_after_a_hold_the_stream_starts_from_rest(arm: ArmModel) -> None:
    stage = _limited(arm)
    q0 = np.array([0.0, 0.3, -0.9])
    for k in range(5):
        stage.solve(arm.forward(q0 + [0.01 * k, 0.0, 0.0]), k * H)  # moving at 1 rad/s
    # A gap shorter than hold_timeout: the real stamp difference and the velocity carry on.
    short = stage.solve(arm.forward(q0 + [0.14, 0.0, 0.0]), 4 * H + 0.1)
    assert not short.resumed and not short.step_limited
    # A gap longer than hold_timeout: from rest, over the last regular interval (0.1 s here).
    far = q0 + [0.9, 0.0, 0.0]
    resumed = stage.solve(arm.forward(far), 4 * H + 0.1 + 0.5)
    assert resumed.resumed and resumed.step_limited
    assert math.isclose(float(resumed.q[0] - short.q[0]), A_MAX * 0.1 * 0.1, rel_tol=1e-9)
    np.testing.assert_array_equal(resumed.solution, arm.inverse(arm.forward(far), short.q))
    stage.hold_timeout = None  # never hold: the gap's stamp difference counts in full
    assert stage.hold_timeout is None


def test_stamps_must_increase(arm: ArmModel) -> None:
    stage = _limited(arm)
    q = np.array([0.1, 0.2, -0.5])
    stage.solve(arm.forward(q), 1.0)
    for bad in (1.0, 0.5, math.nan):
        with pytest.raises(ValueError, match="stamp"):
            stage.solve(arm.forward(q + 0.1), bad)
    assert stage.previous_stamp == 1.0
    previous = stage.previous
    assert previous is not None
    np.testing.assert_allclose(previous, q, atol=1e-9)


def test_far_target_and_jumps_stay_within_every_limit(arm: ArmModel) -> None:
    stage = _limited(arm)
    near = arm.forward(np.array([0.2, 0.4, -0.9]))
    far = arm.shoulder_position + np.array([0.0, 3.0, 0.0])
    jumped = arm.forward(np.array([-1.2, 1.0, -1.6]))
    targets = [near] * 5 + [far] * 20 + [near] * 10 + [jumped] * 100
    t = np.arange(len(targets)) * H
    outcomes = [stage.solve(p, float(s)) for p, s in zip(targets, t, strict=True)]
    q = np.array([o.q for o in outcomes])
    assert np.all(np.isfinite(q))
    assert np.all(q >= arm.limits.lower) and np.all(q <= arm.limits.upper)
    v, a = _velocities_and_accelerations(q, t)
    assert np.max(np.abs(v)) <= 3.0 * (1 + 1e-12) and np.max(np.abs(a)) <= A_MAX * (1 + 1e-9)
    unreachable = [o for o in outcomes if not o.reachable]
    assert len(unreachable) == 20
    assert all(math.isclose(o.miss_distance, 3.0 - arm.outer_radius, abs_tol=1e-9) for o in unreachable)
    np.testing.assert_allclose(arm.forward(q[-1]), jumped, atol=1e-9)


def test_an_explicit_hold_rests_at_the_given_position_and_the_next_command_starts_from_rest_there(
    arm: ArmModel,
) -> None:
    stage = _limited(arm)
    q0 = np.array([0.0, 0.3, -0.9])
    for k in range(5):
        stage.solve(arm.forward(q0 + [0.01 * k, 0.0, 0.0]), k * H)  # moving at 1 rad/s
    measured = q0 + [0.05, 0.02, 0.0]  # where the arm came to rest, not the last command
    np.testing.assert_array_equal(stage.hold(measured), measured)
    # A stamp gap shorter than hold_timeout: the explicit hold still means "from rest".
    outcome = stage.solve(arm.forward(q0 + [0.3, 0.0, 0.0]), 5 * H)
    assert outcome.resumed and outcome.step_limited
    step = outcome.q - measured
    assert np.max(np.abs(step)) <= A_MAX * H * H * (1 + 1e-9)  # from rest over the last interval
    assert math.isclose(float(step[0]), A_MAX * H * H, rel_tol=1e-9)
    # At start-up the hold's interval limits the first command; without one it is not limited.
    fresh = _limited(arm)
    assert fresh.hold() is None
    fresh.hold(measured, interval=0.02)
    first = fresh.solve(arm.forward(q0 + [0.3, 0.0, 0.0]), 0.0)
    assert first.resumed and math.isclose(float(first.q[0] - measured[0]), A_MAX * 0.02 * 0.02, rel_tol=1e-9)
    with pytest.raises(ValueError, match="interval"):
        fresh.hold(measured, interval=0.0)
