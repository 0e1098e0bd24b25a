"""Joint actuator: a geared DC motor, voltage in, joint angle out (paper section 4).

Continuous model of one joint::

    W(s) = q(s) / u(s) = k / ((T1 s + 1) s),   k = 1 / (i_p k_w),   T1 = Ra J / (km k_w)

so with the state ``x = [q, qdot]``::

    qdot  = w
    wdot  = (-w + k u) / T1

The joints are taken as decoupled (the paper assumes adaptive correction removes
the coupling), so every joint is this one linear plant and the load torque is
not fed back.

Discretisation
    :class:`DiscreteActuator` holds the voltage constant over each period ``h``
    (zero-order hold) and uses the exact solution ``x[k+1] = A x[k] + B u[k]``
    with ``A = exp(Ac h)``, ``B = int_0^h exp(Ac s) ds Bc``. For this 2x2 system
    the matrix exponential has the closed form, with ``e = exp(-h / T1)``::

        A = [[1, T1 (1 - e)],     B = [k (h - T1 (1 - e)),
             [0, e         ]]          k (1 - e)         ]

    ``h - T1 (1 - e)`` is evaluated by a series when ``h / T1`` is small, so the
    coefficients keep full relative precision at short periods.

Units: volts, radians, seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ActuatorParameters:
    """Motor, gear and drive parameters of one joint (SI units)."""

    resistance: float = 0.2
    """Armature resistance Ra [Ohm]."""
    back_emf_constant: float = 0.02
    """Back-EMF constant k_w [V s/rad]."""
    torque_constant: float = 0.02
    """Torque constant km [N m/A]."""
    rotor_inertia: float = 1e-4
    """Rotor inertia J [kg m^2]."""
    gear_ratio: float = 100.0
    """Gear ratio i_p (motor turns per joint turn)."""
    voltage_limit: float = 48.0
    """Largest magnitude of the motor voltage [V]."""

    def __post_init__(self) -> None:
        for name in (
            "resistance",
            "back_emf_constant",
            "torque_constant",
            "rotor_inertia",
            "gear_ratio",
            "voltage_limit",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"ActuatorParameters.{name} must be finite and > 0, got {value!r}")

    @property
    def gain(self) -> float:
        """k = 1 / (i_p k_w) [rad/(V s)]: joint speed per volt in steady state."""
        return 1.0 / (self.gear_ratio * self.back_emf_constant)

    @property
    def time_constant(self) -> float:
        """T1 = Ra J / (km k_w) [s]: electromechanical time constant."""
        return self.resistance * self.rotor_inertia / (self.torque_constant * self.back_emf_constant)


def _one_minus_exp(x: float) -> float:
    """``1 - exp(-x)`` without cancellation."""
    return -math.expm1(-x)


def _ramp_defect(x: float) -> float:
    """``x - (1 - exp(-x))`` = x^2/2 - x^3/6 + ... without cancellation."""
    if x < 0.1:
        total = 0.0
        term = x
        for n in range(2, 20):
            term *= -x / n  # term = (-1)^(n-1) x^n / n!
            total -= term
        return total
    return x - _one_minus_exp(x)


def discretize(params: ActuatorParameters, period: float) -> tuple[FloatArray, FloatArray]:
    """Exact zero-order-hold matrices ``(A, B)`` of one joint for the period ``h`` [s]."""
    if not (math.isfinite(period) and period > 0.0):
        raise ValueError(f"period must be finite and > 0, got {period!r}")
    k = params.gain
    t1 = params.time_constant
    x = period / t1
    one_minus_e = _one_minus_exp(x)
    a = np.array([[1.0, t1 * one_minus_e], [0.0, 1.0 - one_minus_e]])
    b = np.array([k * t1 * _ramp_defect(x), k * one_minus_e])
    return a, b


class DiscreteActuator:
    """``joints`` identical decoupled joints, exactly discretised with a zero-order hold.

    ``step`` clips the commanded voltage to ``+-params.voltage_limit``;
    ``clipped`` holds, per joint, whether the last step clipped, and
    ``clip_count`` counts the joint-steps clipped since construction (or
    :meth:`reset_clip_count`).
    """

    def __init__(self, params: ActuatorParameters, period: float, joints: int = 3) -> None:
        if joints < 1:
            raise ValueError(f"joints must be >= 1, got {joints}")
        self.params = params
        self.period = float(period)
        self.joints = int(joints)
        self.A, self.B = discretize(params, self.period)
        self._zoh = (
            float(self.A[0, 0]),
            float(self.A[0, 1]),
            float(self.A[1, 1]),
            float(self.B[0]),
            float(self.B[1]),
        )
        self.clipped: NDArray[np.bool_] = np.zeros(self.joints, dtype=bool)
        self.clip_count = 0

    def _vector(self, name: str, value: ArrayLike) -> FloatArray:
        array = np.asarray(value, dtype=float)
        if array.shape != (self.joints,):
            raise ValueError(f"{name} must have shape ({self.joints},), got {array.shape}")
        if not np.isfinite(array).all():
            raise ValueError(f"{name} must be finite, got {array}")
        return array

    def step(
        self, position: ArrayLike, velocity: ArrayLike, voltage: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Advance every joint by one period; return the new ``(position, velocity)``."""
        q = self._vector("position", position)
        w = self._vector("velocity", velocity)
        u = self._vector("voltage", voltage)
        limit = self.params.voltage_limit
        self.clipped = np.abs(u) > limit
        self.clip_count += int(np.count_nonzero(self.clipped))
        u = np.minimum(np.maximum(u, -limit), limit)  # np.clip, without its dispatch cost
        a00, a01, a11, b0, b1 = self._zoh
        return a00 * q + a01 * w + b0 * u, a11 * w + b1 * u

    def advance(self, position: float, velocity: float, voltage: float) -> tuple[float, float]:
        """One joint over one period on floats: the arithmetic of :meth:`step`, without its checks.

        For a caller stepping joint by joint that has already clipped ``voltage``
        to the limit (nothing is clipped or counted here).
        """
        a00, a01, a11, b0, b1 = self._zoh
        return a00 * position + a01 * velocity + b0 * voltage, a11 * velocity + b1 * voltage

    def reset_clip_count(self) -> None:
        """Forget the clipping history."""
        self.clip_count = 0
        self.clipped = np.zeros(self.joints, dtype=bool)
