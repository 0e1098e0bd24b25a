"""Joint control systems (CS) closing the loop around the actuator W(s) = k / ((T1 s + 1) s).

Every controller maps the joint reference ``(q*, q*', q*'')`` at the current tick
and the measured joint state ``(q, q')`` to the motor voltage, which is held
constant until the next tick (zero-order hold, period ``h``). They share the
:class:`Controller` protocol so the simulator and the plant node can swap them.

:class:`ProportionalControl` - the baseline, ``u = kp (q* - q)``.
    The continuous closed loop is ``T1 s^2 + s + k kp``; ``kp = 1 / (4 k T1)``
    (10 V/rad for the default motor) makes it critically damped with a double
    pole at ``-1 / (2 T1)`` (-10 rad/s). A ramp ``q*`` is followed with the
    constant lag ``q*' / (k kp)``, which is why this loop is far too inaccurate.

:class:`FeedforwardControl` - the project's CS: model inverse plus state feedback::

    u = [q*' + (T1 + h/2) q*''] / k  +  Kp (q* - q) + Kd (q*' - q')

    Feedforward: the continuous model inverse ``u* = (q*' + T1 q*'') / k``
    evaluated at the middle of the hold interval, ``t_k + h/2``, predicted to
    first order from the reference's derivatives (``q*'(t_k + h/2) = q*' +
    h/2 q*''``; the jerk is not available, so ``q*''`` is held). A constant
    voltage over ``[t_k, t_k + h]`` equal to the interval's mid value matches
    the mean of the ideal input; evaluating ``u*`` at ``t_k`` instead is half a
    period late, which leaves an acceleration error ``k / T1 * h/2 * du*/dt``.
    Measured (3 joints, q* = 0.3 sin 1.3t + 0.2 sin(2.7t + 0.4), 10 s, h = 1 ms,
    default gains): max |q - q*| = 4.9e-5 rad with ``u*(t_k)``, 5.7e-6 rad with
    the mid-interval law, 5.7e-6 rad with an input chosen by least squares so
    that the exact discrete model goes from the reference state at ``t_k`` to
    the Taylor-predicted one at ``t_k + h``; the mid-interval law is as good
    and simpler, so it is the one kept. What is left is the missing jerk term
    ``T1 h/2 q*''' / k``.

    Feedback: ``K = [Kp, Kd]`` places both poles of the exact discrete closed
    loop ``A - B K`` at ``z = exp(-bandwidth h)`` (Ackermann), i.e. a critically
    damped loop of natural frequency ``bandwidth``. The default 20 rad/s is the
    motor's own pole ``1 / T1``: continuous-equivalent gains Kp = 40 V/rad,
    Kd = 2 V s/rad (39.6 and 1.98 at h = 1 ms), so a 0.1 rad disturbance asks
    for about 4 V, far inside the 48 V limit, and the loop does not amplify
    measurement noise beyond the motor's bandwidth. A higher bandwidth lowers
    the residual error roughly in proportion (40 rad/s: 1.5e-6 rad) at the price
    of noise and delay sensitivity.

All controllers clip the voltage to ``+-voltage_limit``; the loops have no
integrator, so clipping needs no anti-windup.

:class:`ReferenceEstimator` turns a stream of ``(time, q*)`` samples into a
:class:`Reference` by a least-squares polynomial fit over the last samples.

:class:`ReferenceLimiter` keeps a reference that steps (a command stream
resuming elsewhere after a hold, a command beyond a joint limit) within the
joints' position, velocity and acceleration limits, and passes a smooth one
through unchanged.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.drives.actuator import ActuatorParameters, discretize, given_joints, joint_array

FloatArray = NDArray[np.float64]


def _all_finite(*vectors: FloatArray) -> bool:
    """Whether every element of the joint vectors is finite.

    On Python floats: for a handful of elements several times cheaper than ``np.isfinite(...).all()``.
    """
    return all(map(math.isfinite, [v for vector in vectors for v in vector.tolist()]))


def _as_vector(name: str, value: ArrayLike) -> FloatArray:
    """A finite (n,) float copy of ``value`` (a scalar gives (1,)); else ``ValueError`` naming ``name``."""
    array = np.array(value, dtype=float)
    if array.ndim == 0:
        array = array.reshape(1)
    if array.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {array.shape}")
    if not _all_finite(array):
        raise ValueError(f"{name} must be finite, got {array}")
    return array


def clamp(value: float, lower: float, upper: float) -> float:
    """``value`` clipped to ``[lower, upper]`` (``lower <= upper``), as ``np.clip`` does, for one float.

    For the per-joint loops: several times cheaper than ``min(max(...))``.
    """
    return lower if value < lower else upper if value > upper else value


@dataclass(frozen=True, eq=False)
class Reference:
    """Joint reference at one tick: ``q*`` [rad], ``q*'`` [rad/s], ``q*''`` [rad/s^2], each (n,)."""

    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray

    def __post_init__(self) -> None:
        position = _as_vector("position", self.position)
        velocity = _as_vector("velocity", self.velocity)
        acceleration = _as_vector("acceleration", self.acceleration)
        if not (position.shape == velocity.shape == acceleration.shape):
            raise ValueError(
                "Reference position, velocity and acceleration must have the same shape, got "
                f"{position.shape}, {velocity.shape}, {acceleration.shape}"
            )
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "velocity", velocity)
        object.__setattr__(self, "acceleration", acceleration)

    @classmethod
    def hold(cls, position: ArrayLike) -> Reference:
        """Stand still at ``position``."""
        q = _as_vector("position", position)
        return cls._unchecked(q, np.zeros_like(q), np.zeros_like(q))

    @classmethod
    def _unchecked(cls, position: FloatArray, velocity: FloatArray, acceleration: FloatArray) -> Reference:
        """Without the checks and copies of ``__init__``: for this module's per-tick paths.

        The caller guarantees three finite float (n,) arrays that nothing else will modify.
        """
        reference = object.__new__(cls)
        object.__setattr__(reference, "position", position)
        object.__setattr__(reference, "velocity", velocity)
        object.__setattr__(reference, "acceleration", acceleration)
        return reference


