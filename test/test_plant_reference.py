"""The plant's per-joint float paths against a plain numpy statement of the same rules.

:class:`ArmPlant`'s grid step, :class:`ReferenceLimiter` and the cached fit of
:class:`ReferenceEstimator` run joint by joint on Python floats, for speed. Here
the same rules are written the straightforward way, vectorised over the joints
with numpy (the estimator refitting at every call), and both are run through
the same command streams: smooth, late, irregular and delayed commands, gaps
(hold and brake), commands far away and beyond the joint limits, a violent
control law, a low voltage limit, tight and infinite limits, a stall passed
over and a restart. Every state, reference, counter and verdict must agree
to 1e-12 (the two do the same float operations in the same order, so today
they agree to the last bit).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from uvm_correction.core.arm.closed_form import ArmModel, default_urdf_path
from uvm_correction.core.drives.actuator import ActuatorParameters
from uvm_correction.core.drives.control import (
    FeedforwardControl,
    ProportionalControl,
    Reference,
    ReferenceEstimator,
    ReferenceLimiter,
)
from uvm_correction.core.drives.plant import ArmPlant, PlantLimits

H = 1e-3
PARAMS = ActuatorParameters()
TOLERANCE = 1e-12
URDF_LIMITS = PlantLimits.from_joint_limits(ArmModel.from_urdf(default_urdf_path(), [0.1, -0.2, 0.6]).limits)
TIGHT_LIMITS = PlantLimits(
    URDF_LIMITS.lower, URDF_LIMITS.upper, np.array([0.3, 0.5, 0.2]), np.array([1, 2, 0.7])
)

FloatArray = np.ndarray


class NumpyEstimator(ReferenceEstimator):
    """:meth:`reference` by ``np.vander`` and ``lstsq`` over the window at each call, evaluated by rows."""

    def reference(self, time: float) -> Reference:
        latest = self._positions[-1]
        if len(self._times) < max(3, self.degree + 1):
            return Reference.hold(latest)
        times = np.array(self._times)
        span = times[-1] - times[0]
        vandermonde = np.vander((times - times[-1]) / span, self.degree + 1, increasing=True)
        coefficients = np.linalg.lstsq(vandermonde, np.stack(list(self._positions)), rcond=None)[0]
        t = float(
            np.clip(time if math.isfinite(time) else times[-1], times[0], times[-1] + self.max_extrapolation)
        )
        coast = max(0.0, t - (times[-1] + self.fit_extrapolation))  # beyond it: the fit's velocity
        t -= coast
        x = (t - times[-1]) / span
        i = np.arange(self.degree + 1)
        position = np.array([x**k for k in i.tolist()]) @ coefficients
        velocity = np.array([k * x ** (k - 1) if k >= 1 else 0.0 for k in i.tolist()]) / span @ coefficients
        second = [k * (k - 1) * x ** (k - 2) if k >= 2 else 0.0 for k in i.tolist()]
        acceleration = np.array(second) / (span * span) @ coefficients
        if coast > 0.0:
            position, acceleration = position + velocity * coast, 0.0 * acceleration
        if not all(np.all(np.isfinite(v)) for v in (position, velocity, acceleration)):
            return Reference.hold(latest)
        return Reference(position, velocity, acceleration)


class NumpyLimiter(ReferenceLimiter):
    """:class:`ReferenceLimiter`'s rules on whole joint vectors (``np.where`` for the per-joint cases)."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.p: FloatArray | None = None
        self.v = np.zeros_like(self.lower)
        self.engaged_joints = np.zeros(self.lower.shape, dtype=bool)

    @property
    def engaged(self) -> FloatArray:
        return self.engaged_joints.copy()

    @property
    def position(self) -> FloatArray | None:
        return None if self.p is None else self.p.copy()

    def reset(self, position: Any = None) -> None:
        self.engaged_joints = np.zeros(self.lower.shape, dtype=bool)
        self.v = np.zeros_like(self.lower)
        self.p = (
            None if position is None else np.clip(np.asarray(position, dtype=float), self.lower, self.upper)
        )

    def stop_point(self) -> FloatArray | None:
        if self.p is None:
            return None
        with np.errstate(invalid="ignore", divide="ignore"):
            travel = np.where(self.v == 0.0, 0.0, self.v * np.abs(self.v) / (2.0 * self.brake))
        result: FloatArray = np.clip(self.p + travel, self.lower, self.upper)
        return result

    def limit(self, reference: Reference) -> Reference:
        lower, upper, vmax, amax, h = self.lower, self.upper, self.velocity, self.acceleration, self.period
        target = np.clip(reference.position, lower, upper)
        clipped = target != reference.position
        target_velocity = np.where(clipped, 0.0, np.clip(reference.velocity, -vmax, vmax))
        target_acceleration = np.where(clipped, 0.0, np.clip(reference.acceleration, -amax, amax))
        if self.p is None:
            self.p, self.v = target.copy(), target_velocity.copy()
            return Reference(target, target_velocity, target_acceleration)
        p, v = self.p, self.v
        stepped = (np.abs(target - p) > self.STEP_FACTOR * vmax * h) | (
            np.abs(target_velocity - v) > self.VELOCITY_STEP_FACTOR * amax * h
        )
        self.engagements += int(np.count_nonzero(stepped & ~self.engaged_joints))
        engaged = self.engaged_joints | stepped
        with np.errstate(invalid="ignore", over="ignore"):
            x = p + target_velocity * h - target
            distance = np.abs(x)
            braking = np.where(distance == 0.0, 0.0, np.sqrt(2.0 * self.brake * distance))
            approach = -np.sign(x) * np.minimum(braking, distance / h)
            wanted = np.clip(target_velocity + approach, -vmax, vmax)
            v_new = v + np.clip(wanted - v, -amax * h, amax * h)
            p_new = np.clip(p + v_new * h, lower, upper)
            a_new = (v_new - v) / h
            reached = (np.abs(p_new - target) <= np.minimum(amax * h, vmax) * h) & (
                np.abs(target_velocity - v) <= amax * h
            )
        follow = engaged & ~reached
        self.engaged_joints = follow
        self.p = np.where(follow, p_new, target)
        self.v = np.where(follow, v_new, target_velocity)
        return Reference(self.p, self.v, np.where(follow, a_new, target_acceleration))


