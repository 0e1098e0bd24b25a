"""Control systems and reference estimator: sampled closed loops, tracking accuracy, estimation."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uvm_correction.core.drives.actuator import ActuatorParameters, DiscreteActuator, discretize
from uvm_correction.core.drives.control import (
    Controller,
    FeedforwardControl,
    ProportionalControl,
    Reference,
    ReferenceEstimator,
    ReferenceLimiter,
    critically_damped_gain,
)

PARAMS = ActuatorParameters()
K = PARAMS.gain
T1 = PARAMS.time_constant
H = 1e-3
OFFSETS = np.array([0.0, 0.5, -0.5])


# --- the proportional loop against the continuous closed loop -----------------------------------


def continuous_closed_loop_step(kp: float, t: np.ndarray) -> np.ndarray:
    """Unit step response of q / q* = k kp / (T1 s^2 + s + k kp) from rest."""
    disc = complex(1.0 / T1**2 - 4.0 * K * kp / T1)
    s1 = (-1.0 / T1 + np.sqrt(disc)) / 2.0
    s2 = (-1.0 / T1 - np.sqrt(disc)) / 2.0
    if abs(s1 - s2) < 1e-9:
        s = s1.real
        return 1.0 - (1.0 - s * t) * np.exp(s * t)
    return np.real(1.0 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2))


def sampled_loop_step(kp: float, period: float, duration: float) -> tuple[np.ndarray, np.ndarray]:
    plant = DiscreteActuator(PARAMS, period, joints=1)
    control = ProportionalControl(kp, PARAMS)
    target = Reference.hold([1.0])
    q, w = np.zeros(1), np.zeros(1)
    steps = round(duration / period)
    out = np.empty(steps + 1)
    out[0] = 0.0
    for n in range(steps):
        q, w = plant.step(q, w, control.voltage(target, q, w))
        out[n + 1] = q[0]
    return np.arange(steps + 1) * period, out


def test_critically_damped_gain_is_ten() -> None:
    assert critically_damped_gain(PARAMS) == pytest.approx(10.0, rel=1e-12)
    assert ProportionalControl().gain == pytest.approx(10.0, rel=1e-12)


def rk4_held_input_loop(kp: float, period: float, duration: float, substeps: int) -> np.ndarray:
    """Independent sampled loop: RK4 on the continuous plant, u held over each period."""
    x = np.zeros(2)
    dt = period / substeps
    out = [0.0]

    def f(x: np.ndarray, u: float) -> np.ndarray:
        return np.array([x[1], (-x[1] + K * u) / T1])

    for _ in range(round(duration / period)):
        u = kp * (1.0 - x[0])
        for _ in range(substeps):
            k1 = f(x, u)
            k2 = f(x + dt / 2 * k1, u)
            k3 = f(x + dt / 2 * k2, u)
            k4 = f(x + dt * k3, u)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x[0])
    return np.array(out)


@pytest.mark.parametrize("kp", [10.0, 40.0])
def test_sampled_p_loop_is_the_zoh_loop_exactly(kp: float) -> None:
    period = 5e-3
    _, q = sampled_loop_step(kp, period, 0.5)
    independent = rk4_held_input_loop(kp, period, 0.5, 50)
    assert np.max(np.abs(q - independent)) < 1e-10


@pytest.mark.parametrize("kp", [10.0, 40.0])
def test_sampled_p_loop_converges_to_the_continuous_loop_at_first_order(kp: float) -> None:
    errors = []
    periods = [4e-3, 2e-3, 1e-3, 5e-4]
    for period in periods:
        t, q = sampled_loop_step(kp, period, 1.0)
        errors.append(float(np.max(np.abs(q - continuous_closed_loop_step(kp, t)))))
    for period, error in zip(periods, errors, strict=True):
        # the hold acts as a delay of about h/2: error ~ (h/2) max|q'|
        assert 0.1 * period < error < 5.0 * period
    ratios = [errors[i] / errors[i + 1] for i in range(len(errors) - 1)]
    assert all(1.8 < r < 2.2 for r in ratios), ratios


# --- feedback design --------------------------------------------------------------------------


@pytest.mark.parametrize(("period", "bandwidth"), [(1e-3, 20.0), (1e-3, 40.0), (1e-2, 20.0)])
def test_feedback_places_the_discrete_double_pole(period: float, bandwidth: float) -> None:
    control = FeedforwardControl(PARAMS, period, bandwidth)
    a, b = discretize(PARAMS, period)
    closed = a - np.outer(b, [control.position_gain, control.velocity_gain])
    pole = math.exp(-bandwidth * period)
    assert np.trace(closed) == pytest.approx(2 * pole, abs=1e-12)
    assert np.linalg.det(closed) == pytest.approx(pole * pole, abs=1e-12)


def test_default_gains_are_near_their_continuous_equivalents() -> None:
    control = FeedforwardControl(PARAMS, H)
    # continuous double pole at -20 rad/s: k Kp / T1 = 400, (1 + k Kd) / T1 = 40
    assert control.position_gain == pytest.approx(40.0, rel=0.02)
    assert control.velocity_gain == pytest.approx(2.0, rel=0.02)


@pytest.mark.parametrize("control", [ProportionalControl(40.0), FeedforwardControl(PARAMS, H)])
def test_controllers_respect_the_voltage_limit(control: ProportionalControl | FeedforwardControl) -> None:
    reference = Reference(np.array([10.0, -10.0, 0.0]), np.zeros(3), np.zeros(3))
    u = control.voltage(reference, np.zeros(3), np.zeros(3))
    assert u.tolist() == [48.0, -48.0, 0.0]
    assert control.saturated.tolist() == [True, True, False]


def test_reference_checks_shapes() -> None:
    with pytest.raises(ValueError, match="same shape"):
        Reference(np.zeros(3), np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        Reference(np.array([math.nan]), np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="match"):
        ProportionalControl().voltage(Reference.hold(np.zeros(3)), np.zeros(2), np.zeros(2))


# --- tracking the multi-sine reference --------------------------------------------------------


def multisine(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q = 0.3 * math.sin(1.3 * t) + 0.2 * math.sin(2.7 * t + 0.4)
    v = 0.3 * 1.3 * math.cos(1.3 * t) + 0.2 * 2.7 * math.cos(2.7 * t + 0.4)
    a = -0.3 * 1.3**2 * math.sin(1.3 * t) - 0.2 * 2.7**2 * math.sin(2.7 * t + 0.4)
    one = np.ones(3)
    return OFFSETS + q * one, v * one, a * one


class HoldStartFeedforward(FeedforwardControl):
    """The continuous inverse evaluated at the start of the hold, u*(t_k): the lagging law."""

    def feedforward(self, reference: Reference) -> np.ndarray:
        result: np.ndarray = (reference.velocity + T1 * reference.acceleration) / K
        return result


class DiscreteModelFeedforward(FeedforwardControl):
    """Least-squares u taking the exact discrete model from r(t_k) to the Taylor-predicted r(t_k + h)."""

    def feedforward(self, reference: Reference) -> np.ndarray:
        a, b = discretize(self.params, self.period)
        h = self.period
        q, v, acc = reference.position, reference.velocity, reference.acceleration
        target = np.stack([q + h * v + h * h / 2 * acc, v + h * acc])
        defect = target - a @ np.stack([q, v])
        result: np.ndarray = (b @ defect) / (b @ b)
        return result


def track(control: Controller, estimated: bool, duration: float = 10.0) -> float:
    """Max |q - q*| over the ticks of a run started from the reference's initial state."""
    plant = DiscreteActuator(PARAMS, H, joints=3)
    q0, v0, _ = multisine(0.0)
    q, w = q0.copy(), v0.copy()
    estimator = ReferenceEstimator(joints=3)
    if estimated:  # the stream was running before t = 0
        for n in range(-estimator.window + 1, 0):
            estimator.add(n * H, multisine(n * H)[0])
    worst = 0.0
    for n in range(round(duration / H)):
        t = n * H
        if estimated:
            estimator.add(t, multisine(t)[0])
            reference = estimator.reference(t)
        else:
            reference = Reference(*multisine(t))
        q, w = plant.step(q, w, control.voltage(reference, q, w))
        worst = max(worst, float(np.max(np.abs(q - multisine(t + H)[0]))))
    assert plant.clip_count == 0
    return worst


