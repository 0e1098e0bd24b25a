"""The drive real underwater arms have: a joint servo in the arm's firmware (issue 21).

A Reach Alpha-class arm takes joint commands at 100 Hz over its serial link, a Bravo-class
arm at 400-500 Hz over UDP; in the arm, each joint is a position (or velocity) servo with
its own speed and torque limits. The host never sees a motor voltage. This module is that
servo, on plain numbers, returning the joint torques a physics engine applies.

Command rate (zero-order hold)
    The servo samples the latest command the host has sent at its own ticks
    ``t_k = t_0 + k / command_rate`` (``t_0``: the first call) and holds it until the next
    tick; a command that arrives between two ticks is not seen before the next one, and of
    several only the latest counts (what a fixed-rate bus does). A sample that is not finite or
    has the wrong shape is dropped (the previous one is held; :attr:`JointServo.rejected`
    counts them).

Setpoint
    ``interpolation="hold"``: the setpoint target is the held sample (a staircase).
    ``"extrapolate"`` (the default): the held sample plus its rate from the previous sample
    times the time since its tick (a first-order hold): a ramp commanded at 100 Hz is then
    followed without the half-period lag of the staircase, as a firmware's setpoint generator
    does with a stream of positions. The setpoint follows its target through a
    :class:`~uvm_correction.core.drives.control.ReferenceLimiter`: unchanged while the target
    moves as the joint can, else led there within the joint's speed limit and an acceleration
    limit of :data:`ACCELERATION_SHARE` of its torque over its inertia, and always within the
    position limits. In ``mode="velocity"`` the
    command is a joint velocity (clipped to the speed limit) that the setpoint integrates.

Control law (per joint, on the physics' own step)
    ``tau = J [s'' + 3 w (s' - q') + 3 w^2 (s - q) + w^3 integral(s - q) dt]``, clipped to the
    torque limit (``s``: the setpoint; ``J s''`` feeds its acceleration forward). For a rigid
    joint of inertia ``J`` this puts all three closed-loop poles at ``-w`` (``(s + w)^3``):
    critically damped, settling in about ``6 / w``, the setpoint followed exactly while it
    moves within the limits, and no steady error under a constant load (buoyancy, the
    vehicle's acceleration) thanks to the integral. ``w`` is the stated bandwidth
    (:attr:`ServoParameters.bandwidth`); the gains follow from each joint's inertia
    (:func:`joint_inertia`: the diagonal of the arm's mass matrix at a pose), so the same
    bandwidth holds on a heavy shoulder and a light wrist. The integral stops while the torque
    saturates (anti-windup).

Units: radians (metres for a prismatic joint), seconds, N m (N), kg m^2 (kg).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.drives.control import Reference, ReferenceLimiter

FloatArray = NDArray[np.float64]

ServoMode = Literal["position", "velocity"]
Interpolation = Literal["hold", "extrapolate"]

SERVO_MODES: tuple[str, ...] = ("position", "velocity")
INTERPOLATIONS: tuple[str, ...] = ("hold", "extrapolate")

ALPHA_COMMAND_RATE = 100.0
"""[Hz] Reach Alpha-class arms: joint commands at 100 Hz over a 115200-baud serial link."""
BRAVO_COMMAND_RATE = 400.0
"""[Hz] Reach Bravo-class arms: position requests at 400 Hz over UDP (500 Hz configurations exist)."""

DEFAULT_BANDWIDTH = 30.0
"""[rad/s] the servo's closed-loop bandwidth (triple pole at -30 rad/s, about 5 Hz): a sixth of a
100 Hz command rate's 314 rad/s Nyquist frequency, so a command stream at 100 Hz is followed
without exciting the loop at the rate it is sampled, and 0.03 of the 1 kHz physics rate (the
explicit torque stays stable with up to twice the inertia error either way)."""

ACCELERATION_SHARE = 0.5
"""Share of a joint's torque limit its setpoint may ask for to accelerate (``a = share * effort / J``):
the other half is left to the loop for the loads it does not know (buoyancy, the vehicle's motion)."""

_TICK_EPS = 1e-9
"""[s] a call this close before a tick counts as on it (float times on a 1 ms grid)."""


@dataclass(frozen=True)
class ServoParameters:
    """What the arm's firmware offers: command rate, mode, setpoint interpolation, bandwidth."""

    command_rate: float = ALPHA_COMMAND_RATE
    """[Hz] rate at which the servo takes the host's latest command."""
    mode: ServoMode = "position"
    """``position``: commands are joint positions; ``velocity``: joint velocities."""
    interpolation: Interpolation = "extrapolate"
    """``hold`` (staircase) or ``extrapolate`` (first-order hold of the samples, position mode)."""
    bandwidth: float = DEFAULT_BANDWIDTH
    """[rad/s] the closed-loop triple pole ``-w`` (module text)."""

    def __post_init__(self) -> None:
        for name in ("command_rate", "bandwidth"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"ServoParameters.{name} must be finite and > 0, got {value!r}")
        if self.mode not in SERVO_MODES:
            raise ValueError(f"ServoParameters.mode must be one of {SERVO_MODES}, got {self.mode!r}")
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(
                f"ServoParameters.interpolation must be one of {INTERPOLATIONS}, got {self.interpolation!r}"
            )

    @property
    def command_period(self) -> float:
        """[s] time between two command samples."""
        return 1.0 / self.command_rate


@dataclass(frozen=True)
class ServoLimits:
    """Per joint: position limits, speed limit, torque limit (each (n,); infinite = none)."""

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    effort: FloatArray
    joints: int = field(init=False)

    def __post_init__(self) -> None:
        names = ("lower", "upper", "velocity", "effort")
        arrays = [np.array(getattr(self, n), dtype=float).reshape(-1) for n in names]
        if len({a.shape for a in arrays}) != 1:
            raise ValueError(f"servo limit arrays must have one shape, got {[a.shape for a in arrays]}")
        for name, array in zip(names, arrays, strict=True):
            if np.any(np.isnan(array)):
                raise ValueError(f"ServoLimits.{name} holds NaN")
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        if np.any(self.lower > self.upper):
            raise ValueError("ServoLimits: lower position limit above upper")
        if np.any(self.velocity <= 0.0) or np.any(self.effort <= 0.0):
            raise ValueError("ServoLimits: velocity and effort limits must be > 0")
        object.__setattr__(self, "joints", int(arrays[0].shape[0]))

    @classmethod
    def from_joint_limits(cls, limits: object) -> ServoLimits:
        """From an object with lower, upper, velocity and effort arrays (``SerialArm.limits``)."""
        return cls(
            *(np.asarray(getattr(limits, n), dtype=float) for n in ("lower", "upper", "velocity", "effort"))
        )

    @classmethod
    def unlimited(cls, joints: int) -> ServoLimits:
        inf = np.full(joints, math.inf)
        return cls(-inf, inf, inf, inf)


def joint_inertia(mass_matrix: ArrayLike) -> FloatArray:
    """Each joint's own inertia: the diagonal of the arm's joint-space mass matrix at a pose."""
    matrix = np.asarray(mass_matrix, dtype=float)
    if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
        raise ValueError(f"mass matrix must be square, got shape {matrix.shape}")
    diagonal = np.diag(matrix).copy()
    if not (np.isfinite(diagonal).all() and np.all(diagonal > 0.0)):
        raise ValueError(
            f"mass matrix diagonal must be finite and > 0 (a link without inertia?), got {diagonal}"
        )
    return diagonal


def arm_joint_inertia(model: object, q: ArrayLike) -> FloatArray:
    """:func:`joint_inertia` of a Pinocchio model (a ``SerialArm.model``) at joint vector ``q``."""
    import pinocchio as pin

    data = model.createData()  # type: ignore[attr-defined]
    matrix = pin.crba(model, data, np.asarray(q, dtype=float))
    return joint_inertia(np.triu(matrix) + np.triu(matrix, 1).T)


class JointServo:
    """``n`` joint servos sampling the host's commands at ``command_rate`` (module text).

    ``inertia``: each joint's inertia [kg m^2] (:func:`joint_inertia`), from which the gains follow.
    Call :meth:`torque` once per physics step with the step's time, the joint state and the latest
    command the host has sent (None before the first: the servo holds where it is).
    """

    def __init__(
        self,
        params: ServoParameters,
        limits: ServoLimits,
        inertia: ArrayLike | Sequence[float],
        *,
        timestep: float = 1e-3,
    ) -> None:
        if not (math.isfinite(timestep) and timestep > 0.0):
            raise ValueError(f"timestep must be finite and > 0, got {timestep!r}")
        self.timestep = float(timestep)
        self.params = params
        self.limits = limits
        self.joints = limits.joints
        j = np.asarray(inertia, dtype=float).reshape(-1)
        if j.shape != (self.joints,):
            raise ValueError(f"inertia must have one value per joint ({self.joints}), got {j.shape}")
        if not (np.isfinite(j).all() and np.all(j > 0.0)):
            raise ValueError(f"inertia must be finite and > 0 per joint, got {j}")
        self.inertia: FloatArray = j
        w = params.bandwidth
        self.kp: FloatArray = 3.0 * w * w * j
        """[N m/rad] position gain."""
        self.kd: FloatArray = 3.0 * w * j
        """[N m s/rad] velocity gain."""
        self.ki: FloatArray = w**3 * j
        """[N m/(rad s)] integral gain."""
        self.acceleration_limit: FloatArray = ACCELERATION_SHARE * limits.effort / j
        """[rad/s^2] the setpoint's acceleration limit: :data:`ACCELERATION_SHARE` of the torque limit."""
        self._vmax = limits.velocity
        self._limiter = ReferenceLimiter(
            limits.lower, limits.upper, limits.velocity, self.acceleration_limit, self.timestep
        )
        self._zeros = np.zeros(self.joints)
        self._zeros.setflags(write=False)
        self.rejected = 0
        """Command samples dropped (not finite, wrong shape)."""
        self.saturated: NDArray[np.bool_] = np.zeros(self.joints, dtype=bool)
        """Per joint: whether the last torque was clipped to the torque limit."""
        self.reset()

    def reset(self, position: ArrayLike | None = None) -> None:
        """Forget the commands and the clock; hold ``position`` (or the first state seen)."""
        self._setpoint: FloatArray | None = None
        self._setpoint_rate: FloatArray = np.zeros(self.joints)
        self._setpoint_acceleration: FloatArray = np.zeros(self.joints)
        self._velocity_target: FloatArray = np.zeros(self.joints)
        self._integral: FloatArray = np.zeros(self.joints)
        self._sample: FloatArray | None = None
        self._sample_rate: FloatArray = np.zeros(self.joints)
        self._sample_time = -math.inf
        self._next_tick = -math.inf
        self._time: float | None = None
        if position is not None:
            self._setpoint = self._clip_position(np.asarray(position, dtype=float).reshape(-1).copy())

    @property
    def setpoint(self) -> FloatArray | None:
        """The servo's current setpoint (None before the first call)."""
        return None if self._setpoint is None else self._setpoint.copy()

    @property
    def sample(self) -> FloatArray | None:
        """The command sample held since the latest tick (None before the first command)."""
        return None if self._sample is None else self._sample.copy()

    def samples_at(self, time: float) -> bool:
        """Whether a call at ``time`` [s] takes a new command sample (the first call does)."""
        return time + _TICK_EPS >= self._next_tick

    @property
    def sample_time(self) -> float:
        """[s] the tick at which :attr:`sample` was taken (-inf before the first)."""
        return self._sample_time

    def _clip_position(self, q: FloatArray) -> FloatArray:
        return np.minimum(np.maximum(q, self.limits.lower), self.limits.upper)

    def _take_sample(self, tick: float, command: ArrayLike | None) -> None:
        if command is None:
            return
        value = np.asarray(command, dtype=float).reshape(-1)
        if value.shape != (self.joints,) or not np.isfinite(value).all():
            self.rejected += 1
            return
        value = value.copy()
        if self.params.mode == "position":
            # The rate between two samples is the stream's rate only when they are one period apart.
            one_period = (
                abs(tick - self._sample_time - self.params.command_period) < 0.5 * self.params.command_period
            )
            if self._sample is not None and one_period:
                self._sample_rate = (value - self._sample) * self.params.command_rate
            else:
                self._sample_rate = np.zeros(self.joints)
        self._sample = value
        self._sample_time = tick

    def _advance_clock(self, time: float, command: ArrayLike | None) -> None:
        period = self.params.command_period
        if self._next_tick == -math.inf:
            self._next_tick = time
        if time + _TICK_EPS >= self._next_tick:
            ticks = math.floor((time + _TICK_EPS - self._next_tick) / period)
            tick = self._next_tick + ticks * period
            self._take_sample(tick, command)
            self._next_tick = tick + period

    def _target(self, time: float, position: FloatArray) -> FloatArray:
        if self._sample is None:
            return self._setpoint if self._setpoint is not None else position
        if self.params.interpolation == "extrapolate":
            elapsed = min(max(time - self._sample_time, 0.0), self.params.command_period)
            return self._sample + self._sample_rate * elapsed
        return self._sample

    def _move_setpoint(self, time: float, position: FloatArray) -> None:
        assert self._setpoint is not None
        zeros = self._zeros
        if self.params.mode == "velocity":
            rate = (
                zeros
                if self._sample is None
                else np.minimum(np.maximum(self._sample, -self._vmax), self._vmax)
            )
            self._velocity_target = self._clip_position(self._velocity_target + rate * self.timestep)
            target = self._velocity_target
        else:
            rate = self._sample_rate if self.params.interpolation == "extrapolate" else zeros
            target = self._clip_position(self._target(time, position))
        # The module's own finite (n,) arrays: the limiter's per-tick path without Reference's checks.
        limited = self._limiter.limit(Reference._unchecked(target, rate, zeros))
        self._setpoint = limited.position
        self._setpoint_rate = limited.velocity
        self._setpoint_acceleration = limited.acceleration

    def torque(
        self, time: float, position: ArrayLike, velocity: ArrayLike, command: ArrayLike | None
    ) -> FloatArray:
        """The joint torques over the physics step that starts at ``time`` (module text)."""
        q = np.asarray(position, dtype=float).reshape(-1)
        qd = np.asarray(velocity, dtype=float).reshape(-1)
        if q.shape != (self.joints,) or qd.shape != (self.joints,):
            raise ValueError(f"joint state must have {self.joints} values, got {q.shape} and {qd.shape}")
        if not (np.isfinite(q).all() and np.isfinite(qd).all()):
            raise ValueError(f"joint state must be finite, got q={q}, q'={qd}")
        if self._time is not None and time < self._time:
            raise ValueError(f"servo time went back: {time!r} after {self._time!r}")
        dt = 0.0 if self._time is None else time - self._time
        first = self._time is None
        self._time = float(time)
        if self._setpoint is None:
            self._setpoint = self._clip_position(q.copy())
        if first:
            self._limiter.reset(self._setpoint)
            self._velocity_target = self._setpoint.copy()
        self._advance_clock(time, command)
        if not first and dt > 0.0:
            self._move_setpoint(time, q)
            assert self._setpoint is not None
            error = self._setpoint - q
            # Anti-windup: the integral holds on the joints that saturated over the last step.
            self._integral = np.where(self.saturated, self._integral, self._integral + error * self.timestep)
        error = self._setpoint - q
        raw = (
            self.inertia * self._setpoint_acceleration
            + self.kp * error
            + self.kd * (self._setpoint_rate - qd)
            + self.ki * self._integral
        )
        effort = self.limits.effort
        self.saturated = np.abs(raw) > effort
        return np.minimum(np.maximum(raw, -effort), effort)
