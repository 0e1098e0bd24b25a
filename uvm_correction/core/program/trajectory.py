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

Derivatives are exact: gx, gz and v are :class:`~uvm_correction.core.program.expression.Expression`
jets, and ``yddot = v'/Phi - v Phi' ydot / Phi^2`` with
``Phi' = (gx' gx'' + gz' gz'') / Phi``. Only ``y(t)`` is integrated
numerically, by classical RK4 with a step of at most ``max_step``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.program.expression import Expression, compile_expression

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
        """v(t) from an expression in ``t`` (see :mod:`uvm_correction.core.program.expression`)."""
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

    def derivative_at(self, t: float) -> float:
        """Scalar fast path of :meth:`derivative`."""
        if self._expression is not None:
            return self._expression.derivatives_at(t)[1]
        if self.ramp_time == 0.0:
            return 0.0
        u = min(max(t / self.ramp_time, 0.0), 1.0)
        return self.speed * 30.0 * u**2 * (1.0 - u) ** 2 / self.ramp_time

    def travelled(self, times: FloatArray, max_step: float = DEFAULT_MAX_STEP) -> FloatArray:
        """``s(t) = int_{times[0]}^{t} v dt`` [m] at each of the increasing ``times``.

        The ramp has a closed-form antiderivative; an expression is integrated
        by Gauss-Legendre quadrature on pieces of at most ``max_step`` between
        consecutive times, then summed. This is the arc length that eq. (1)
        turns into ``y`` through :meth:`ProgramTrajectory.arc_length_inverse`.
        """
        if self._expression is None:
            antiderivative = self._ramp_antiderivative(times)
            return antiderivative - antiderivative[0]
        return np.concatenate([[0.0], np.cumsum(_interval_integrals(self.value, times, max_step))])

    def _ramp_antiderivative(self, t: FloatArray) -> FloatArray:
        """An antiderivative of the ramp's v(t): 0 for t <= 0."""
        if self.ramp_time == 0.0:
            return self.speed * t
        u = np.clip(t / self.ramp_time, 0.0, 1.0)
        ramp = self.speed * self.ramp_time * u**4 * (2.5 + u * (-3.0 + u))
        return ramp + self.speed * np.maximum(t - self.ramp_time, 0.0)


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


QUADRATURE_POINTS = 6
"""Gauss-Legendre points per piece in the arc-length integrals (exact for degree 11)."""
_QUAD_X, _QUAD_W = np.polynomial.legendre.leggauss(QUADRATURE_POINTS)

ARC_CELL = 1e-3
"""[m] width of the y cells on which ``S(y) = int Phi dy`` is tabulated."""


def _interval_integrals(
    function: Callable[[FloatArray], FloatArray], knots: FloatArray, max_step: float
) -> FloatArray:
    """``int_{knots[i]}^{knots[i+1]} function`` for every i, by Gauss-Legendre on pieces <= ``max_step``."""
    spans = np.diff(knots)
    pieces = np.maximum(1, np.ceil(spans / max_step)).astype(int)
    owner = np.repeat(np.arange(spans.size), pieces)
    first = np.cumsum(pieces) - pieces
    index = np.arange(owner.size) - first[owner]
    width = spans[owner] / pieces[owner]
    start = knots[:-1][owner] + index * width
    nodes = start[:, None] + 0.5 * width[:, None] * (_QUAD_X + 1.0)
    piece_integrals = 0.5 * width * (function(nodes) @ _QUAD_W)
    sums: FloatArray = np.bincount(owner, weights=piece_integrals, minlength=spans.size).astype(float)
    return sums


def _partial_integrals(
    function: Callable[[FloatArray], FloatArray], a: FloatArray, b: FloatArray
) -> FloatArray:
    """``int_a^b function`` elementwise, one Gauss-Legendre piece each (for short spans)."""
    half = 0.5 * (b - a)
    nodes = (0.5 * (a + b))[:, None] + half[:, None] * _QUAD_X
    result: FloatArray = half * (function(nodes) @ _QUAD_W)
    return result


_F = TypeVar("_F", float, FloatArray)


