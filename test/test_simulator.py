"""The offline simulator: the paper-scale result, and the fast path against the stepwise reference."""

from __future__ import annotations

import numpy as np
import pytest

from uvm_correction.core.arm.closed_form import ArmModel, UnreachableTargetError
from uvm_correction.core.drives.actuator import ActuatorParameters, DiscreteActuator
from uvm_correction.core.drives.control import FeedforwardControl, ProportionalControl, ReferenceEstimator
from uvm_correction.core.program.expression import compile_expression
from uvm_correction.core.program.trajectory import ProgramTrajectory, SpeedProfile, TrajectoryIntegrator
from uvm_correction.core.runners.metrics import accuracy_ratio
from uvm_correction.core.runners.scenario import MeasurementModel, Scenario
from uvm_correction.core.runners.simulator import (
    RunResult,
    simulate,
    simulate_reference,
    track,
    track_stepwise,
)

PERIOD = 1e-3


@pytest.fixture(scope="module")
def runs(scenario: Scenario, arm: ArmModel) -> dict[tuple[bool, str], RunResult]:
    return {
        (corrected, law): simulate(scenario.with_changes(control_law=law), corrected=corrected, arm=arm)
        for corrected in (True, False)
        for law in ("feedforward", "proportional")
    }


# -- the paper-scale result ------------------------------------------------------------------


def test_corrected_feedforward_reaches_the_paper_accuracy(runs: dict[tuple[bool, str], RunResult]) -> None:
    """The paper's target is 0.3 mm and a ratio of 300; the bounds sit at 2x what is measured, so
    that a feedforward off by 15 % (eps_max 0.19 mm, 12x) fails them."""
    corrected, uncorrected = runs[(True, "feedforward")], runs[(False, "feedforward")]
    assert corrected.point_summary().maximum <= 30e-6  # measured 15.0 um
    assert corrected.path_summary().maximum <= 25e-6  # measured 12.1 um
    assert corrected.point_summary().rms <= 14e-6  # measured 6.8 um
    assert accuracy_ratio(uncorrected.point_summary(), corrected.point_summary()) >= 3800.0  # measured 7676
    assert corrected.saturated_ticks == 0


def test_proportional_control_is_much_worse(runs: dict[tuple[bool, str], RunResult]) -> None:
    best = runs[(True, "feedforward")].point_summary().maximum
    corrected_p = runs[(True, "proportional")].point_summary().maximum
    uncorrected_p = runs[(False, "proportional")].point_summary().maximum
    assert corrected_p >= 1000.0 * best  # measured 51.3 mm against 15.0 um: 3400x
    assert corrected_p >= 25e-3  # measured 51.3 mm
    assert uncorrected_p / corrected_p < 4.5  # measured 116 / 51.3 mm = 2.3


def test_run_records_have_consistent_shapes(runs: dict[tuple[bool, str], RunResult]) -> None:
    run = runs[(True, "feedforward")]
    n = len(run.times)
    assert run.times[0] == 0.0 and run.times[-1] == pytest.approx(10.0)
    for series in (run.desired, run.effector, run.target_body, run.joint_targets, run.voltages):
        assert series.shape == (n, 3)
    assert run.point_error.shape == run.path_error.shape == (n,)
    assert run.torques.shape == (len(run.torque_times), 3)
    assert run.torque_times[0] == 0.0 and np.allclose(np.diff(run.torque_times), 0.01)
    assert np.all(np.isfinite(run.torques))


def test_measurement_latency_makes_the_correction_worse(scenario: Scenario, arm: ArmModel) -> None:
    short = scenario.with_changes(duration=4.0)
    prompt = simulate(short, arm=arm)
    late = simulate(short.with_changes(measurement=MeasurementModel(latency=0.005)), arm=arm)
    assert late.point_summary().maximum > 3.0 * prompt.point_summary().maximum


# -- the fast path equals the stepwise reference -----------------------------------------------


@pytest.mark.parametrize(("corrected", "law"), [(True, "feedforward"), (False, "proportional")])
def test_fast_path_equals_the_reference_path(
    scenario: Scenario, arm: ArmModel, runs: dict[tuple[bool, str], RunResult], corrected: bool, law: str
) -> None:
    fast = runs[(corrected, law)]
    reference = simulate_reference(scenario.with_changes(control_law=law), corrected=corrected, arm=arm)
    assert np.max(np.abs(fast.effector - reference.effector)) <= 1e-9
    assert np.max(np.abs(fast.joint_positions - reference.joint_positions)) <= 1e-9
    assert np.max(np.abs(fast.path_error - reference.path_error)) <= 1e-9
    assert np.max(np.abs(fast.point_error - reference.point_error)) <= 1e-9
    assert np.max(np.abs(fast.voltages - reference.voltages)) <= 1e-6
    np.testing.assert_array_equal(fast.torque_times, reference.torque_times)
    np.testing.assert_allclose(fast.torques, reference.torques, rtol=0.0, atol=1e-6)
    assert fast.saturated_ticks == reference.saturated_ticks