class Controller(Protocol):
    """A joint control system: reference and measured state in, motor voltage [V] out."""

    def voltage(self, reference: Reference, position: np.ndarray, velocity: np.ndarray) -> np.ndarray: ...


def _state(reference: Reference, position: ArrayLike, velocity: ArrayLike) -> tuple[FloatArray, FloatArray]:
    q = _as_vector("position", position)
    w = _as_vector("velocity", velocity)
    if q.shape != reference.position.shape or w.shape != reference.position.shape:
        raise ValueError(
            f"state shapes {q.shape}, {w.shape} do not match the reference {reference.position.shape}"
        )
    return q, w


def _clip(u: FloatArray, limit: float | FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
    saturated = np.abs(u) > limit
    return np.minimum(np.maximum(u, -limit), limit), saturated  # np.clip, without its dispatch cost


def critically_damped_gain(params: ActuatorParameters) -> float:
    """``kp = 1 / (4 k T1)`` [V/rad]: the P gain making ``T1 s^2 + s + k kp`` critically damped."""
    return 1.0 / (4.0 * params.gain * params.time_constant)


class ProportionalControl:
    """Baseline CS ``u = kp (q* - q)``, clipped to the voltage limit.

    ``gain=None`` takes :func:`critically_damped_gain` (10 V/rad for the default
    motor); 40 V/rad gives ``s^2 + 20 s + 400`` (damping 0.5). ``saturated``
    tells, per joint, whether the last call clipped.
    """

    def __init__(
        self,
        gain: float | None = None,
        params: ActuatorParameters | Sequence[ActuatorParameters] | None = None,
    ) -> None:
        joints = given_joints(params)
        self.params = joints[0]
        """The first joint's parameters (every joint's when they share one set)."""
        if gain is not None and not (math.isfinite(gain) and gain > 0.0):
            raise ValueError(f"gain must be finite and > 0, got {gain!r}")
        if len(set(joints)) == 1:
            self.gain: float | FloatArray = (
                critically_damped_gain(self.params) if gain is None else float(gain)
            )
            self.limit: float | FloatArray = self.params.voltage_limit
        else:  # one value per joint (the vector's length is the number of joints)
            self.gain = np.array([critically_damped_gain(p) for p in joints]) if gain is None else float(gain)
            self.limit = joint_array(joints, "voltage_limit")
        self.saturated: NDArray[np.bool_] = np.zeros(0, dtype=bool)

    def voltage(self, reference: Reference, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        q, _ = _state(reference, position, velocity)
        u = self.gain * (reference.position - q)
        u, self.saturated = _clip(u, self.limit)
        return u


def place_double_pole(a: FloatArray, b: FloatArray, pole: float) -> FloatArray:
    """State feedback ``K`` (2,) giving ``a - b K`` the double eigenvalue ``pole`` (Ackermann)."""
    controllability = np.column_stack([b, a @ b])
    if abs(np.linalg.det(controllability)) < 1e-300:
        raise ValueError("the pair (A, B) is not controllable")
    characteristic = a @ a - 2.0 * pole * a + pole * pole * np.eye(2)
    gains: FloatArray = np.linalg.solve(controllability, np.eye(2))[1] @ characteristic
    return gains


class FeedforwardControl:
    """Mid-interval model-inverse feedforward plus discrete state feedback (see the module text).

    ``u = [q*' + (T1 + h/2) q*''] / k + Kp (q* - q) + Kd (q*' - q')``, clipped to
    the voltage limit; ``Kp, Kd`` place both poles of the exact discrete loop at
    ``exp(-bandwidth * period)``. ``saturated`` tells, per joint, whether the
    last call clipped.
    """

    def __init__(
        self,
        params: ActuatorParameters | Sequence[ActuatorParameters] | None = None,
        period: float = 1e-3,
        bandwidth: float = 20.0,
    ) -> None:
        joints = given_joints(params)
        self.params = joints[0]
        """The first joint's parameters (every joint's when they share one set)."""
        if not (math.isfinite(bandwidth) and bandwidth > 0.0):
            raise ValueError(f"bandwidth must be finite and > 0, got {bandwidth!r}")
        self.period = float(period)
        self.bandwidth = float(bandwidth)
        self.pole = math.exp(-self.bandwidth * self.period)
        gains = [place_double_pole(*discretize(p, self.period), self.pole) for p in joints]
        if len(set(joints)) == 1:
            # Floats: the arithmetic (and so every result) of a single motor model is kept exactly.
            self.position_gain: float | FloatArray = float(gains[0][0])
            self.velocity_gain: float | FloatArray = float(gains[0][1])
            self.feedforward_acceleration_gain: float | FloatArray = (
                self.params.time_constant + 0.5 * self.period
            )
            self.motor_gain: float | FloatArray = self.params.gain
            self.limit: float | FloatArray = self.params.voltage_limit
        else:  # one value per joint
            self.position_gain = np.array([float(g[0]) for g in gains])
            self.velocity_gain = np.array([float(g[1]) for g in gains])
            self.feedforward_acceleration_gain = joint_array(joints, "time_constant") + 0.5 * self.period
            self.motor_gain = joint_array(joints, "gain")
            self.limit = joint_array(joints, "voltage_limit")
        self.saturated: NDArray[np.bool_] = np.zeros(0, dtype=bool)

    def feedforward(self, reference: Reference) -> FloatArray:
        """The model-inverse voltage alone [V] (not clipped)."""
        result: FloatArray = (
            reference.velocity + self.feedforward_acceleration_gain * reference.acceleration
        ) / self.motor_gain
        return result

    def voltage(self, reference: Reference, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        q, w = _state(reference, position, velocity)
        u = (
            self.feedforward(reference)
            + self.position_gain * (reference.position - q)
            + self.velocity_gain * (reference.velocity - w)
        )
        u, self.saturated = _clip(u, self.limit)
        return u


@dataclass
class ReferenceEstimator:
    """``q*'`` and ``q*''`` from a stream of ``(time, q*)`` samples.

    Method: a least-squares polynomial of ``degree`` (2 by default, so exact for
    quadratics) through the last ``window`` samples, in the time variable
    ``(t - t_last) / span`` so the fit is well conditioned for any sample
    spacing; sample times may be irregular. :meth:`reference` evaluates the fit
    and its two derivatives at the requested time, clamped to
    ``[t_first, t_last + max_extrapolation]`` of the window (a little
    extrapolation forward is allowed, never far). Past ``t_last +
    fit_extrapolation`` (if that is shorter) the reference coasts at the fit's
    velocity there, without acceleration: a polynomial's higher terms, fitted
    over a window of some tens of ms, grow fast and wrong beyond it (a cubic
    over 40 ms of commands, taken 0.2 s ahead, swung a joint by 0.5 rad).

    The fit's derivatives refer to the middle of the window, so they lag: with
    5 samples at 1 ms a quadratic's acceleration is about 2 ms late. On the
    multi-sine test of :class:`FeedforwardControl` (clean samples at 1 ms) this
    raises the max tracking error from 5.7e-6 rad (exact derivatives) to
    2.9e-5 rad; a cubic (``degree=3``) brings it back to 5.7e-6 rad on clean
    samples but amplifies sample noise more. With fewer than ``degree + 1``
    samples (and always with fewer than 3) the reference is the latest sample
    with zero derivatives.

    A sample at the latest time replaces it; a sample older than the latest
    means the clock went back (a restarted simulation) and resets the window to
    that sample. Non-finite samples are refused with ``ValueError``, so the
    output is never NaN. :meth:`reference` before any sample raises
    ``LookupError``.
    """

    joints: int
    window: int = 5
    degree: int = 2
    max_extrapolation: float = 0.05
    fit_extrapolation: float = math.inf
    _times: deque[float] = field(init=False, repr=False)
    _positions: deque[FloatArray] = field(init=False, repr=False)
    _fit: tuple[float, float, float, FloatArray] | None = field(init=False, repr=False, default=None)
    """(t_first, t_last, span, coefficients) of the window's fit; None until needed after a change.

    The fit changes only when a sample arrives (every 10 ms in the graph) while it is
    evaluated at every control tick (1 ms), so it is kept between samples."""

    def __post_init__(self) -> None:
        if self.joints < 1:
            raise ValueError(f"joints must be >= 1, got {self.joints}")
        if self.degree not in (2, 3):
            raise ValueError(f"degree must be 2 or 3, got {self.degree}")
        if self.window < self.degree + 1:
            raise ValueError(f"window must be >= degree + 1 = {self.degree + 1}, got {self.window}")
        if not (math.isfinite(self.max_extrapolation) and self.max_extrapolation >= 0.0):
            raise ValueError(f"max_extrapolation must be finite and >= 0, got {self.max_extrapolation!r}")
        if not self.fit_extrapolation >= 0.0:
            raise ValueError(f"fit_extrapolation must be >= 0, got {self.fit_extrapolation!r}")
        self._times = deque(maxlen=self.window)
        self._positions = deque(maxlen=self.window)

    def __len__(self) -> int:
        return len(self._times)

    def reset(self) -> None:
        """Forget every sample."""
        self._times.clear()
        self._positions.clear()
        self._fit = None

    def add(self, time: float, position: ArrayLike) -> None:
        """Add the sample ``q*(time)`` (shape (joints,))."""
        t = float(time)
        if not math.isfinite(t):
            raise ValueError(f"sample time must be finite, got {time!r}")
        q = _as_vector("position", position)
        if q.shape != (self.joints,):
            raise ValueError(f"position must have shape ({self.joints},), got {q.shape}")
        self._fit = None
        if self._times and t <= self._times[-1]:
            if t == self._times[-1]:
                self._positions[-1] = q
                return
            self.reset()
        self._times.append(t)
        self._positions.append(q)

    def reference(self, time: float) -> Reference:
        """The estimated reference at ``time`` (clamped to the window, see the class text)."""
        if not self._times:
            raise LookupError("ReferenceEstimator has no samples yet")
        latest = self._positions[-1]
        if len(self._times) < max(3, self.degree + 1):
            return Reference.hold(latest)
        fit = self._fit if self._fit is not None else self._fitted()
        t_first, t_last, span, coefficients = fit
        t = float(time) if math.isfinite(time) else t_last
        t = clamp(t, t_first, t_last + self.max_extrapolation)
        coast = t - (t_last + self.fit_extrapolation)
        if coast > 0.0:
            t -= coast
        x = (t - t_last) / span
        degrees = range(self.degree + 1)
        # Row by row: one matrix product would cost less but round differently in the last bit.
        position = np.array([x**i for i in degrees]) @ coefficients
        velocity = np.array([i * x ** (i - 1) / span if i >= 1 else 0.0 for i in degrees]) @ coefficients
        acceleration = (
            np.array([i * (i - 1) * x ** (i - 2) / (span * span) if i >= 2 else 0.0 for i in degrees])
            @ coefficients
        )
        if coast > 0.0:
            position, acceleration = position + velocity * coast, np.zeros_like(acceleration)
        if not _all_finite(position, velocity, acceleration):
            return Reference.hold(latest)
        return Reference._unchecked(position, velocity, acceleration)

    def _fitted(self) -> tuple[float, float, float, FloatArray]:
        """Fit the window (see :attr:`_fit`) and keep the fit until the next sample."""
        times = list(self._times)
        t_first, t_last = times[0], times[-1]
        span = t_last - t_first
        rows = []
        for t in times:
            x = (t - t_last) / span
            row, power = [1.0], 1.0
            for _ in range(self.degree):
                power *= x
                row.append(power)
            rows.append(row)
        fitted, *_ = np.linalg.lstsq(np.array(rows), np.array(self._positions), rcond=None)
        self._fit = (t_first, t_last, span, np.asarray(fitted, dtype=float))
        return self._fit

    UNIFORM_TOLERANCE = 1e-9
    """Relative spread of the sample steps below which :meth:`reference_series` uses a fixed filter."""

    def reference_series(
        self, times: ArrayLike, positions: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(q*, q*', q*'')`` (each (N, joints)) as a fresh estimator gives them sample by sample.

        Row k is what :meth:`reference` returns at ``times[k]`` right after
        :meth:`add` of sample k, starting from an empty window; this estimator
        is neither used nor changed. With (to rounding) uniformly spaced
        samples the least-squares fit over a full window is a fixed linear
        filter of the window's samples, so all those rows are one sliding
        product; the first rows, and irregular samples, are streamed.
        """
        t = np.asarray(times, dtype=float).reshape(-1)
        q = np.asarray(positions, dtype=float).reshape(t.size, self.joints)
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
            raise ValueError("sample times and positions must be finite")
        steps = np.diff(t)
        uniform = steps.size >= self.window and bool(
            np.all(steps > 0.0) and np.ptp(steps) <= self.UNIFORM_TOLERANCE * float(np.mean(steps))
        )
        head = t.size if not uniform else self.window - 1
        position, velocity, acceleration = (np.empty((t.size, self.joints)) for _ in range(3))
        streamed = ReferenceEstimator(self.joints, self.window, self.degree, self.max_extrapolation)
        for k in range(head):
            streamed.add(float(t[k]), q[k])
            reference = streamed.reference(float(t[k]))
            position[k], velocity[k], acceleration[k] = (
                reference.position,
                reference.velocity,
                reference.acceleration,
            )
        if uniform:
            span = (self.window - 1) * float(np.mean(steps))
            weights = self._window_filter()
            windows = np.lib.stride_tricks.sliding_window_view(q, self.window, axis=0)
            coefficients = windows @ weights.T  # (N - window + 1, joints, degree + 1)
            position[head:] = coefficients[..., 0]
            velocity[head:] = coefficients[..., 1] / span
            acceleration[head:] = 2.0 * coefficients[..., 2] / (span * span)
        return position, velocity, acceleration

    def _window_filter(self) -> FloatArray:
        """(degree + 1, window): the least-squares coefficients' weights for equally spaced samples."""
        tau = np.arange(1 - self.window, 1, dtype=float) / (self.window - 1)
        vandermonde = np.vander(tau, self.degree + 1, increasing=True)
        weights, *_ = np.linalg.lstsq(vandermonde, np.eye(self.window), rcond=None)
        result: FloatArray = np.asarray(weights, dtype=float)
        return result


class ReferenceLimiter:
    """Leads a stepping reference back within position, velocity and acceleration limits.

    Why: a reference that jumps (commands returning after a hold, far from
    where the arm stopped) would ask the loop for an unbounded speed; the
    joints must instead move there within their limits.

    Each call of :meth:`limit` is one step of ``period`` [s]. A joint passes
    through unchanged (velocity and acceleration clipped to their limits) while
    its reference moves like a joint can: position step at most
    ``STEP_FACTOR * velocity * period``, velocity step at most
    ``VELOCITY_STEP_FACTOR * acceleration * period``. A larger step engages the
    joint: the limited reference then accelerates at most ``acceleration``,
    moves at most ``velocity`` and brakes onto the moving reference at
    ``BRAKE_FRACTION * acceleration`` (the rest is left for the reference's own
    acceleration), along the braking curve ``|v - v*| = sqrt(2 a_b |q - q*|)``,
    in one step once within reach. A joint disengages once it is within
    ``min(acceleration * period, velocity) * period`` and ``acceleration *
    period`` of the reference. Positions are clipped to ``[lower, upper]``. Infinite limits
    never engage; the output is always finite for a finite input.
    """

    STEP_FACTOR = 1.5
    VELOCITY_STEP_FACTOR = 10.0
    BRAKE_FRACTION = 0.5

    def __init__(
        self,
        lower: ArrayLike,
        upper: ArrayLike,
        velocity: ArrayLike,
        acceleration: ArrayLike,
        period: float,
    ) -> None:
        arrays = [np.array(v, dtype=float).reshape(-1) for v in (lower, upper, velocity, acceleration)]
        if len({a.shape for a in arrays}) != 1:
            raise ValueError(f"limit arrays must have one shape, got {[a.shape for a in arrays]}")
        self.lower, self.upper, self.velocity, self.acceleration = arrays
        if np.any(np.isnan(np.concatenate(arrays))) or np.any(self.lower > self.upper):
            raise ValueError("limits must not be NaN and lower <= upper")
        if np.any(self.velocity <= 0.0) or np.any(self.acceleration <= 0.0):
            raise ValueError("velocity and acceleration limits must be > 0")
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"period must be finite and > 0, got {period!r}")
        self.period = float(period)
        self.brake = self.BRAKE_FRACTION * self.acceleration
        h = self.period
        self._bounds = [
            _JointBounds(
                lower=lo,
                upper=hi,
                velocity=v,
                acceleration=a,
                position_step=self.STEP_FACTOR * v * h,
                velocity_step=self.VELOCITY_STEP_FACTOR * a * h,
                velocity_change=a * h,
                brake2=2.0 * b,
                reach=min(a * h, v) * h,
            )
            for lo, hi, v, a, b in zip(
                *(x.tolist() for x in (self.lower, self.upper, self.velocity, self.acceleration, self.brake)),
                strict=True,
            )
        ]
        self._position: list[float] | None = None
        self._velocity = [0.0] * len(self._bounds)
        self._engaged = [False] * len(self._bounds)
        self.engagements = 0
        """Joint-steps on which a step of the reference engaged the limiter."""

    @property
    def engaged(self) -> NDArray[np.bool_]:
        """Per joint: True while the output differs from the reference."""
        return np.array(self._engaged, dtype=bool)

    @property
    def position(self) -> FloatArray | None:
        """The last output position [rad] (None before the first)."""
        return None if self._position is None else np.array(self._position)

    def reset(self, position: ArrayLike | None = None) -> None:
        """Forget the state; with ``position``, start there at rest."""
        self._engaged = [False] * len(self._bounds)
        self._velocity = [0.0] * len(self._bounds)
        if position is None:
            self._position = None
        else:
            self._position = np.clip(_as_vector("position", position), self.lower, self.upper).tolist()

    def stop_point(self) -> FloatArray | None:
        """Where the output comes to rest braking at ``BRAKE_FRACTION * acceleration`` (None before any)."""
        if self._position is None:
            return None
        stops = []
        for bounds, p, v in zip(self._bounds, self._position, self._velocity, strict=True):
            travel = v * abs(v) / bounds.brake2 if v != 0.0 else 0.0
            stops.append(clamp(p + travel, bounds.lower, bounds.upper))
        return np.array(stops)

    def limit(self, reference: Reference) -> Reference:
        """The limited reference for this step (see the class text).

        Joint by joint on floats: the joints are independent and, for a
        handful of them, Python arithmetic costs less than numpy's per-call overhead.
        """
        h = self.period
        previous = self._position
        positions, velocities, accelerations, engaged = [], [], [], []
        for j, (bounds, q_ref, v_ref, a_ref) in enumerate(
            zip(
                self._bounds,
                reference.position.tolist(),
                reference.velocity.tolist(),
                reference.acceleration.tolist(),
                strict=True,
            )
        ):
            lower, upper, vmax, amax, position_step, velocity_step, velocity_change, brake2, reach = bounds
            target = clamp(q_ref, lower, upper)
            if target != q_ref:  # beyond a position limit: stop on it
                target_velocity = target_acceleration = 0.0
            else:
                target_velocity = clamp(v_ref, -vmax, vmax)
                target_acceleration = clamp(a_ref, -amax, amax)
            out = (target, target_velocity, target_acceleration)
            follow = False
            if previous is not None:
                p, v, was_engaged = previous[j], self._velocity[j], self._engaged[j]
                stepped = abs(target - p) > position_step or abs(target_velocity - v) > velocity_step
                self.engagements += stepped and not was_engaged
                if stepped or was_engaged:
                    # Where this step would end moving at the reference's velocity.
                    x = p + target_velocity * h - target
                    distance = abs(x)
                    braking = math.sqrt(brake2 * distance) if distance != 0.0 else 0.0
                    approach = math.copysign(min(braking, distance / h), -x)
                    wanted = clamp(target_velocity + approach, -vmax, vmax)
                    v_new = v + clamp(wanted - v, -velocity_change, velocity_change)
                    p_new = clamp(p + v_new * h, lower, upper)
                    follow = not (
                        abs(p_new - target) <= reach and abs(target_velocity - v) <= velocity_change
                    )
                    if follow:
                        out = (p_new, v_new, (v_new - v) / h)
            positions.append(out[0])
            velocities.append(out[1])
            accelerations.append(out[2])
            engaged.append(follow)
        if previous is not None:
            self._engaged = engaged
        self._position, self._velocity = positions, velocities
        return Reference._unchecked(np.array(positions), np.array(velocities), np.array(accelerations))


class _JointBounds(NamedTuple):
    """One joint's limits and the :class:`ReferenceLimiter` thresholds derived from them, as floats."""

    lower: float
    upper: float
    velocity: float
    acceleration: float
    position_step: float
    """``STEP_FACTOR * velocity * period``: a larger position step engages."""
    velocity_step: float
    """``VELOCITY_STEP_FACTOR * acceleration * period``: a larger velocity step engages."""
    velocity_change: float
    """``acceleration * period``: the largest velocity change in one step."""
    brake2: float
    """``2 * BRAKE_FRACTION * acceleration``."""
    reach: float
    """``min(acceleration * period, velocity) * period``: close enough to disengage."""