def _parameter_rates(
    gx1: _F, gx2: _F, gz1: _F, gz2: _F, v: _F, dv: _F, sqrt: Callable[[_F], _F]
) -> tuple[_F, _F]:
    """(y', y'') of the path parameter at speed v (and v') where the curve has these derivatives in y.

    ``|P'| = v`` with ``P = (gx(y), y, gz(y))``: ``y' = v / Phi``, ``Phi = sqrt(1 + gx'^2 + gz'^2)``.
    One formula for Python floats (``math.sqrt``) and arrays (``np.sqrt``).
    """
    phi = sqrt(gx1 * gx1 + gz1 * gz1 + 1.0)
    dphi = (gx1 * gx2 + gz1 * gz2) / phi
    ydot = v / phi
    return ydot, dv / phi - v * dphi * ydot / (phi * phi)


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
            ydot, yddot = _parameter_rates(
                gx1, gx2, gz1, gz2, self._speed.value(ta), self._speed.derivative(ta), np.sqrt
            )
        position = np.stack([gx, ya, gz], -1)
        velocity = np.stack([gx1 * ydot, ydot, gz1 * ydot], -1)
        acceleration = np.stack([gx2 * ydot * ydot + gx1 * yddot, yddot, gz2 * ydot * ydot + gz1 * yddot], -1)
        return position, velocity, acceleration

    def kinematics_at(self, t: float, y: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`kinematics` of one sample on Python floats (a node's per-sample path), each (3,)."""
        gx, gx1, gx2 = self._gx.derivatives_at(y)
        gz, gz1, gz2 = self._gz.derivatives_at(y)
        ydot, yddot = _parameter_rates(
            gx1, gx2, gz1, gz2, self._speed.value_at(t), self._speed.derivative_at(t), math.sqrt
        )
        return (
            np.array([gx, y, gz]),
            np.array([gx1 * ydot, ydot, gz1 * ydot]),
            np.array([gx2 * ydot * ydot + gx1 * yddot, yddot, gz2 * ydot * ydot + gz1 * yddot]),
        )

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

    ARC_NEWTON_ITERATIONS = 12
    """Most Newton iterations in :meth:`arc_length_inverse` (it needs 2-4)."""

    def sample_by_arc_length(self, times: ArrayLike, max_step: float = DEFAULT_MAX_STEP) -> TrajectorySamples:
        """:meth:`sample` without step-by-step integration: same trajectory, vectorised.

        Eq. (1) is separable, ``Phi(y) dy = v(t) dt``, so ``S(y(t)) = s(t)``
        with ``S(y) = int_{y0}^{y} Phi`` and ``s(t) = int_{t0}^{t} v``: y is
        ``S^-1(s(t))``, solved to rounding by :meth:`arc_length_inverse`. This
        is the exact solution that RK4 approximates (they agree to ~1e-12 m at
        1 ms steps). Falls back to :meth:`sample` if anything is not finite.
        """
        ta = _check_times(times)
        with np.errstate(all="ignore"):
            ys = self.arc_length_inverse(self._speed.travelled(ta, max_step))
        if not np.all(np.isfinite(ys)):
            return self.sample(ta, max_step)
        position, velocity, acceleration = self.kinematics(ta, ys)
        return TrajectorySamples(ta, ys, position, velocity, acceleration)

    def arc_length_inverse(self, arc: FloatArray) -> FloatArray:
        """The y with ``int_{y0}^{y} Phi = arc`` [m] for each arc length (signed).

        ``S`` is tabulated on cells of :data:`ARC_CELL` around the range that
        ``arc`` can reach (``Phi >= 1``, so ``|y - y0| <= |arc|``); each y
        starts from the cell's linear interpolation and is refined by Newton,
        ``y <- y - (S(y) - arc) / Phi(y)``, with ``S(y)`` = the table at the
        cell's left end plus one quadrature piece.
        """
        s = np.asarray(arc, dtype=float)
        low, high = self._y0 + min(0.0, float(np.min(s))), self._y0 + max(0.0, float(np.max(s)))
        if high == low:
            return np.full(s.shape, self._y0)
        grid = self._arc_grid(low, high)
        table = np.concatenate([[0.0], np.cumsum(_interval_integrals(self.phi, grid, ARC_CELL))])
        table -= table[int(np.searchsorted(grid, self._y0))]
        cell = np.clip(np.searchsorted(table, s, side="right") - 1, 0, grid.size - 2)
        left, fraction = grid[cell], (s - table[cell]) / (table[cell + 1] - table[cell])
        y = left + fraction * (grid[cell + 1] - left)
        for _ in range(self.ARC_NEWTON_ITERATIONS):
            step = (table[cell] + _partial_integrals(self.phi, left, y) - s) / self.phi(y)
            y = y - step
            if np.all(np.abs(step) <= 1e-15 * (1.0 + np.abs(y))):
                break
        return y

    def _arc_grid(self, low: float, high: float) -> FloatArray:
        """Cell boundaries over [low, high] of width <= ARC_CELL, with y0 one of them."""
        below = np.linspace(low, self._y0, max(1, math.ceil((self._y0 - low) / ARC_CELL)) + 1)
        above = np.linspace(self._y0, high, max(1, math.ceil((high - self._y0) / ARC_CELL)) + 1)
        parts = [part for part in (below, above) if part[-1] > part[0]]
        return np.concatenate([parts[0]] + [part[1:] for part in parts[1:]])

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
        return self._distance(points, y_hint)

    def _distance(self, points: ArrayLike, y_hint: ArrayLike) -> tuple[FloatArray, FloatArray]:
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
            cd2 = self._squared_distance(p[:, None, :], candidates)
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

    def _squared_distance(self, p: FloatArray, y: FloatArray) -> FloatArray:
        """``|p - point(y)|^2`` summed per coordinate (the same sum, without stacking the points)."""
        dx = p[..., 0] - self._gx(y)
        dy = p[..., 1] - y
        dz = p[..., 2] - self._gz(y)
        result: FloatArray = dx * dx + dy * dy + dz * dz
        return result

    def _newton(self, p: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Safeguarded Newton on D(y); returns (y, |p - point(y)|^2).

        Only the points that still move are iterated: a point leaves the loop
        once a step no longer lowers its distance.
        """
        y = y.copy()
        d2 = np.sum((p - self.point(y)) ** 2, -1)
        todo = np.arange(y.size)
        for _ in range(self.NEWTON_ITERATIONS):
            if todo.size == 0:
                break
            moved = self._newton_step(p[todo], y, d2, todo)
            todo = todo[moved]
        return y, d2

    def _newton_step(
        self, p: FloatArray, y_all: FloatArray, d2_all: FloatArray, todo: NDArray[np.intp]
    ) -> NDArray[np.bool_]:
        """One safeguarded Newton step on ``y_all[todo]`` in place; True where it lowered the distance.

        A point whose step no longer lowers the distance is done: later steps
        only move it along a flat minimum at rounding level.
        """
        y = y_all[todo]
        c, c1, c2 = self._curve_jets(y)
        r = p - c
        d2 = np.sum(r * r, -1)
        grad = -np.sum(r * c1, -1)
        gauss = np.sum(c1 * c1, -1)
        hess = gauss - np.sum(r * c2, -1)
        step = -grad / np.where(hess > 0.0, hess, gauss)
        step = np.where(np.isfinite(step), step, 0.0)
        active = np.abs(step) > 1e-15 * (1.0 + np.abs(y))
        improved = np.zeros(y.shape, dtype=bool)
        for _ in range(30):
            trial = y + np.where(active, step, 0.0)
            trial_d2 = self._squared_distance(p, trial)
            accept = active & (trial_d2 <= d2)
            improved |= accept & (trial_d2 < d2)
            y = np.where(accept, trial, y)
            d2 = np.where(accept, trial_d2, d2)
            active &= ~accept
            if not np.any(active):
                break
            step = 0.5 * step
        y_all[todo], d2_all[todo] = y, d2
        return improved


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
        position, velocity, acceleration = self._trajectory.kinematics_at(t, self._y)
        return self._y, position, velocity, acceleration