def _joint_reference(count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(count) * PERIOD
    q = np.stack([0.3 * np.sin(1.3 * t + j) + 0.2 * np.sin(2.7 * t + 0.4) for j in range(3)], -1)
    w = np.stack([0.39 * np.cos(1.3 * t + j) + 0.54 * np.cos(2.7 * t + 0.4) for j in range(3)], -1)
    a = np.stack([-0.507 * np.sin(1.3 * t + j) - 1.458 * np.sin(2.7 * t + 0.4) for j in range(3)], -1)
    q[count // 2 :, 1] += 0.5  # a step that saturates a low voltage limit
    return q, w, a


MOTORS_PER_JOINT = [
    ActuatorParameters(gear_ratio=160.0, rotor_inertia=3e-4, voltage_limit=24.0),
    ActuatorParameters(voltage_limit=3.0),  # the joint the reference steps (it saturates)
    ActuatorParameters(resistance=0.5, gear_ratio=60.0, voltage_limit=12.0),
]


@pytest.mark.parametrize("law", ["feedforward", "proportional"])
@pytest.mark.parametrize("limit", [48.0, 3.0, "per joint"])
def test_fast_loop_equals_controller_and_actuator_steps(law: str, limit: float | str) -> None:
    params: ActuatorParameters | list[ActuatorParameters] = (
        MOTORS_PER_JOINT if limit == "per joint" else ActuatorParameters(voltage_limit=float(limit))
    )
    reference = _joint_reference(3000)
    start, rest = np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.05, 0.0])

    def controller() -> FeedforwardControl | ProportionalControl:
        return (
            FeedforwardControl(params, PERIOD) if law == "feedforward" else ProportionalControl(10.0, params)
        )

    fast = track(controller(), DiscreteActuator(params, PERIOD), reference, start, rest)
    slow = track_stepwise(controller(), DiscreteActuator(params, PERIOD), reference, start, rest)
    if limit == "per joint":  # each joint as its own motor alone
        for j, motor in enumerate(MOTORS_PER_JOINT):
            q, w, a = (r[:, j : j + 1] for r in reference)
            alone = track(
                FeedforwardControl(motor, PERIOD)
                if law == "feedforward"
                else ProportionalControl(10.0, motor),
                DiscreteActuator(motor, PERIOD, joints=1),
                (q, w, a),
                start[j : j + 1],
                rest[j : j + 1],
            )
            np.testing.assert_array_equal(fast.positions[:, j], alone.positions[:, 0])
    for a, b in ((fast.positions, slow.positions), (fast.velocities, slow.velocities)):
        assert np.max(np.abs(a - b)) <= 1e-12
    assert np.max(np.abs(fast.voltages - slow.voltages)) <= 1e-9
    np.testing.assert_array_equal(fast.saturated, slow.saturated)
    assert np.any(fast.saturated) == (limit != 48.0)


# -- trajectory by arc length --------------------------------------------------------------------


def _curvy() -> ProgramTrajectory:
    return ProgramTrajectory(
        compile_expression("0.2*sin(3*y) + 0.1*y**2", "y"),
        compile_expression("0.1*cos(5*y)", "y"),
        SpeedProfile.from_expression("0.1 + 0.15*sin(2*t)"),  # goes backwards at times
        0.3,
    )


@pytest.mark.parametrize("trajectory", [ProgramTrajectory.paper(), _curvy()], ids=["paper", "curvy"])
def test_arc_length_solution_equals_rk4(trajectory: ProgramTrajectory) -> None:
    times = np.arange(-1000, 12001) * PERIOD
    rk4 = trajectory.sample(times)
    exact = trajectory.sample_by_arc_length(times)
    assert np.max(np.abs(exact.y - rk4.y)) <= 1e-10
    for a, b in ((exact.position, rk4.position), (exact.velocity, rk4.velocity)):
        assert np.max(np.abs(a - b)) <= 1e-10
    assert np.max(np.abs(exact.acceleration - rk4.acceleration)) <= 1e-9
    if trajectory.speed.expression is None:  # the ramp: at rest before t = 0
        assert np.all(exact.y[times <= 0.0] == trajectory.y0)


def test_arc_length_solution_on_irregular_times_equals_the_integrator() -> None:
    trajectory = _curvy()
    times = np.sort(np.random.default_rng(2).uniform(0.0, 15.0, 800))
    times[0] = 0.0
    integrator = TrajectoryIntegrator(trajectory, start_time=0.0)
    stepped = np.array([integrator.advance_to(float(t))[0] for t in times])
    exact = trajectory.sample_by_arc_length(times)
    assert np.max(np.abs(exact.y - stepped)) <= 1e-10


