"""The vehicle's displacement laws: position of C and attitude angles as sine series.

Each of the six coordinates (x, y, z of the centre C in the world frame [m];
alpha trim, beta yaw, gamma roll [rad], see :mod:`uvm_correction.core.rotation`)
is ``offset + sum(amplitude * sin(angular_frequency * t + phase))`` with
exact first and second time derivatives.

The paper's case (section 4)::

    Pc(t) = [0.05 sin 2t, -0.04 sin 1.5t, 0.03 sin 2t] m,
    alpha = 0.06 sin 2.5t,  beta = 0.04 cos 2t,  gamma = 0.06 cos 2t  rad,

where ``cos w t`` is written ``sin(w t + pi/2)``; at t = 0 the vehicle is
already turned (beta = 0.04, gamma = 0.06).

Configuration (:meth:`VehicleMotion.from_config`, :meth:`VehicleMotion.to_config`)::

    {"x": {"offset": 0.0,
           "terms": [{"amplitude": 0.05, "angular_frequency": 2.0, "phase": 0.0}]},
     "alpha": {...}, ...}

Axes are ``x y z alpha beta gamma``; a missing axis stands still (0), a
missing ``offset`` is 0, a missing ``terms`` is empty, a missing ``phase`` is
0; ``amplitude`` and ``angular_frequency`` are required in a term. Numbers
are int or float (not bool) and finite.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple, TypeGuard

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core import rotation

FloatArray = NDArray[np.float64]

AXES: tuple[str, ...] = ("x", "y", "z", "alpha", "beta", "gamma")
"""Configuration keys, in the order position (x, y, z) then angles (alpha, beta, gamma)."""

_HALF_PI = 0.5 * math.pi


def _is_number(value: object) -> TypeGuard[int | float | np.integer | np.floating]:
    if isinstance(value, bool | np.bool_):
        return False
    return isinstance(value, int | float | np.integer | np.floating)


def _finite(value: float, name: str) -> float:
    if not _is_number(value) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class SineTerm:
    """``amplitude * sin(angular_frequency * t + phase)``."""

    amplitude: float  # [m] or [rad]
    angular_frequency: float  # [rad/s]
    phase: float = 0.0  # [rad]

    def __post_init__(self) -> None:
        for name in ("amplitude", "angular_frequency", "phase"):
            object.__setattr__(self, name, _finite(getattr(self, name), name))


@dataclass(frozen=True)
class SineSeries:
    """``offset + sum of terms``, with exact time derivatives."""

    offset: float = 0.0
    terms: tuple[SineTerm, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "offset", _finite(self.offset, "offset"))
        terms = tuple(self.terms)
        for term in terms:
            if not isinstance(term, SineTerm):
                raise ValueError(f"terms must be SineTerm, got {term!r}")
        object.__setattr__(self, "terms", terms)

    def value(self, t: ArrayLike) -> FloatArray:
        return self._sum(t, self.offset, np.sin, lambda amplitude, w: amplitude)

    def rate(self, t: ArrayLike) -> FloatArray:
        return self._sum(t, 0.0, np.cos, lambda amplitude, w: amplitude * w)

    def acceleration(self, t: ArrayLike) -> FloatArray:
        return self._sum(t, 0.0, np.sin, lambda amplitude, w: amplitude * w * w, np.subtract)

    def _sum(
        self,
        t: ArrayLike,
        start: float,
        wave: np.ufunc,
        gain: Callable[[float, float], float],
        accumulate: np.ufunc = np.add,
    ) -> FloatArray:
        """``start``, then each term's ``gain(amplitude, angular_frequency) * wave(w t + phase)``
        accumulated (added, or subtracted): a derivative as sin or cos, not by a phase shift that
        would round differently."""
        ta = np.asarray(t, dtype=float)
        out = np.full(ta.shape, start)
        for term in self.terms:
            w = term.angular_frequency
            accumulate(out, gain(term.amplitude, w) * wave(w * ta + term.phase), out=out)
        return out


@dataclass(frozen=True)
class VehicleSamples:
    """The vehicle's motion at a series of times."""

    times: FloatArray  # (N,) [s]
    position: FloatArray  # (N, 3) of C in the world frame [m]
    velocity: FloatArray  # (N, 3) [m/s]
    acceleration: FloatArray  # (N, 3) [m/s^2]
    angles: FloatArray  # (N, 3) (alpha, beta, gamma) [rad]
    angle_rates: FloatArray  # (N, 3) [rad/s]
    angle_accelerations: FloatArray  # (N, 3) [rad/s^2]

    def rotation(self) -> FloatArray:
        """Body-to-world rotations (N, 3, 3) of eq. (4)."""
        return rotation.rotation_matrix(self.angles[..., 0], self.angles[..., 1], self.angles[..., 2])

    def angular_velocity_body(self) -> FloatArray:
        """Body-frame angular velocity (N, 3) [rad/s]."""
        return rotation.angular_velocity_body(self.angles, self.angle_rates)

    def angular_acceleration_body(self) -> FloatArray:
        """Body-frame angular acceleration (N, 3) [rad/s^2]."""
        return rotation.angular_acceleration_body(self.angles, self.angle_rates, self.angle_accelerations)