BEST_EXACT_BOUND = 1e-5  # [rad]: 0.01 mm on a 1 m lever
BEST_ESTIMATED_BOUND = 5e-5  # [rad]


@pytest.fixture(scope="module")
def tracking() -> dict[str, float]:
    results = {}
    makers: list[tuple[str, Callable[[], Controller]]] = [
        ("p10", lambda: ProportionalControl(10.0)),
        ("p40", lambda: ProportionalControl(40.0)),
        ("best", lambda: FeedforwardControl(PARAMS, H)),
    ]
    for name, make in makers:
        results[name] = track(make(), estimated=False)
        results[name + "_est"] = track(make(), estimated=True)
    return results


def test_best_cs_tracks_within_bound(tracking: dict[str, float]) -> None:
    assert tracking["best"] <= BEST_EXACT_BOUND
    assert tracking["best_est"] <= BEST_ESTIMATED_BOUND


def test_baseline_does_not_meet_the_bounds(tracking: dict[str, float]) -> None:
    for name in ("p10", "p40", "p10_est", "p40_est"):
        assert tracking[name] > 100 * BEST_ESTIMATED_BOUND, (name, tracking[name])
    # the lag q*'/(k kp) of a P loop: max|q*'| = 0.93 rad/s
    assert tracking["p10"] > 0.1
    assert tracking["p40"] > 0.02