class NumpyPlant(ArmPlant):
    """:class:`ArmPlant` with the numpy estimator, limiter and grid step (the module text, vectorised)."""

    def __init__(self, controller: Any, *, initial_position: Any = None, **kwargs: Any) -> None:
        super().__init__(controller, **kwargs)
        e = self.estimator
        self.estimator = NumpyEstimator(
            e.joints, e.window, e.degree, e.max_extrapolation, e.fit_extrapolation
        )
        lim = self.limits
        self.limiter = NumpyLimiter(lim.lower, lim.upper, lim.velocity, lim.acceleration, self.period)
        if initial_position is not None:
            self._set_initial(initial_position)

    def _step(self) -> None:
        assert self._q is not None
        reference = self._current_reference(self.time)
        k, t1, limit, lim = (
            self.params.gain,
            self.params.time_constant,
            self.params.voltage_limit,
            self.limits,
        )
        u = np.asarray(self.controller.voltage(reference, self._q, self._qd), dtype=float)
        u = np.clip(np.where(np.isfinite(u), u, 0.0), -limit, limit)
        windowed = np.clip(u, -lim.velocity / k, lim.velocity / k)
        windowed = np.clip(
            windowed, (self._qd - lim.acceleration * t1) / k, (self._qd + lim.acceleration * t1) / k
        )
        self.drive_limit_events += int(np.count_nonzero(windowed != u))
        u = np.clip(windowed, -limit, limit)
        q, qd = self.actuator.step(self._q, self._qd, u)
        stopped = (q < lim.lower) | (q > lim.upper)
        q = np.clip(q, lim.lower, lim.upper)
        qd = np.where(stopped, 0.0, qd)
        fast = np.abs(qd) > lim.velocity
        qd = np.clip(qd, -lim.velocity, lim.velocity)
        self.limit_events += int(np.count_nonzero(stopped | fast))
        self._qdd = np.where(stopped, 0.0, (k * u - qd) / t1)
        self._q, self._qd, self._u = q, qd, u
        self._reference = reference
        self._k += 1
        self.steps += 1


