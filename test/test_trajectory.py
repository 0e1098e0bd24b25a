"""Program trajectory of eq. (1): geometry, speed along the path, integration, distance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvm_correction.core.program.expression import compile_expression
from uvm_correction.core.program.trajectory import (
    ProgramTrajectory,
    SpeedProfile,
    TrajectoryIntegrator,
    TrajectorySamples,
)

SPEED, RAMP = 0.1, 1.0


@pytest.fixture(scope="module")
def paper() -> ProgramTrajectory:
    return ProgramTrajectory.paper(SPEED, RAMP)


@pytest.fixture(scope="module")
def run(paper: ProgramTrajectory) -> TrajectorySamples:
    return paper.sample(np.linspace(0.0, 6.0, 6001))


def _simpson(values: np.ndarray, h: float) -> float:
    assert values.size % 2 == 1
    return float(h / 3.0 * (values[0] + values[-1] + 4.0 * values[1:-1:2].sum() + 2.0 * values[2:-1:2].sum()))


def test_paper_phi_and_start_point(paper: ProgramTrajectory, run: TrajectorySamples) -> None:
    y = np.linspace(-1.0, 2.0, 301)
    np.testing.assert_allclose(paper.phi(y), np.sqrt(1.0 + (2.1 * np.cos(7.0 * y)) ** 2), rtol=1e-14)
    np.testing.assert_array_equal(paper.point(0.0), [0.1, 0.0, 1.0])
    np.testing.assert_array_equal(run.position[0], [0.1, 0.0, 1.0])
    assert run.y[0] == 0.0 and paper.y0 == 0.0
    assert paper.point(y).shape == (301, 3)
    assert paper.point(np.zeros((2, 5))).shape == (2, 5, 3)


def test_samples_have_the_documented_shapes(run: TrajectorySamples) -> None:
    n = run.times.size
    assert run.y.shape == (n,)
    assert run.position.shape == run.velocity.shape == run.acceleration.shape == (n, 3)


def test_positions_lie_on_the_curve(paper: ProgramTrajectory, run: TrajectorySamples) -> None:
    np.testing.assert_array_equal(run.position[:, 0], paper.gx(run.y))
    np.testing.assert_array_equal(run.position[:, 1], run.y)
    np.testing.assert_array_equal(run.position[:, 2], 1.0)


def test_speed_along_the_path_is_v(paper: ProgramTrajectory, run: TrajectorySamples) -> None:
    speed = np.linalg.norm(run.velocity, axis=1)
    np.testing.assert_allclose(speed, paper.speed.value(run.times), rtol=1e-6, atol=1e-15)
    assert speed[-1] == pytest.approx(SPEED, rel=1e-12)
    assert np.all(run.velocity[1:, 1] > 0.0)  # moves forward along +y


def test_path_length_equals_the_integral_of_v(paper: ProgramTrajectory, run: TrajectorySamples) -> None:
    expected = SPEED * (run.times[-1] - RAMP / 2.0)  # the smoothstep ramp integrates to half its length
    # arc length of the curve between the integrated end points, fine Simpson quadrature in y
    y = np.linspace(run.y[0], run.y[-1], 200_001)
    length = _simpson(paper.phi(y), y[1] - y[0])
    assert length == pytest.approx(expected, rel=1e-6)
    # the same from the sampled positions: per-interval arc length between consecutive y
    pieces = 0.0
    for y_start, y_end in zip(run.y[:-1:100], run.y[100::100], strict=True):
        ys = np.linspace(y_start, y_end, 201)
        pieces += _simpson(paper.phi(ys), ys[1] - ys[0])
    assert pieces == pytest.approx(expected, rel=1e-6)
    chords = np.linalg.norm(np.diff(run.position, axis=0), axis=1).sum()
    assert chords == pytest.approx(expected, rel=1e-6)


def test_y_integration_is_accurate_on_a_straight_path() -> None:
    # gx = 0, gz = 0: Phi = 1 and y(t) is the integral of v exactly
    line = ProgramTrajectory(compile_expression("0"), compile_expression("0"), SpeedProfile.ramped(0.2, 0.5))
    times = np.array([0.0, 0.1, 0.25, 0.5, 1.0, 2.0])
    u = np.clip(times / 0.5, 0, 1)
    integral = 0.2 * 0.5 * (2.5 * u**4 - 3 * u**5 + u**6) + 0.2 * np.maximum(times - 0.5, 0.0)
    np.testing.assert_allclose(line.sample(times).y, integral, rtol=0, atol=1e-13)
    slanted = ProgramTrajectory(
        compile_expression("y"), compile_expression("-y"), SpeedProfile.ramped(0.3, 0.0)
    )
    np.testing.assert_allclose(slanted.sample([0.0, 2.0]).y, [0.0, 0.6 / math.sqrt(3)], atol=1e-14)


def test_velocity_and_acceleration_match_finite_differences(paper: ProgramTrajectory) -> None:
    times = np.linspace(0.0, 4.0, 4001)  # spans the ramp and the cruise
    run = paper.sample(times)
    h = times[1] - times[0]
    fd_velocity = (run.position[2:] - run.position[:-2]) / (2 * h)
    fd_acceleration = (run.velocity[2:] - run.velocity[:-2]) / (2 * h)
    np.testing.assert_allclose(run.velocity[1:-1], fd_velocity, rtol=0, atol=2e-7)
    np.testing.assert_allclose(run.acceleration[1:-1], fd_acceleration, rtol=0, atol=2e-6)
    assert np.abs(run.acceleration).max() > 0.05  # the check is not vacuous


def test_kinematics_with_a_speed_expression_and_a_3d_curve() -> None:
    trajectory = ProgramTrajectory(
        compile_expression("0.2*y + 0.1*sin(3*y)"),
        compile_expression("0.5*y**2"),
        SpeedProfile.from_expression("0.1 + 0.05*sin(2*t)"),
        y0=-0.3,
    )
    times = np.linspace(0.0, 2.0, 2001)
    run = trajectory.sample(times)
    assert run.y[0] == -0.3
    np.testing.assert_allclose(
        np.linalg.norm(run.velocity, axis=1), 0.1 + 0.05 * np.sin(2 * times), rtol=1e-12
    )
    h = times[1] - times[0]
    np.testing.assert_allclose(
        run.acceleration[1:-1], (run.velocity[2:] - run.velocity[:-2]) / (2 * h), rtol=0, atol=1e-6
    )
    # kinematics broadcasts a scalar time against many y
    position, velocity, acceleration = trajectory.kinematics(0.5, run.y[:7])
    assert position.shape == velocity.shape == acceleration.shape == (7, 3)


@pytest.mark.parametrize(
    "speed",
    [SpeedProfile.ramped(0.1, 1.0), SpeedProfile.from_expression("0.1 + 0.05*sin(2*t)")],
    ids=["ramp", "expression"],
)
def test_scalar_kinematics_equal_the_array_kinematics(speed: SpeedProfile) -> None:
    trajectory = ProgramTrajectory(
        compile_expression("0.2*y + 0.1*sin(3*y)"), compile_expression("0.5*y**2"), speed
    )
    rng = np.random.default_rng(3)
    for t, y in zip(rng.uniform(0.0, 2.0, 50), rng.uniform(-1.0, 1.0, 50), strict=True):
        for scalar, array in zip(trajectory.kinematics_at(t, y), trajectory.kinematics(t, y), strict=True):
            assert scalar.shape == array.shape == (3,)
            np.testing.assert_allclose(scalar, array, rtol=1e-13, atol=1e-15)


def _normals(trajectory: ProgramTrajectory, y: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    _, c1, _ = trajectory._curve_jets(y)
    tangent = c1 / np.linalg.norm(c1, axis=1, keepdims=True)
    random = rng.normal(size=tangent.shape)
    normal = random - np.sum(random * tangent, axis=1, keepdims=True) * tangent
    return normal / np.linalg.norm(normal, axis=1, keepdims=True)


def test_distance_to_path_of_points_offset_along_the_normal(paper: ProgramTrajectory) -> None:
    rng = np.random.default_rng(3)
    y = rng.uniform(-0.5, 1.5, 400)
    # in-plane normal of the paper's curve (gz constant) and the world Z axis
    slope = 2.1 * np.cos(7 * y)
    in_plane = np.stack([np.ones_like(y), -slope, np.zeros_like(y)], 1) / np.sqrt(1 + slope**2)[:, None]
    a = rng.uniform(-0.03, 0.03, y.size)  # below the smallest radius of curvature, 1/14.7 m
    b = rng.uniform(-0.05, 0.05, y.size)
    points = paper.point(y) + a[:, None] * in_plane + b[:, None] * np.array([0.0, 0.0, 1.0])
    distance, closest = paper.distance_to_path(points, y + rng.uniform(-0.05, 0.05, y.size))
    assert distance.shape == closest.shape == (400,)
    np.testing.assert_allclose(distance, np.hypot(a, b), rtol=0, atol=1e-12)
    np.testing.assert_allclose(closest, y, rtol=0, atol=1e-9)


def test_distance_to_a_3d_curve_and_on_the_curve() -> None:
    trajectory = ProgramTrajectory(
        compile_expression("0.2*y"), compile_expression("0.5*y**2"), SpeedProfile.ramped(0.1, 0.0)
    )
    rng = np.random.default_rng(5)
    y = rng.uniform(-1.0, 1.0, 100)
    offsets = rng.uniform(0.0, 0.1, 100)  # radius of curvature >= 1 m here
    points = trajectory.point(y) + offsets[:, None] * _normals(trajectory, y, rng)
    distance, closest = trajectory.distance_to_path(points, y)
    np.testing.assert_allclose(distance, offsets, atol=1e-12)
    np.testing.assert_allclose(closest, y, atol=1e-9)
    distance, closest = trajectory.distance_to_path(trajectory.point(0.4), 0.4)
    assert distance.shape == () and float(distance) == 0.0 and float(closest) == 0.4


def test_distance_to_path_recovers_from_a_bad_hint(paper: ProgramTrajectory) -> None:
    y = np.array([0.1, 0.45, 0.9])
    points = paper.point(y) + np.array([0.0, 0.0, 0.02])
    # hints a period or more away: Newton finds another local minimum, the bracket check repairs it
    distance, closest = paper.distance_to_path(points, y + np.array([0.9, -1.3, 2.5]))
    np.testing.assert_allclose(distance, 0.02, atol=1e-12)
    np.testing.assert_allclose(closest, y, atol=1e-9)
    # far from the curve, a hint near another crest is a true local minimum for Newton alone
    far = np.array([[2.0, 0.45, 1.0], [-1.5, 0.0, 1.3], [2.0, 1.6, 0.0]])
    hints = np.array([1.12, -0.9, 0.2])
    _, local_d2 = paper._newton(far, hints)
    grid = np.linspace(-3.0, 5.0, 800_001)
    brute = np.sqrt(((far[:, None, :] - paper.point(grid)[None]) ** 2).sum(-1)).min(axis=1)
    assert np.all(np.sqrt(local_d2) > brute + 1e-3)
    distance, closest = paper.distance_to_path(far, hints)
    np.testing.assert_allclose(distance, brute, rtol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(far - paper.point(closest), axis=1), distance, rtol=1e-12)
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        paper.distance_to_path(np.zeros((4, 2)), 0.0)


def test_integrator_matches_sample(paper: ProgramTrajectory) -> None:
    times = np.concatenate([np.linspace(0.0, 1.5, 37), [1.5004, 1.6, 2.75, 3.0]])
    run = paper.sample(times)
    integrator = TrajectoryIntegrator(paper, start_time=0.0)
    assert integrator.time == 0.0 and integrator.y == 0.0
    for i, t in enumerate(times):
        y, position, velocity, acceleration = integrator.advance_to(float(t))
        assert y == pytest.approx(run.y[i], abs=1e-13)
        np.testing.assert_allclose(position, run.position[i], atol=1e-13)
        np.testing.assert_allclose(velocity, run.velocity[i], atol=1e-13)
        np.testing.assert_allclose(acceleration, run.acceleration[i], atol=1e-12)
        assert position.shape == velocity.shape == acceleration.shape == (3,)
    assert integrator.advance_to(3.0)[0] == pytest.approx(run.y[-1], abs=1e-13)  # same time is fine
    with pytest.raises(ValueError, match=r"t = 2\.5 s after t = 3\.0 s"):
        integrator.advance_to(2.5)


def test_integrator_with_a_later_start_and_coarse_calls(paper: ProgramTrajectory) -> None:
    # one call over a long span substeps internally; the result equals many small calls
    coarse = TrajectoryIntegrator(paper, start_time=0.0)
    fine = TrajectoryIntegrator(paper, start_time=0.0)
    for t in np.linspace(0.0, 2.0, 201)[1:]:
        fine.advance_to(float(t))
    assert coarse.advance_to(2.0)[0] == pytest.approx(fine.y, abs=1e-12)
    late = TrajectoryIntegrator(paper, start_time=5.0)
    y, position, _, _ = late.advance_to(5.0)
    assert y == 0.0
    np.testing.assert_array_equal(position, [0.1, 0.0, 1.0])


def test_sample_rejects_times_that_do_not_increase(paper: ProgramTrajectory) -> None:
    with pytest.raises(
        ValueError, match=r"strictly increasing: times\[1\] = 1\.0 is followed by times\[2\] = 0\.5"
    ):
        paper.sample([0.0, 1.0, 0.5])
    with pytest.raises(ValueError, match="strictly increasing"):
        paper.sample([0.0, 0.0])
    with pytest.raises(ValueError, match="non-empty"):
        paper.sample([])
    single = paper.sample(2.0)
    assert single.y.tolist() == [0.0]
    with pytest.raises(ValueError, match="max_step"):
        paper.sample([0.0, 1.0], max_step=0.0)


def test_ramp_is_smooth_at_both_ends_and_derivative_matches() -> None:
    profile = SpeedProfile.ramped(0.1, 1.0)
    assert profile.value(0.0) == 0.0 and profile.value(1.0) == pytest.approx(0.1, rel=1e-15)
    assert profile.value(-3.0) == 0.0 and profile.value(7.0) == pytest.approx(0.1, rel=1e-15)
    eps = 1e-6
    for end in (0.0, 1.0):
        # C1: value and slope continuous across each end, slope zero there
        assert abs(profile.value(end + eps) - profile.value(end - eps)) < 1e-15
        assert profile.derivative(end) == 0.0
        assert abs(profile.derivative(end + eps)) < 1e-10 and abs(profile.derivative(end - eps)) < 1e-10
    t = np.linspace(-0.5, 1.5, 401)
    h = 1e-6
    fd = (profile.value(t + h) - profile.value(t - h)) / (2 * h)
    np.testing.assert_allclose(profile.derivative(t), fd, rtol=0, atol=1e-9)
    assert profile.derivative(0.5) == pytest.approx(0.1 * 30 / 16)  # peak slope 1.875 speed / ramp_time
    for ti in t[::20]:
        assert profile.value_at(float(ti)) == pytest.approx(float(profile.value(ti)), abs=1e-16)


def test_constant_and_expression_profiles() -> None:
    constant = SpeedProfile.ramped(0.2, 0.0)
    np.testing.assert_array_equal(constant.value([0.0, 5.0]), [0.2, 0.2])
    np.testing.assert_array_equal(constant.derivative([0.0, 5.0]), [0.0, 0.0])
    expression = SpeedProfile.from_expression("0.1*(1 - exp(-t/0.5))")
    t = np.linspace(0, 3, 31)
    np.testing.assert_allclose(expression.value(t), 0.1 * (1 - np.exp(-t / 0.5)), rtol=1e-14)
    np.testing.assert_allclose(expression.derivative(t), 0.2 * np.exp(-t / 0.5), rtol=1e-14)
    assert expression == SpeedProfile.from_expression("0.1*(1 - exp(-t/0.5))")
    with pytest.raises(ValueError, match="'y'"):
        SpeedProfile.from_expression("y")
    with pytest.raises(ValueError, match="ramp_time"):
        SpeedProfile.ramped(0.1, -1.0)
    with pytest.raises(ValueError, match="speed"):
        SpeedProfile.ramped(math.nan, 1.0)
