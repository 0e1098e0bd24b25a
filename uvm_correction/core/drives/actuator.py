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

Per joint
    Every joint may have its own motor, gear and drive: where a sequence of
    :class:`ActuatorParameters` (one per joint) is given, each joint gets its
    own ``k``, ``T1``, discretisation and voltage limit.

Units: volts, radians, seconds.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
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


class ActuatorValueError(ValueError):
    """A per-joint actuator value that does not fit; ``field`` names it ("" for the set as a whole)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


def actuators_per_joint(
    values: Mapping[str, Sequence[float]], joints: int, defaults: Mapping[str, float] | None = None
) -> tuple[ActuatorParameters, ...]:
    """Each joint's parameters from, per field, one value for every joint or one per joint (module
    text); fields absent or empty keep ``defaults``, else the paper's values."""
    fields: list[dict[str, float]] = [dict(defaults or {}) for _ in range(joints)]
    for name, given in values.items():
        if name not in ACTUATOR_FIELDS:
            raise ActuatorValueError(name, f"unknown field (allowed: {', '.join(ACTUATOR_FIELDS)})")
        numbers = [float(v) for v in given]
        if not numbers:
            continue
        if len(numbers) not in (1, joints):
            raise ActuatorValueError(
                name, f"expected one value or one per joint ({joints}), got {len(numbers)}"
            )
        for j in range(joints):
            fields[j][name] = numbers[j] if len(numbers) == joints else numbers[0]
    try:
        return tuple(ActuatorParameters(**f) for f in fields)
    except ValueError as exc:
        raise ActuatorValueError("", str(exc)) from None


def per_joint(
    params: ActuatorParameters | Sequence[ActuatorParameters] | None, joints: int
) -> tuple[ActuatorParameters, ...]:
    """One :class:`ActuatorParameters` per joint: one set for every joint, or a sequence of ``joints``."""
    if params is None:
        params = ActuatorParameters()
    if isinstance(params, ActuatorParameters):
        return (params,) * joints
    result = tuple(params)
    if len(result) != joints or not all(isinstance(p, ActuatorParameters) for p in result):
        raise ValueError(f"expected one ActuatorParameters per joint ({joints}), got {len(result)}")
    return result


def given_joints(
    params: ActuatorParameters | Sequence[ActuatorParameters] | None,
) -> tuple[ActuatorParameters, ...]:
    """:func:`per_joint` for as many joints as given (one set, or None for the default: one)."""
    if params is None or isinstance(params, ActuatorParameters):
        return per_joint(params, 1)
    return per_joint(params, len(params))


def joint_array(params: Sequence[ActuatorParameters], name: str) -> FloatArray:
    """A property of each joint's parameters as an (n,) array (``gain``, ``time_constant``, ...)."""
    return np.array([float(getattr(p, name)) for p in params])


ACTUATOR_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(ActuatorParameters))
"""The names of :class:`ActuatorParameters`' fields: the per-joint keys of scenarios and nodes."""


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
    """``joints`` decoupled joints, each exactly discretised with a zero-order hold.

    ``params``: one set for every joint, or one per joint (module text). ``step``
    clips each joint's commanded voltage to its ``+-voltage_limit``; ``clipped``
    holds, per joint, whether the last step clipped, and ``clip_count`` counts
    the joint-steps clipped since construction (or :meth:`reset_clip_count`).
    ``params``, ``A`` and ``B`` are the first joint's (all joints' when they share one set).
    """

    def __init__(
        self, params: ActuatorParameters | Sequence[ActuatorParameters], period: float, joints: int = 3
    ) -> None:
        if joints < 1:
            raise ValueError(f"joints must be >= 1, got {joints}")
        self.joint_params = per_joint(params, int(joints))
        self.params = self.joint_params[0]
        self.period = float(period)
        self.joints = int(joints)
        matrices = {p: discretize(p, self.period) for p in set(self.joint_params)}
        self.A, self.B = matrices[self.params]
        self.joint_zoh: tuple[tuple[float, float, float, float, float], ...] = tuple(
            _zoh_constants(*matrices[p]) for p in self.joint_params
        )
        """Per joint ``(A00, A01, A11, B0, B1)`` as floats."""
        self._zoh = self.joint_zoh[0]
        self._uniform = len(set(self.joint_params)) == 1
        columns = np.array(self.joint_zoh).T
        self._zoh_arrays = tuple(columns[i].copy() for i in range(5))
        self._limits = joint_array(self.joint_params, "voltage_limit")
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
        if self._uniform:
            limit: float | FloatArray = self.params.voltage_limit
            a00, a01, a11, b0, b1 = self._zoh
        else:
            limit = self._limits
            a00, a01, a11, b0, b1 = self._zoh_arrays
        self.clipped = np.abs(u) > limit
        self.clip_count += int(np.count_nonzero(self.clipped))
        u = np.minimum(np.maximum(u, -limit), limit)  # np.clip, without its dispatch cost
        return a00 * q + a01 * w + b0 * u, a11 * w + b1 * u

    def advance(
        self, position: float, velocity: float, voltage: float, joint: int = 0
    ) -> tuple[float, float]:
        """One joint over one period on floats: the arithmetic of :meth:`step`, without its checks.

        For a caller stepping joint by joint that has already clipped ``voltage``
        to the joint's limit (nothing is clipped or counted here).
        """
        a00, a01, a11, b0, b1 = self.joint_zoh[joint]
        return a00 * position + a01 * velocity + b0 * voltage, a11 * velocity + b1 * voltage

    def reset_clip_count(self) -> None:
        """Forget the clipping history."""
        self.clip_count = 0
        self.clipped = np.zeros(self.joints, dtype=bool)


def _zoh_constants(a: FloatArray, b: FloatArray) -> tuple[float, float, float, float, float]:
    return float(a[0, 0]), float(a[0, 1]), float(a[1, 1]), float(b[0]), float(b[1])