class UnrulyControl:
    """A custom law: far beyond the voltage limit, and NaN on one joint every seventh call."""

    def __init__(self) -> None:
        self.calls = 0

    def voltage(self, reference: Reference, position: FloatArray, velocity: FloatArray) -> FloatArray:
        self.calls += 1
        u = 2000.0 * (reference.position - position) - 50.0 * velocity
        if self.calls % 7 == 0:
            u[self.calls % 3] = math.nan
        return u


# --- command streams -----------------------------------------------------------------------------

Event = tuple[float, str, float, Any]
"""(when, what, value, payload): ``cmd`` (stamp, q*), ``adv`` (time, max_steps), ``restart``, ``timeout``."""


def sine(t: float) -> FloatArray:
    return 0.3 * np.sin(1.3 * t + np.array([0.0, 1.0, 2.0])) + 0.2 * np.sin(2.7 * t + 0.4)


def far(t: float) -> FloatArray:
    return np.array([2.5, 4.0, -3.5]) + 0.2 * np.sin(2.0 * t)  # joints 2 and 3 beyond their limits


def square(t: float) -> FloatArray:
    return np.array([1.0, -1.0, 0.5]) * (1.0 if int(t * 2) % 2 else -1.0)


def stream(
    rng: np.random.Generator,
    span: tuple[float, float],
    rate: float,
    q_of_t: Callable[[float], FloatArray],
    latency: float = 0.0,
    stamp_jitter: float = 0.0,
    arrival_jitter: float = 0.0,
) -> list[Event]:
    events = []
    for k in range(round((span[1] - span[0]) * rate)):
        stamp = span[0] + k / rate + rng.uniform(-stamp_jitter, stamp_jitter)
        events.append((stamp + latency + rng.uniform(0.0, arrival_jitter), "cmd", stamp, q_of_t(stamp)))
    return events


def ticks(
    rng: np.random.Generator,
    span: tuple[float, float],
    period: float,
    jitter: float = 0.0,
    max_steps: Any = None,
) -> list[Event]:
    events, t = [], span[0]
    while t < span[1]:
        events.append((t, "adv", t, max_steps))
        t += period + rng.uniform(0.0, jitter)
    return events


def in_time_order(*parts: list[Event]) -> list[Event]:
    return sorted((e for part in parts for e in part), key=lambda e: e[0])