def test_arc_length_with_no_motion_stays_at_y0() -> None:
    trajectory = ProgramTrajectory.paper(speed=0.0)
    samples = trajectory.sample_by_arc_length(np.linspace(0.0, 2.0, 11))
    assert np.all(samples.y == 0.0)


def test_distance_to_path_is_the_brute_force_minimum() -> None:
    trajectory = ProgramTrajectory.paper()
    rng = np.random.default_rng(4)
    points = rng.uniform(-0.5, 0.5, (200, 3)) + [0.0, 0.3, 1.0]
    hints = rng.uniform(-1.0, 1.0, 200)
    distance, closest_y = trajectory.distance_to_path(points, hints)
    grid = trajectory.point(np.linspace(-1.5, 2.5, 40_001))
    brute = np.sqrt(((points[:, None, :] - grid[None]) ** 2).sum(-1)).min(axis=1)
    # Never worse than the grid's best point, and within the grid's resolution of it.
    assert np.all(distance <= brute + 1e-12)
    assert np.max(brute - distance) <= 1e-6
    closest = trajectory.point(closest_y)
    assert np.allclose(np.linalg.norm(points - closest, axis=1), distance, rtol=0.0, atol=1e-12)


# -- reference estimator as a filter -------------------------------------------------------------


def _streamed(estimator: ReferenceEstimator, times: np.ndarray, q: np.ndarray) -> list[np.ndarray]:
    rows: list[list[np.ndarray]] = [[], [], []]
    for t, sample in zip(times, q, strict=True):
        estimator.add(float(t), sample)
        reference = estimator.reference(float(t))
        for row, value in zip(
            rows, (reference.position, reference.velocity, reference.acceleration), strict=True
        ):
            row.append(value)
    return [np.array(row) for row in rows]


@pytest.mark.parametrize("degree", [2, 3])
def test_reference_series_equals_the_streaming_estimator(degree: int) -> None:
    q, _, _ = _joint_reference(4000)
    q += 2.0  # magnitudes like the arm's angles
    times = np.arange(-1000, 3000) * PERIOD
    estimator = ReferenceEstimator(3, window=6, degree=degree)
    batch = estimator.reference_series(times, q)
    assert len(estimator) == 0
    streamed = _streamed(ReferenceEstimator(3, window=6, degree=degree), times, q)
    span = 5 * PERIOD
    # The fit's coefficients (in the window's normalised time) agree to 1e-12; the derivatives
    # carry the 1/span and 1/span^2 of that time scale.
    for order, (a, b) in enumerate(zip(batch, streamed, strict=True)):
        assert np.max(np.abs(a - b)) * span**order <= 1e-12
    np.testing.assert_array_equal(batch[1][:2], 0.0)


def test_reference_series_with_irregular_times_is_the_stream() -> None:
    q, _, _ = _joint_reference(300)
    times = np.cumsum(np.random.default_rng(5).uniform(0.5e-3, 1.5e-3, 300))
    batch = ReferenceEstimator(3).reference_series(times, q)
    streamed = _streamed(ReferenceEstimator(3), times, q)
    for a, b in zip(batch, streamed, strict=True):
        np.testing.assert_array_equal(a, b)


def test_reference_series_refuses_non_finite_samples() -> None:
    q = np.zeros((10, 3))
    q[4, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        ReferenceEstimator(3).reference_series(np.arange(10) * PERIOD, q)


# -- vectorised inverse kinematics -----------------------------------------------------------------


def _wandering_configurations(count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = np.cumsum(rng.normal(0.0, 0.05, (count, 3)), axis=0)
    q[:, 1] = np.clip(q[:, 1], -1.4, 3.0)
    q[:, 2] = 0.3 + 2.4 * np.sin(q[:, 2])
    return q


@pytest.mark.parametrize("seed", [3, 7])
def test_vectorised_ik_equals_sample_by_sample(arm: ArmModel, seed: int) -> None:
    q = _wandering_configurations(4000, seed)
    targets = arm.forward_many(q)
    for initial in (None, q[0]):
        slow = arm.inverse_many(targets, initial)
        fast = arm.inverse_many_vectorised(targets, initial)
        assert np.max(np.abs(fast - slow)) <= 1e-12


def test_vectorised_ik_raises_like_sample_by_sample(arm: ArmModel) -> None:
    targets = arm.forward_many(_wandering_configurations(50, 1))
    targets[30] = arm.shoulder_position + [0.0, 5.0, 0.0]
    with pytest.raises(UnreachableTargetError) as slow:
        arm.inverse_many(targets)
    with pytest.raises(UnreachableTargetError) as fast:
        arm.inverse_many_vectorised(targets)
    np.testing.assert_array_equal(fast.value.target, slow.value.target)