class _TermTable(NamedTuple):
    """The K terms of a :class:`VehicleMotion` as arrays, for :meth:`VehicleMotion.sample`.

    A sample is one row of 18 columns: the values, then the rates, then the accelerations
    of the six coordinates in :data:`AXES` order, ``[sin(phase), cos(phase)] @ gain + offset``
    with ``phase = angular_frequency t + phase``. The columns of a coordinate without terms
    (``standing``) are set to the offset afterwards, so that they do not depend on t at all,
    as in :class:`SineSeries`.
    """

    angular_frequency: FloatArray  # (K,) [rad/s]
    phase: FloatArray  # (K,) [rad]
    gain: FloatArray  # (2K, 18): amplitude (value), amplitude w (rate), -amplitude w^2 (acceleration)
    offset: FloatArray  # (18,)
    standing: NDArray[np.intp]  # columns of the coordinates without terms


@dataclass(frozen=True)
class VehicleMotion:
    """Displacement laws of the vehicle: position of C [m] and attitude angles [rad]."""

    x: SineSeries = SineSeries()
    y: SineSeries = SineSeries()
    z: SineSeries = SineSeries()
    alpha: SineSeries = SineSeries()
    beta: SineSeries = SineSeries()
    gamma: SineSeries = SineSeries()

    @classmethod
    def paper(cls) -> VehicleMotion:
        """The laws of the paper's section 4."""
        return cls(
            x=SineSeries(terms=(SineTerm(0.05, 2.0),)),
            y=SineSeries(terms=(SineTerm(-0.04, 1.5),)),
            z=SineSeries(terms=(SineTerm(0.03, 2.0),)),
            alpha=SineSeries(terms=(SineTerm(0.06, 2.5),)),
            beta=SineSeries(terms=(SineTerm(0.04, 2.0, _HALF_PI),)),
            gamma=SineSeries(terms=(SineTerm(0.06, 2.0, _HALF_PI),)),
        )

    @classmethod
    def still(cls) -> VehicleMotion:
        """A vehicle that does not move."""
        return cls()

    def series(self) -> tuple[SineSeries, ...]:
        """The six series in :data:`AXES` order."""
        return tuple(getattr(self, axis) for axis in AXES)

    def sample(self, times: ArrayLike) -> VehicleSamples:
        """Position, angles and their derivatives at ``times`` (1-D, or a scalar as one sample)."""
        ta = np.atleast_1d(np.asarray(times, dtype=float))
        if ta.ndim != 1:
            raise ValueError(f"times must be 1-D, got shape {ta.shape}")
        table = self._terms
        phase = np.multiply.outer(ta, table.angular_frequency)
        phase += table.phase
        out = np.concatenate((np.sin(phase), np.cos(phase)), 1) @ table.gain
        out += table.offset
        if table.standing.size:  # exactly the offset, even where a NaN time made sin @ gain NaN
            out[:, table.standing] = table.offset[table.standing]
        return VehicleSamples(
            times=ta,
            position=out[:, 0:3],
            angles=out[:, 3:6],
            velocity=out[:, 6:9],
            angle_rates=out[:, 9:12],
            acceleration=out[:, 12:15],
            angle_accelerations=out[:, 15:18],
        )

    @cached_property
    def _terms(self) -> _TermTable:
        """Every term of the six series as arrays, so that :meth:`sample` is a few numpy calls
        for any number of times (a loop over 18 series costs ~0.1 ms even for one time)."""
        terms = [(axis, term) for axis, s in enumerate(self.series()) for term in s.terms]
        count = len(terms)
        gain = np.zeros((2 * count, 18))  # rows: sin of each term, then cos; columns: see _TermTable
        for i, (axis, term) in enumerate(terms):
            amplitude, w = term.amplitude, term.angular_frequency
            gain[i, axis] = amplitude
            gain[count + i, 6 + axis] = amplitude * w
            gain[i, 12 + axis] = -(amplitude * w * w)
        standing = [axis for axis, s in enumerate(self.series()) if not s.terms]
        offset = np.zeros(18)
        offset[:6] = [s.offset for s in self.series()]
        return _TermTable(
            angular_frequency=np.array([term.angular_frequency for _, term in terms]),
            phase=np.array([term.phase for _, term in terms]),
            gain=gain,
            offset=offset,
            standing=np.array([block + axis for block in (0, 6, 12) for axis in standing], dtype=np.intp),
        )

    def to_config(self) -> dict[str, object]:
        """Plain-data form (dicts, lists, floats) accepted by :meth:`from_config`."""
        return {
            axis: {
                "offset": s.offset,
                "terms": [
                    {"amplitude": t.amplitude, "angular_frequency": t.angular_frequency, "phase": t.phase}
                    for t in s.terms
                ],
            }
            for axis, s in zip(AXES, self.series(), strict=True)
        }

    @classmethod
    def from_config(cls, config: Mapping[str, object], name: str = "vehicle_motion") -> VehicleMotion:
        """Build from plain data; ValueError naming the key path (``name.axis.terms[i].key``)."""
        mapping = _mapping(config, name)
        _known(mapping, AXES, name)
        return cls(**{axis: _series(mapping[axis], f"{name}.{axis}") for axis in AXES if axis in mapping})