def scenarios() -> Iterator[tuple[str, dict[str, Any], list[Event]]]:
    """(name, ArmPlant keywords with ``controller`` a factory, events)."""
    rng = np.random.default_rng(7)
    low = ActuatorParameters(voltage_limit=6.0)

    def ff(params: ActuatorParameters = PARAMS, bandwidth: float = 20.0) -> Callable[[], Any]:
        return lambda: FeedforwardControl(params, H, bandwidth)

    node_like = in_time_order(
        stream(rng, (0, 1.5), 100, sine, 0.010, 0, 0.003), ticks(rng, (0, 1.5), 0.005, 0.002)
    )
    yield "node, quadratic fit", {"controller": ff(), "limits": URDF_LIMITS}, node_like
    yield (
        "node, cubic fit",
        {
            "controller": ff(),
            "limits": URDF_LIMITS,
            "estimator_degree": 3,
            "initial_position": [0.1, 0.0, 0.0],
        },
        in_time_order(
            stream(rng, (0, 1.5), 100, sine, 0.010, 0, 0.003), ticks(rng, (0, 1.5), 0.01, 0.002, 1000)
        ),
    )
    gaps = in_time_order(
        stream(rng, (0, 0.6), 100, sine, 0.002),
        [(0.8, "cmd", 0.55, sine(0.55))],  # late, from before the hold
        stream(rng, (0.9, 1.8), 100, far, 0.002),
        stream(rng, (2.0, 2.6), 50, sine, stamp_jitter=0.004),
        ticks(rng, (0, 2.6), H),
    )
    yield (
        "gaps and far commands",
        {"controller": ff(), "limits": URDF_LIMITS, "initial_position": np.zeros(3)},
        gaps,
    )
    violent = in_time_order(stream(rng, (0, 1.5), 200, square), ticks(rng, (0, 1.5), 0.003, 0.001))
    yield (
        "violent control law",
        {"controller": lambda: ProportionalControl(1000.0, low), "actuator": low, "limits": URDF_LIMITS},
        violent,
    )
    yield "low voltage limit", {"controller": ff(low, 80.0), "actuator": low, "limits": URDF_LIMITS}, violent
    yield "unruly control law", {"controller": UnrulyControl, "actuator": low, "limits": URDF_LIMITS}, violent
    yield (
        "hard stops",  # a stiff P loop overshoots a reference held on a joint limit
        {
            "controller": lambda: ProportionalControl(100.0),
            "limits": URDF_LIMITS,
            "initial_position": [2, 2.5, -2],
        },
        in_time_order(stream(rng, (0, 1.0), 100, far), ticks(rng, (0, 1.0), H)),
    )
    first = in_time_order(
        stream(rng, (0, 1.0), 100, sine, 0.005),
        ticks(rng, (0, 0.3), 0.005),
        ticks(rng, (1.5, 1.8), 0.005, max_steps=200),  # a stall passed over
        stream(rng, (1.55, 1.8), 100, sine, 0.002),
    )
    second = in_time_order(
        stream(rng, (1.05, 1.6), 100, sine, 0.001),
        ticks(rng, (1.0, 1.6), 0.004, max_steps=200),
        [
            (1.3, "cmd", 1.3, [1.0, math.nan, 0.0]),
            (1.3, "cmd", 1.3, [1.0, 0.0]),
            (1.3, "cmd", 9.0, np.zeros(3)),
            (1.3, "cmd", -5.0, np.zeros(3)),
            (1.4, "timeout", 0.05, None),
        ],
    )
    yield (
        "stall, restart, refusals",
        {"controller": ff(), "limits": URDF_LIMITS, "initial_position": [0.2, 0.1, 0.0]},
        [*first, (0.0, "restart", 1.0, None), *second],
    )
    yield (
        "command delay, irregular stamps",
        {"controller": ff(), "limits": URDF_LIMITS, "command_delay": 0.02},
        in_time_order(
            stream(rng, (0, 1.5), 100, sine, 0.008, 0.002, 0.01), ticks(rng, (0, 1.5), 0.005, 0.003)
        ),
    )
    yield (
        "no limits, window 8",
        {"controller": ff(), "estimator_window": 8, "initial_position": np.zeros(3)},
        in_time_order(
            stream(rng, (0, 1.0), 100, far), stream(rng, (1.3, 1.8), 100, sine), ticks(rng, (0, 1.8), 0.002)
        ),
    )
    yield (
        "tight limits",
        {"controller": ff(), "limits": TIGHT_LIMITS, "initial_position": np.zeros(3)},
        in_time_order(
            stream(rng, (0, 1.5), 100, lambda t: 2.0 * sine(3.0 * t), 0.003), ticks(rng, (0, 1.5), H)
        ),
    )


def observe(plant: ArmPlant, events: list[Event]) -> Iterator[dict[str, Any]]:
    """Drive ``plant`` through ``events``, yielding everything observable after each one."""
    for _, kind, value, payload in events:
        if kind == "cmd":
            yield {"result": plant.command(value, payload)}
            continue
        if kind == "restart":
            plant.restart(value)
        elif kind == "timeout":
            plant.set_command_timeout(value)
        else:
            plant.advance_to(value, max_steps=payload)
        observed: dict[str, Any] = {
            "hold": plant.hold_reason,
            "counts": (plant.steps, plant.skipped_steps, plant.limit_events, plant.drive_limit_events),
            "limiter": (plant.limiter.engagements, plant.limiter.engaged.tolist()),
            "actuator": (plant.actuator.clip_count, plant.actuator.clipped.tolist()),
            "refused": dict(plant.refused),
        }
        if plant.initialized:
            s = plant.state()
            r = s.reference
            observed["time"] = s.time
            observed["values"] = np.concatenate(
                [s.position, s.velocity, s.acceleration, s.voltage, r.position, r.velocity, r.acceleration]
            )
        yield observed