def test_mid_interval_feedforward_beats_the_alternatives() -> None:
    best = track(FeedforwardControl(PARAMS, H), estimated=False, duration=4.0)
    start = track(HoldStartFeedforward(PARAMS, H), estimated=False, duration=4.0)
    discrete = track(DiscreteModelFeedforward(PARAMS, H), estimated=False, duration=4.0)
    assert start > 5 * best
    assert best <= discrete * 1.01


# --- reference estimator ----------------------------------------------------------------------


def quadratic(c: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return c[0] + c[1] * t + c[2] * t * t, c[1] + 2 * c[2] * t, 2 * c[2]


def test_estimator_is_exact_for_quadratics_at_irregular_times() -> None:
    rng = np.random.default_rng(1)
    c = rng.normal(size=(3, 2))
    estimator = ReferenceEstimator(joints=2, window=5)
    times = 3.0 + np.cumsum(rng.uniform(1e-4, 3e-3, size=9))
    for t in times:
        estimator.add(float(t), quadratic(c, float(t))[0])
    for t in [times[-1], times[-2] - 1e-4, times[-1] + 0.01]:
        ref = estimator.reference(float(t))
        q, v, a = quadratic(c, float(t))
        assert np.allclose(ref.position, q, atol=1e-10)
        assert np.allclose(ref.velocity, v, atol=1e-7)
        assert np.allclose(ref.acceleration, a, atol=1e-4)


def test_cubic_estimator_is_exact_for_cubics() -> None:
    estimator = ReferenceEstimator(joints=1, window=6, degree=3)
    for n in range(10):
        t = 0.002 * n + 0.0003 * (n % 3)
        estimator.add(t, [t**3 - t])
    t = 0.02
    ref = estimator.reference(t)
    assert ref.position[0] == pytest.approx(t**3 - t, abs=1e-12)
    assert ref.velocity[0] == pytest.approx(3 * t * t - 1, abs=1e-9)
    assert ref.acceleration[0] == pytest.approx(6 * t, abs=1e-5)


def test_estimator_with_few_samples_holds_with_zero_derivatives() -> None:
    estimator = ReferenceEstimator(joints=3)
    with pytest.raises(LookupError):
        estimator.reference(0.0)
    estimator.add(0.0, [1.0, 2.0, 3.0])
    estimator.add(0.1, [2.0, 3.0, 4.0])
    ref = estimator.reference(0.2)
    assert ref.position.tolist() == [2.0, 3.0, 4.0]
    assert not ref.velocity.any() and not ref.acceleration.any()


def test_estimator_resets_and_handles_repeated_or_backward_times() -> None:
    estimator = ReferenceEstimator(joints=1)
    for n in range(5):
        estimator.add(0.01 * n, [float(n)])
    estimator.add(0.04, [10.0])  # same time: replaces
    assert len(estimator) == 5
    assert estimator.reference(0.04).position[0] != 4.0
    estimator.add(0.0, [7.0])  # clock went back: start again
    assert len(estimator) == 1
    assert estimator.reference(0.0).position.tolist() == [7.0]
    estimator.reset()
    assert len(estimator) == 0
    with pytest.raises(ValueError, match="finite"):
        estimator.add(0.0, [math.inf])
    with pytest.raises(ValueError, match="shape"):
        estimator.add(0.0, [1.0, 2.0])


def test_estimator_extrapolates_only_a_little() -> None:
    estimator = ReferenceEstimator(joints=1, max_extrapolation=0.05)
    for n in range(5):
        t = 0.01 * n
        estimator.add(t, [t * t])
    far = estimator.reference(100.0)
    edge = estimator.reference(0.04 + 0.05)
    assert far.position[0] == pytest.approx(edge.position[0])
    assert edge.position[0] == pytest.approx(0.09**2)


def test_estimator_coasts_at_the_fits_velocity_beyond_fit_extrapolation() -> None:
    """q* = t^3 fitted exactly by a cubic; 0.02 s past the newest sample it goes on straight."""
    estimator = ReferenceEstimator(joints=1, degree=3, max_extrapolation=0.2, fit_extrapolation=0.02)
    for n in range(5):
        estimator.add(0.01 * n, [(0.01 * n) ** 3])
    edge, later = estimator.reference(0.06), estimator.reference(0.16)
    assert edge.position[0] == pytest.approx(0.06**3) and edge.velocity[0] == pytest.approx(3 * 0.06**2)
    assert later.velocity[0] == pytest.approx(edge.velocity[0])
    assert later.position[0] == pytest.approx(0.06**3 + 3 * 0.06**2 * 0.1)  # not 0.16^3 = 4.1e-3
    assert later.acceleration[0] == 0.0
    assert estimator.reference(1.0).position[0] == pytest.approx(0.06**3 + 3 * 0.06**2 * 0.18)


@settings(max_examples=60, deadline=None)
@given(
    gaps=st.lists(st.floats(1e-6, 1.0), min_size=3, max_size=12),
    coefficients=st.tuples(st.floats(-10, 10), st.floats(-10, 10), st.floats(-10, 10)),
    start=st.floats(-1e3, 1e3),
)
def test_estimator_never_nan_and_exact_for_quadratics(
    gaps: list[float], coefficients: tuple[float, float, float], start: float
) -> None:
    c0, c1, c2 = coefficients
    estimator = ReferenceEstimator(joints=1, window=5)
    times = start + np.cumsum(gaps)
    origin = float(times[0])
    for t in times:
        s = float(t) - origin
        estimator.add(float(t), [c0 + c1 * s + c2 * s * s])
    t = float(times[-1])
    ref = estimator.reference(t)
    assert all(np.all(np.isfinite(x)) for x in (ref.position, ref.velocity, ref.acceleration))
    s = t - origin
    scale = 1.0 + abs(c0) + abs(c1) * (1 + s) + abs(c2) * (1 + s) ** 2
    span = float(times[-1] - times[-5 if len(times) >= 5 else 0])
    assert ref.position[0] == pytest.approx(c0 + c1 * s + c2 * s * s, abs=1e-6 * scale)
    assert ref.velocity[0] == pytest.approx(c1 + 2 * c2 * s, abs=1e-6 * scale / span)
    assert ref.acceleration[0] == pytest.approx(2 * c2, abs=1e-6 * scale / span**2)


# --- the reference limiter ---------------------------------------------------------------------

VMAX, AMAX = 3.0, 20.0


def limiter(lower: float = -3.0, upper: float = 3.0) -> ReferenceLimiter:
    return ReferenceLimiter([lower] * 3, [upper] * 3, [VMAX] * 3, [AMAX] * 3, H)


def run_limiter(
    lim: ReferenceLimiter, reference: Callable[[float], Reference], steps: int
) -> list[Reference]:
    return [lim.limit(reference(k * H)) for k in range(steps)]


def check_within_limits(out: list[Reference], start: np.ndarray) -> None:
    """Positions step at most VMAX h, velocities change at most AMAX h, and both match the outputs."""
    positions = np.array([start, *[r.position for r in out]])
    velocities = np.array([np.zeros(3), *[r.velocity for r in out]])
    assert np.max(np.abs(np.diff(positions, axis=0))) <= VMAX * H * (1 + 1e-9)
    assert np.max(np.abs(velocities)) <= VMAX * (1 + 1e-12)
    assert np.max(np.abs(np.diff(velocities, axis=0))) <= AMAX * H * (1 + 1e-9)
    assert max(float(np.max(np.abs(r.acceleration))) for r in out) <= AMAX * (1 + 1e-9)


def smooth(t: float) -> Reference:
    w = np.array([1.3, 2.1, 0.7])
    return Reference(0.4 * np.sin(w * t), 0.4 * w * np.cos(w * t), -0.4 * w * w * np.sin(w * t))


def test_limiter_passes_a_feasible_reference_through_unchanged() -> None:
    lim = limiter()
    for k in range(1000):
        expected = smooth(k * H)
        out = lim.limit(expected)
        np.testing.assert_array_equal(out.position, expected.position)
        np.testing.assert_array_equal(out.velocity, expected.velocity)
        np.testing.assert_array_equal(out.acceleration, expected.acceleration)
    assert lim.engagements == 0


def test_limiter_leads_a_step_within_the_limits_without_overshoot() -> None:
    lim = limiter()
    start = np.zeros(3)
    lim.reset(start)
    target = np.array([1.0, -0.5, 0.002])  # the last one is within one step: passed through
    out = run_limiter(lim, lambda t: Reference.hold(target), 1500)
    check_within_limits(out, start)
    positions = np.array([r.position for r in out])
    assert np.all(np.diff(positions[:, 0]) >= 0.0) and np.all(positions[:, 0] <= 1.0)  # no overshoot
    assert np.all(np.diff(positions[:, 1]) <= 0.0) and np.all(positions[:, 1] >= -0.5)
    np.testing.assert_array_equal(out[-1].position, target)
    assert not np.any(lim.engaged)
    assert lim.engagements == 2
    # Rest to rest over 1 rad: accelerating at AMAX, braking at AMAX / 2, at most VMAX.
    arrival = next(k for k, r in enumerate(out) if r.position[0] == 1.0) * H
    assert 0.55 < arrival < 0.75


def test_limiter_catches_a_moving_reference_then_follows_it_exactly() -> None:
    lim = limiter(-10.0, 10.0)
    lim.reset(np.zeros(3))

    def ramp(t: float) -> Reference:
        return Reference(np.array([1.0, 1.0, 1.0]) + 0.5 * t, np.full(3, 0.5), np.zeros(3))

    out = run_limiter(lim, ramp, 1000)
    check_within_limits(out, np.zeros(3))
    caught = next(k for k, r in enumerate(out) if np.array_equal(r.position, ramp(k * H).position))
    assert caught * H < 0.8
    for k in range(caught, 1000):
        np.testing.assert_array_equal(out[k].position, ramp(k * H).position)


def test_limiter_stops_at_a_position_limit() -> None:
    lim = limiter(-1.0, 1.0)
    lim.reset(np.zeros(3))
    out = run_limiter(lim, lambda t: Reference.hold([5.0, -5.0, 0.0]), 1500)
    check_within_limits(out, np.zeros(3))
    assert all(np.all(np.abs(r.position) <= 1.0) for r in out)
    np.testing.assert_array_equal(out[-1].position, [1.0, -1.0, 0.0])
    np.testing.assert_array_equal(out[-1].velocity, np.zeros(3))


def test_limiter_stop_point_is_where_braking_ends() -> None:
    lim = limiter(-10.0, 10.0)
    lim.reset(np.zeros(3))
    run_limiter(lim, lambda t: Reference(np.full(3, 2.0 * t), np.full(3, 2.0), np.zeros(3)), 300)
    stop = lim.stop_point()
    assert stop is not None
    brake = ReferenceLimiter.BRAKE_FRACTION * AMAX
    assert lim.position is not None
    np.testing.assert_allclose(stop, lim.position + 2.0**2 / (2 * brake))
    out = run_limiter(lim, lambda t: Reference.hold(stop), 1000)
    positions = np.array([r.position[0] for r in out])
    assert np.all(np.diff(positions) >= 0.0)  # brakes forward onto it, never turns back
    assert positions[-1] == stop[0]
    assert np.max(np.abs(np.diff([2.0, *[r.velocity[0] for r in out]]))) <= AMAX * H * (1 + 1e-9)


def test_limiter_with_infinite_limits_never_engages_nor_returns_nan() -> None:
    inf = np.full(3, math.inf)
    lim = ReferenceLimiter(-inf, inf, inf, inf, H)
    lim.reset(np.zeros(3))
    jump = Reference(np.array([100.0, -100.0, 0.0]), np.array([50.0, 0.0, 0.0]), np.zeros(3))
    out = lim.limit(jump)
    np.testing.assert_array_equal(out.position, jump.position)
    np.testing.assert_array_equal(out.velocity, jump.velocity)
    assert lim.engagements == 0
    only_speed = ReferenceLimiter(-inf, inf, np.ones(3), inf, H)
    only_speed.reset(np.zeros(3))
    out = only_speed.limit(jump)
    assert np.all(np.isfinite(out.position)) and np.max(np.abs(out.position)) <= H * (1 + 1e-12)


def test_limiter_refuses_bad_limits() -> None:
    with pytest.raises(ValueError):
        ReferenceLimiter([0.0], [1.0], [0.0], [1.0], H)
    with pytest.raises(ValueError):
        ReferenceLimiter([1.0], [0.0], [1.0], [1.0], H)
    with pytest.raises(ValueError):
        ReferenceLimiter([0.0, 0.0], [1.0], [1.0], [1.0], H)
