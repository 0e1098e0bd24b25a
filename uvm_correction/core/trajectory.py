"""The program trajectory of eq. (1): a world-fixed path travelled at speed v(t).

The path is parametrised by the world coordinate y [m]::

    x = gx(y),   z = gz(y),   ydot = v(t) / Phi(y),
    Phi(y) = sqrt(gx'(y)^2 + gz'(y)^2 + 1),

so that the point moves along the curve at speed ``v(t)`` [m/s]. Everything is
in the world frame of :mod:`uvm_correction.core.rotation`, in metres and
seconds. The paper's case is ``gx = 0.3 sin(7y) + 0.1``, ``gz = 1``, starting
at ``y0 = 0``, i.e. at (0.1, 0, 1); the paper does not give v(t), the default
here is 0.1 m/s reached by a smooth (C2) ramp of 1 s.

Time
    ``t`` is the speed profile's clock: the ramp of :meth:`SpeedProfile.ramped`
    starts at ``t = 0`` (v = 0 before). :meth:`ProgramTrajectory.sample` and
    :class:`TrajectoryIntegrator` start integrating ``y`` at their first time,
    where ``y = y0``; a node passes time since its own start.

Derivatives are exact: gx, gz and v are :class:`~uvm_correction.core.expression.Expression`
jets, and ``yddot = v'/Phi - v Phi' ydot / Phi^2`` with
``Phi' = (gx' gx'' + gz' gz'') / Phi``. Only ``y(t)`` is integrated
numerically, by classical RK4 with a step of at most ``max_step``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.expression import Expression, compile_expression

FloatArray = NDArray[np.float64]

DEFAULT_MAX_STEP = 1e-3
"""Default largest RK4 step for y(t) [s]."""

PAPER_GX = "0.3*sin(7*y) + 0.1"
PAPER_GZ = "1.0"


# --------------------------------------------------------------------------------------------
# Speed along the path.
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SpeedProfile:
    """Speed v(t) [m/s] along the path.

    Either a ramp (``speed``, ``ramp_time``; build with :meth:`ramped`) or an
    expression in ``t`` (``expression_text``; build with
    :meth:`from_expression`), which then takes precedence.
    """

    speed: float = 0.0
    ramp_time: float = 0.0
    expression_text: str | None = None
    _expression: Expression | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        if not math.isfinite(self.speed):
            raise ValueError(f"speed must be finite, got {self.speed}")
        if not (math.isfinite(self.ramp_time) and self.ramp_time >= 0.0):
            raise ValueError(f"ramp_time must be finite and >= 0 s, got {self.ramp_time}")
        if self.expression_text is not None:
            object.__setattr__(self, "_expression", compile_expression(self.expression_text, "t"))

    @classmethod
    def ramped(cls, speed: float, ramp_time: float) -> SpeedProfile:
        """0 for t <= 0, ``speed`` for t >= ramp_time, quintic smoothstep between.

        ``v = speed * (10 u^3 - 15 u^4 + 6 u^5)``, ``u = t / ramp_time``: v, v'
        and v'' are continuous (v' and v'' vanish at both ends).
        ``ramp_time = 0`` gives the constant ``speed`` at all t.
        """
        return cls(speed=float(speed), ramp_time=float(ramp_time))

    @classmethod
    def from_expression(cls, text: str) -> SpeedProfile:
        """v(t) from an expression in ``t`` (see :mod:`uvm_correction.core.expression`)."""
        return cls(expression_text=text)

    @property
    def expression(self) -> Expression | None:
        """The compiled expression, or None for a ramp."""
        return self._expression

    def value(self, t: ArrayLike) -> FloatArray:
        """v(t) [m/s], the shape of ``t``."""
        if self._expression is not None:
            return self._expression(t)
        ta = np.asarray(t, dtype=float)
        if self.ramp_time == 0.0:
            return np.full(ta.shape, self.speed)
        u = np.clip(ta / self.ramp_time, 0.0, 1.0)
        return self.speed * u**3 * (10.0 + u * (-15.0 + 6.0 * u))

    def derivative(self, t: ArrayLike) -> FloatArray:
        """dv/dt [m/s^2], the shape of ``t``."""
        if self._expression is not None:
            return self._expression.derivatives(t)[1]
        ta = np.asarray(t, dtype=float)
        if self.ramp_time == 0.0:
            return np.zeros(ta.shape)
        u = np.clip(ta / self.ramp_time, 0.0, 1.0)
        return self.speed * 30.0 * u**2 * (1.0 - u) ** 2 / self.ramp_time

    def value_at(self, t: float) -> float:
        """Scalar fast path of :meth:`value`."""
        if self._expression is not None:
            return self._expression.value_at(t)
        if self.ramp_time == 0.0:
            return self.speed
        u = min(max(t / self.ramp_time, 0.0), 1.0)
        return self.speed * u**3 * (10.0 + u * (-15.0 + 6.0 * u))


# --------------------------------------------------------------------------------------------
# The trajectory.
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrajectorySamples:
    """The program trajectory at a series of times, world frame."""

    times: FloatArray  # (N,) [s]
    y: FloatArray  # (N,) path parameter = world y [m]
    position: FloatArray  # (N, 3) [m]
    velocity: FloatArray  # (N, 3) [m/s]
    acceleration: FloatArray  # (N, 3) [m/s^2]


def _check_times(times: ArrayLike) -> FloatArray:
    ta = np.atleast_1d(np.asarray(times, dtype=float))
    if ta.ndim != 1 or ta.size == 0:
        raise ValueError(f"times must be a non-empty 1-D sequence, got shape {ta.shape}")
    if not np.all(np.isfinite(ta)):
        raise ValueError("times must be finite")
    steps = np.diff(ta)
    if np.any(steps <= 0.0):
        i = int(np.flatnonzero(steps <= 0.0)[0])
        raise ValueError(
            f"times must be strictly increasing: times[{i}] = {ta[i]} "
            f"is followed by times[{i + 1}] = {ta[i + 1]}"
        )
    return ta


class ProgramTrajectory:
    """The curve ``(gx(y), y, gz(y))`` travelled at speed ``v(t)`` from ``y0`` (eq. 1)."""

    BRACKET_SAMPLES = 65
    """Samples over the bracket ``[p_y - d, p_y + d]`` in :meth:`distance_to_path`."""
    NEWTON_ITERATIONS = 40
    """Most Newton iterations per search in :meth:`distance_to_path`."""

    def __init__(self, gx: Expression, gz: Expression, speed: SpeedProfile, y0: float = 0.0) -> None:
        if not math.isfinite(y0):
            raise ValueError(f"y0 must be finite, got {y0}")
        self._gx = gx
        self._gz = gz
        self._speed = speed
        self._y0 = float(y0)

    def __repr__(self) -> str:
        return (
            f"ProgramTrajectory(gx={self._gx.text!r}, gz={self._gz.text!r}, "
            f"speed={self._speed!r}, y0={self._y0})"
        )

    @classmethod
    def paper(cls, speed: float = 0.1, ramp_time: float = 1.0) -> ProgramTrajectory:
        """gx = 0.3 sin(7y) + 0.1, gz = 1, y0 = 0, ramped speed (the paper gives no v)."""
        return cls(
            compile_expression(PAPER_GX, "y"),
            compile_expression(PAPER_GZ, "y"),
            SpeedProfile.ramped(speed, ramp_time),
            0.0,
        )

    @property
    def gx(self) -> Expression:
        return self._gx

    @property
    def gz(self) -> Expression:
        return self._gz

    @property
    def speed(self) -> SpeedProfile:
        return self._speed

    @property
    def y0(self) -> float:
        return self._y0

    # -- geometry ----------------------------------------------------------------------------

    def phi(self, y: ArrayLike) -> FloatArray:
        """``Phi(y) = sqrt(gx'^2 + gz'^2 + 1)`` = |d point / dy|."""
        _, gx1, _ = self._gx.derivatives(y)
        _, gz1, _ = self._gz.derivatives(y)
        return np.sqrt(gx1 * gx1 + gz1 * gz1 + 1.0)

    def point(self, y: ArrayLike) -> FloatArray:
        """Curve point(s) ``(gx(y), y, gz(y))`` [m], shape ``shape(y) + (3,)``."""
        ya = np.asarray(y, dtype=float)
        return np.stack([self._gx(ya), ya, self._gz(ya)], -1)

    def _curve_jets(self, y: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Point, first and second derivative of the curve with respect to y."""
        gx, gx1, gx2 = self._gx.derivatives(y)
        gz, gz1, gz2 = self._gz.derivatives(y)
        return (
            np.stack([gx, y, gz], -1),
            np.stack([gx1, np.ones_like(y), gz1], -1),
            np.stack([gx2, np.zeros_like(y), gz2], -1),
        )

    # -- kinematics --------------------------------------------------------------------------

    def kinematics(self, t: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity, acceleration (each ``shape + (3,)``) at times t where the parameter is y."""
        ta, ya = np.broadcast_arrays(np.asarray(t, dtype=float), np.asarray(y, dtype=float))
        with np.errstate(all="ignore"):
            gx, gx1, gx2 = self._gx.derivatives(ya)
            gz, gz1, gz2 = self._gz.derivatives(ya)
            v = self._speed.value(ta)
            dv = self._speed.derivative(ta)
            phi = np.sqrt(gx1 * gx1 + gz1 * gz1 + 1.0)
            dphi = (gx1 * gx2 + gz1 * gz2) / phi
            ydot = v / phi
            yddot = dv / phi - v * dphi * ydot / (phi * phi)
        position = np.stack([gx, ya, gz], -1)
        velocity = np.stack([gx1 * ydot, ydot, gz1 * ydot], -1)
        acceleration = np.stack([gx2 * ydot * ydot + gx1 * yddot, yddot, gz2 * ydot * ydot + gz1 * yddot], -1)
        return position, velocity, acceleration

    def ydot_at(self, t: float, y: float) -> float:
        """``v(t) / Phi(y)`` on Python floats (the right-hand side integrated for y)."""
        gx1 = self._gx.derivatives_at(y)[1]
        gz1 = self._gz.derivatives_at(y)[1]
        return self._speed.value_at(t) / math.sqrt(gx1 * gx1 + gz1 * gz1 + 1.0)

    def advance(self, t0: float, y0: float, t1: float, max_step: float = DEFAULT_MAX_STEP) -> float:
        """y at ``t1`` from y = ``y0`` at ``t0`` (``t1 >= t0``), RK4 with steps <= ``max_step``."""
        if not max_step > 0.0:
            raise ValueError(f"max_step must be > 0 s, got {max_step}")
        span = t1 - t0
        if span < 0.0:
            raise ValueError(f"cannot integrate backwards from t = {t0} to t = {t1}")
        if span == 0.0:
            return y0
        steps = max(1, math.ceil(span / max_step))
        h = span / steps
        y = y0
        f = self.ydot_at
        for k in range(steps):
            t = t0 + k * h
            k1 = f(t, y)
            k2 = f(t + 0.5 * h, y + 0.5 * h * k1)
            k3 = f(t + 0.5 * h, y + 0.5 * h * k2)
            k4 = f(t + h, y + h * k3)
            y += h * (k1 + 2.0 * (k2 + k3) + k4) / 6.0
        return y

    def sample(self, times: ArrayLike, max_step: float = DEFAULT_MAX_STEP) -> TrajectorySamples:
        """The trajectory at strictly increasing ``times``, with y = y0 at ``times[0]``."""
        ta = _check_times(times)
        ys = np.empty_like(ta)
        y = self._y0
        ys[0] = y
        for i in range(1, ta.size):
            y = self.advance(float(ta[i - 1]), y, float(ta[i]), max_step)
            ys[i] = y
        position, velocity, acceleration = self.kinematics(ta, ys)
        return TrajectorySamples(ta, ys, position, velocity, acceleration)

    # -- distance ----------------------------------------------------------------------------

    def distance_to_path(self, points: ArrayLike, y_hint: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Distance [m] from each point to the curve, and the curve parameter of the closest point.

        ``points`` is ``(N, 3)`` (or ``(3,)``), ``y_hint`` broadcasts to ``(N,)``.
        Minimises ``D(y) = |p - point(y)|^2 / 2`` by Newton steps from the hint
        (Gauss-Newton where ``D'' <= 0``), each step halved until D does not
        increase. Then, because the curve's y coordinate is its parameter, any
        closer curve point has ``|y - p_y| < d``: that bracket is sampled and,
        where a sample is closer, Newton is restarted from it. The result is
        the global minimum unless a closer minimum is narrower than the
        bracket's sampling (``BRACKET_SAMPLES`` points over width 2d).
        """
        p = np.asarray(points, dtype=float)
        single = p.ndim == 1
        p = np.atleast_2d(p)
        if p.ndim != 2 or p.shape[-1] != 3:
            raise ValueError(f"points must have shape (N, 3), got {np.shape(points)}")
        y = np.array(np.broadcast_to(np.asarray(y_hint, dtype=float), p.shape[:1]))
        with np.errstate(all="ignore"):
            y, d2 = self._newton(p, y)
            d = np.sqrt(d2)
            # Bracketed check around p_y: |y* - p_y| <= |p - point(y*)| <= d.
            offsets = np.linspace(-1.0, 1.0, self.BRACKET_SAMPLES)
            candidates = p[:, 1:2] + d[:, None] * offsets[None, :]
            c = self.point(candidates)
            cd2 = np.sum((p[:, None, :] - c) ** 2, axis=-1)
            best = np.argmin(cd2, axis=1)
            best_d2 = cd2[np.arange(p.shape[0]), best]
            retry = best_d2 < d2 * (1.0 - 1e-9)
            if np.any(retry):
                y_retry, d2_retry = self._newton(p[retry], candidates[retry, best[retry]])
                better = d2_retry < d2[retry]
                idx = np.flatnonzero(retry)[better]
                y[idx], d2[idx] = y_retry[better], d2_retry[better]
        distances = np.sqrt(d2)
        if single:
            return distances[:1].reshape(()), y[:1].reshape(())
        return distances, y

    def _newton(self, p: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Safeguarded Newton on D(y); returns (y, |p - point(y)|^2)."""
        y = y.copy()
        c, c1, c2 = self._curve_jets(y)
        r = p - c
        d2 = np.sum(r * r, -1)
        for _ in range(self.NEWTON_ITERATIONS):
            grad = -np.sum(r * c1, -1)
            gauss = np.sum(c1 * c1, -1)
            hess = gauss - np.sum(r * c2, -1)
            curvature = np.where(hess > 0.0, hess, gauss)
            step = -grad / curvature
            step = np.where(np.isfinite(step), step, 0.0)
            if np.all(np.abs(step) <= 1e-15 * (1.0 + np.abs(y))):
                break
            active = np.ones(y.shape, dtype=bool)
            for _ in range(30):
                trial = y + np.where(active, step, 0.0)
                trial_d2 = np.sum((p - self.point(trial)) ** 2, -1)
                accept = active & (trial_d2 <= d2)
                y = np.where(accept, trial, y)
                d2 = np.where(accept, trial_d2, d2)
                active &= ~accept
                if not np.any(active):
                    break
                step = 0.5 * step
            c, c1, c2 = self._curve_jets(y)
            r = p - c
            d2 = np.sum(r * r, -1)
        return y, d2


class TrajectoryIntegrator:
    """Online form of :meth:`ProgramTrajectory.sample` for a node that publishes P(t) at its own rate."""

    def __init__(
        self, trajectory: ProgramTrajectory, start_time: float = 0.0, max_step: float = DEFAULT_MAX_STEP
    ) -> None:
        if not math.isfinite(start_time):
            raise ValueError(f"start_time must be finite, got {start_time}")
        if not max_step > 0.0:
            raise ValueError(f"max_step must be > 0 s, got {max_step}")
        self._trajectory = trajectory
        self._time = float(start_time)
        self._y = trajectory.y0
        self._max_step = float(max_step)

    @property
    def trajectory(self) -> ProgramTrajectory:
        return self._trajectory

    @property
    def time(self) -> float:
        """The time [s] of the last state."""
        return self._time

    @property
    def y(self) -> float:
        """The path parameter [m] at :attr:`time`."""
        return self._y

    def advance_to(self, t: float) -> tuple[float, FloatArray, FloatArray, FloatArray]:
        """``(y, position, velocity, acceleration)`` at ``t`` (each vector (3,)); t must not go back."""
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"time must be finite, got {t}")
        if t < self._time:
            raise ValueError(f"time went back: asked for t = {t} s after t = {self._time} s")
        self._y = self._trajectory.advance(self._time, self._y, t, self._max_step)
        self._time = t
        position, velocity, acceleration = self._trajectory.kinematics(t, self._y)
        return self._y, position, velocity, acceleration