@pytest.mark.parametrize(("name", "kwargs", "events"), [pytest.param(*s, id=s[0]) for s in scenarios()])
def test_plant_equals_the_numpy_statement_of_its_rules(
    name: str, kwargs: dict[str, Any], events: list[Event]
) -> None:
    def build(cls: type[ArmPlant]) -> ArmPlant:
        arguments = dict(kwargs)
        return cls(arguments.pop("controller")(), period=H, **arguments)

    fast, plain = build(ArmPlant), build(NumpyPlant)
    compared = 0
    for a, b in zip(observe(fast, events), observe(plain, events), strict=True):
        if "values" in a:
            np.testing.assert_allclose(
                a.pop("values"), b.pop("values"), rtol=0.0, atol=TOLERANCE, err_msg=name
            )
            compared += 1
        assert a == b, name
    assert compared > 100 and fast.steps > 500
    assert fast.limit_events > 0 or name != "hard stops"


def test_limiter_equals_its_numpy_statement_on_steps_ramps_and_infinite_limits() -> None:
    rng = np.random.default_rng(11)
    inf = math.inf
    cases = [
        ([-1.0, -3.0, -2.0], [1.0, 3.0, 2.0], [0.5, 3.0, 1.0], [2.0, 20.0, 5.0]),
        ([-inf] * 3, [inf] * 3, [inf] * 3, [inf] * 3),
        ([-inf, -1.0, -inf], [inf, 1.0, inf], [1.0, inf, 0.3], [inf, 3.0, 2.0]),
    ]
    for bounds in cases:
        fast, plain = ReferenceLimiter(*bounds, H), NumpyLimiter(*bounds, H)
        for limiter in (fast, plain):
            limiter.reset([0.0, 0.5, -0.5])
        outputs: tuple[list[FloatArray], list[FloatArray]] = ([], [])
        for k in range(1500):
            if k % 250 == 0:
                jump = rng.uniform(-4.0, 4.0, 3)
            t = k * H
            reference = Reference(
                jump + 0.3 * np.sin(2.0 * t + np.arange(3)),
                0.6 * np.cos(2.0 * t + np.arange(3)),
                rng.normal(0, 3, 3),
            )
            for limiter, out in zip((fast, plain), outputs, strict=True):
                r = limiter.limit(reference)
                stop = limiter.stop_point()
                assert stop is not None
                out.append(np.concatenate([r.position, r.velocity, r.acceleration, stop, limiter.engaged]))
        np.testing.assert_allclose(np.array(outputs[0]), np.array(outputs[1]), rtol=0.0, atol=TOLERANCE)
        assert fast.engagements == plain.engagements
        assert fast.engagements > 0 or bounds is cases[1]


@pytest.mark.parametrize(("window", "degree"), [(5, 2), (5, 3), (9, 2), (3, 2)])
def test_cached_fit_equals_a_fit_at_every_call(window: int, degree: int) -> None:
    rng = np.random.default_rng(window * 10 + degree)
    fast = ReferenceEstimator(joints=3, window=window, degree=degree, max_extrapolation=0.05)
    plain = NumpyEstimator(joints=3, window=window, degree=degree, max_extrapolation=0.05)
    t = 0.0
    for k in range(300):
        t += rng.uniform(1e-4, 0.02)
        if k == 150:
            t -= 1.0  # clock went back: both start again
        sample = rng.normal(0.0, 1.0, 3) * (1e300 if k == 200 else 1.0)  # overflowing fits hold
        for estimator in (fast, plain):
            estimator.add(t, sample)
        for when in (t, t - 0.003, t + 0.004, t + 1.0, -math.inf, math.nan):
            a, b = fast.reference(when), plain.reference(when)
            for x, y in (
                (a.position, b.position),
                (a.velocity, b.velocity),
                (a.acceleration, b.acceleration),
            ):
                np.testing.assert_allclose(x, y, rtol=TOLERANCE, atol=TOLERANCE)