# --------------------------------------------------------------------------------------------
# Configuration parsing.
# --------------------------------------------------------------------------------------------


def _mapping(value: object, path: str) -> Mapping[str, object]:
    if not isinstance(value, Mapping):
        raise ValueError(f"{path}: expected a mapping, got {type(value).__name__}")
    for key in value:
        if not isinstance(key, str):
            raise ValueError(f"{path}: keys must be strings, got {key!r}")
    return value


def _known(mapping: Mapping[str, object], allowed: Sequence[str], path: str) -> None:
    for key in mapping:
        if key not in allowed:
            raise ValueError(f"{path}.{key}: unknown key (allowed: {', '.join(allowed)})")


def _number(value: object, path: str) -> float:
    if not _is_number(value):
        raise ValueError(f"{path}: expected a number, got {type(value).__name__} {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{path}: expected a finite number, got {value!r}")
    return number


def _series(value: object, path: str) -> SineSeries:
    mapping = _mapping(value, path)
    _known(mapping, ("offset", "terms"), path)
    offset = _number(mapping["offset"], f"{path}.offset") if "offset" in mapping else 0.0
    raw_terms = mapping.get("terms", ())
    if isinstance(raw_terms, str | bytes) or not isinstance(raw_terms, Sequence):
        raise ValueError(f"{path}.terms: expected a list, got {type(raw_terms).__name__}")
    terms = []
    for i, raw in enumerate(raw_terms):
        term_path = f"{path}.terms[{i}]"
        term = _mapping(raw, term_path)
        _known(term, ("amplitude", "angular_frequency", "phase"), term_path)
        for required in ("amplitude", "angular_frequency"):
            if required not in term:
                raise ValueError(f"{term_path}.{required}: missing key")
        terms.append(
            SineTerm(
                amplitude=_number(term["amplitude"], f"{term_path}.amplitude"),
                angular_frequency=_number(term["angular_frequency"], f"{term_path}.angular_frequency"),
                phase=_number(term["phase"], f"{term_path}.phase") if "phase" in term else 0.0,
            )
        )
    return SineSeries(offset=offset, terms=tuple(terms))


def _smoothstep(tau: float) -> tuple[float, float, float]:
    """``s = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7`` and its first two derivatives in tau.

    From 0 to 1 with its first three derivatives zero at both ends, so the blend's jerk is
    continuous too: an estimator predicting 0.1 s ahead across t = 0 sees no jerk step (with the
    quintic it did: 1.4 mm of prediction error at t = 0 against 0.4 mm later, at latency 0.1 s)."""
    t2 = tau * tau
    rest = 1.0 - tau
    return (
        t2 * t2 * (35.0 - 84.0 * tau + 70.0 * t2 - 20.0 * t2 * tau),
        140.0 * t2 * tau * rest**3,
        420.0 * t2 * rest * rest * (1.0 - 2.0 * tau),
    )


def started_sample(motion: VehicleMotion, t: float, lead: float) -> VehicleSamples:
    """The motion of a vehicle that rests at the law's pose of ``t = -lead`` and joins the law by t = 0.

    For ``t >= 0`` (or ``lead`` 0) this is ``motion.sample(t)`` exactly. For ``t <= -lead`` the vehicle
    stands still at the pose of ``-lead``. In between, every coordinate is
    ``x_rest + s(tau) (x_law(t) - x_rest)``, ``tau = (t + lead) / lead``, with the septic smoothstep
    ``s`` (zero first, second and third derivatives at both ends): position, velocity, acceleration
    and jerk are continuous throughout, so an accelerometer sees the whole start (a velocity step
    would be an impulse no IMU measures) and a prediction across t = 0 sees no jerk step.
    """
    law = motion.sample(t)
    if lead <= 0.0 or t >= 0.0:
        return law
    rest = motion.sample(-lead)
    zero = np.zeros_like(rest.velocity)
    if t <= -lead:
        return VehicleSamples(law.times, rest.position, zero, zero, rest.angles, zero, zero)
    s, ds, dds = _smoothstep((t + lead) / lead)
    ds, dds = ds / lead, dds / (lead * lead)

    def blend(x0: FloatArray, x: FloatArray, v: FloatArray, a: FloatArray) -> tuple[FloatArray, ...]:
        dx = x - x0
        return x0 + s * dx, ds * dx + s * v, dds * dx + 2.0 * ds * v + s * a

    position, velocity, acceleration = blend(rest.position, law.position, law.velocity, law.acceleration)
    angles, rates, accelerations = blend(rest.angles, law.angles, law.angle_rates, law.angle_accelerations)
    return VehicleSamples(law.times, position, velocity, acceleration, angles, rates, accelerations)
