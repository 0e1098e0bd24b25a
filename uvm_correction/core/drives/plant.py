"""The arm plant stage of Fig. 3: control system (CS) + actuators + joints, ROS-free.

:class:`ArmPlant` holds the joint state ``(q, q')``, the
:class:`~uvm_correction.core.drives.control.ReferenceEstimator` that turns the stream of
joint commands ``q*`` into ``(q*, q*', q*'')``, the control law and the exactly
discretised actuators (:class:`~uvm_correction.core.drives.actuator.DiscreteActuator`).
Times are float seconds on one clock (the node passes seconds since its own
epoch, so that the values stay small and keep their resolution).

Fixed time grid
    The physics runs on the grid ``t_k = t_0 + k h`` (``h`` = ``period``), whatever
    the times at which :meth:`ArmPlant.advance_to` is called: ``advance_to(t)``
    takes every grid step up to the last ``t_k <= t`` (none if ``t`` is before the
    next grid point). ``t_0`` is the time of the first :meth:`advance_to` call (or
    ``start_time``). Each step: the reference at ``t_k`` from the estimator, the
    control law's voltage, held constant over ``[t_k, t_k + h]`` (zero-order
    hold), the exact actuator step, then the joint limits. Splitting one call
    into several (a timer's jitter) therefore gives the same states to the last
    bit, as long as the commands have arrived before the plant reaches their
    stamps.

Commands
    :meth:`ArmPlant.command` takes ``(stamp, q*)``, ``stamp`` being the time of
    the desired point that ``q*`` encodes. Accepted commands wait in a queue and
    enter the estimator when the plant's step time reaches their stamp, so the
    reference at ``t_k`` uses only the commands stamped at or before ``t_k``
    (causal in the commands' own time, and independent of their arrival time).
    A command that arrives late (stamp already passed) enters at the next step.
    With ``command_delay`` D > 0 a command enters at its stamp + D instead:
    as long as every command arrives within D of its stamp, the plant's states
    are then a function of the command stream alone, not of when the messages
    happened to arrive (a jitter buffer: a recorded run and its replay give the
    same arm), at the price of extrapolating the fit D further.
    Because the estimator extrapolates its fit to ``t_k`` (at most
    ``command_timeout`` beyond the latest stamp), the reference is the command
    stream predicted to the plant's own time: a pipeline latency shorter than
    :data:`FIT_EXTRAPOLATION` is compensated to first and second order instead
    of showing up as a lag of the arm; further out the reference coasts at
    the fit's velocity.

    Refused (the reason is returned as a :class:`CommandResult`): wrong shape
    or non-finite values; a stamp not later than the latest accepted one
    (out of order or duplicate); a stamp more than ``max_age`` behind the
    plant's time (stale) or more than ``max_lead`` ahead of it (another
    clock). A command later than ``command_timeout`` but within ``max_age`` is
    kept: it still tells the estimator where the stream is going.

Hold
    Before the first command, and whenever the plant's time passes the latest
    applied command stamp by more than ``command_timeout``, the plant holds
    (:attr:`ArmPlant.hold_reason` says why): the reference brakes within the
    joint limits and stays where it comes to rest (no jump, no turning back),
    zero velocity and acceleration. A late command stamped before the plant's
    time minus ``command_timeout`` joins the estimator's window but does not
    end the hold: an old command is never taken for a new one. Only a fresh
    one (stamp within ``command_timeout`` of the plant's time) ends it; the
    reference then goes on from the estimator's fit, and if that lies away
    from the held position it gets there through the
    :class:`~uvm_correction.core.drives.control.ReferenceLimiter`, within the velocity
    and acceleration limits. After a gap longer than ``max_age`` the estimator
    restarts from the new command. With no initial position the plant has no
    state until the first accepted command, which becomes the initial state,
    at rest.

Joint limits (:class:`PlantLimits`: position and velocity from the URDF, acceleration
given apart, since the URDF format has none)
    Reference: clipped to the position limits (velocity and acceleration zeroed
    on the clipped joints), then through the
    :class:`~uvm_correction.core.drives.control.ReferenceLimiter`, which passes a
    smooth reference unchanged and leads a stepping one within the velocity
    and acceleration limits. Drive: the control law's voltage is clipped to
    the window in which the actuator's acceleration ``(k u - q') / T1`` stays
    within the acceleration limit and its steady speed ``k u`` within the
    velocity limit; since ``q'`` tends to ``k u`` over the held step, both hold
    over the whole step (a drive's current and speed limiters). Last resort
    after each step: a joint beyond a position limit is put back on it with
    zero velocity (a hard stop) and a speed beyond the limit is clipped.

Outputs (:class:`PlantState`)
    ``q``, ``q'`` at the grid time, the voltage applied over the last step, the
    joint acceleration ``q'' = (k u - q') / T1`` of the actuator model at the end
    of that step (zero on a joint held by a hard stop) for the inverse dynamics,
    and the reference used in the last step.

Waiting for late commands (:meth:`ArmPlant.horizon`)
    A simulated arm should not pay for the simulation's own scheduling: when the
    process that runs it is starved of CPU, the commands of the stall wait in its
    queue while the clock moves on, and stepping to the clock would extrapolate
    the fit of commands that are already there. So the caller advances only to
    :meth:`ArmPlant.horizon`: not past the newest accepted command (plus
    ``command_delay``), never less than the clock minus ``wait``, never past
    the clock, and the clock itself while holding. Each step then has every
    command stamped up to its time, whenever they arrived within ``wait``: the
    arm is a function of the command stream alone (a jitter buffer that costs
    no extrapolation; what is published lags the clock by the pipeline's
    delay, a few ms, and carries the grid time). Commands later than ``wait``
    are late for the arm too: it extrapolates, then holds, as before.

The module also holds :class:`PointHistory` and :class:`PoseHistory`, the small
time-series interpolators the plant node uses to bring the vehicle's pose and
the desired point to the plant's time.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.drives.actuator import ActuatorParameters, DiscreteActuator, per_joint
from uvm_correction.core.drives.control import (
    Controller,
    Reference,
    ReferenceEstimator,
    ReferenceLimiter,
    clamp,
)
from uvm_correction.core.rotation import slerp
from uvm_correction.core.vehicle.pose_at import Policy, bracket

FloatArray = NDArray[np.float64]

FIT_EXTRAPOLATION = 0.05
"""[s] past the newest command (and ``command_delay``) the reference coasts at the fit's velocity
instead of following the polynomial (:class:`~uvm_correction.core.drives.control.ReferenceEstimator`)."""

_GRID_EPS = 1e-9
"""Fraction of a period by which a requested time may fall short of a grid point and still reach it."""


class CommandResult(enum.Enum):
    """Outcome of :meth:`ArmPlant.command`."""

    ACCEPTED = "accepted"
    INVALID = "invalid (wrong shape or not finite)"
    OUT_OF_ORDER = "out of order (stamp not after the latest accepted)"
    STALE = "stale (stamp older than the plant's time by more than max_age)"
    FUTURE = "too far ahead of the plant's time"

    @property
    def accepted(self) -> bool:
        return self is CommandResult.ACCEPTED


class HoldReason(enum.Enum):
    """Why :class:`ArmPlant` holds (``NONE`` while it follows the commands)."""

    NONE = "following the commands"
    NO_COMMAND = "no joint command yet"
    TIMEOUT = "no fresh joint command (none within command_timeout)"
    RESTART = "clock went back: plant restarted, waiting for a fresh joint command"
    STALL = "stall longer than the catch-up bound passed over at rest"


@dataclass(frozen=True)
class PlantLimits:
    """Per-joint limits: positions [rad], velocity [rad/s], acceleration [rad/s^2] (each (n,))."""

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    acceleration: FloatArray

    def __post_init__(self) -> None:
        arrays = [np.array(getattr(self, n), dtype=float).reshape(-1) for n in self._names()]
        if len({a.shape for a in arrays}) != 1:
            raise ValueError(f"limit arrays must have one shape, got {[a.shape for a in arrays]}")
        for name, array in zip(self._names(), arrays, strict=True):
            if np.any(np.isnan(array)):
                raise ValueError(f"PlantLimits.{name} holds NaN")
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        if np.any(self.lower > self.upper):
            raise ValueError("lower position limit above upper")
        if np.any(self.velocity <= 0.0) or np.any(self.acceleration <= 0.0):
            raise ValueError("velocity and acceleration limits must be > 0")

    @staticmethod
    def _names() -> tuple[str, ...]:
        return ("lower", "upper", "velocity", "acceleration")

    @classmethod
    def from_joint_limits(cls, limits: object) -> PlantLimits:
        """From an object with lower, upper, velocity and acceleration arrays (``ArmModel.limits``)."""
        return cls(*(np.asarray(getattr(limits, n), dtype=float) for n in cls._names()))

    @classmethod
    def unlimited(cls, joints: int) -> PlantLimits:
        inf = np.full(joints, math.inf)
        return cls(-inf, inf, inf, inf)

    @property
    def joints(self) -> int:
        return int(self.lower.shape[0])


@dataclass(frozen=True, eq=False)
class PlantState:
    """The plant at one grid time (see the module text); arrays (n,)."""

    time: float
    """Grid time [s]."""
    position: FloatArray
    """q [rad]."""
    velocity: FloatArray
    """q' [rad/s]."""
    acceleration: FloatArray
    """q'' [rad/s^2] at ``time`` (actuator model), for the inverse dynamics."""
    voltage: FloatArray
    """Voltage applied over the last step [V] (after clipping)."""
    reference: Reference
    """Reference used in the last step."""
    holding: bool
    """True while the reference is held (no fresh command)."""


class ArmPlant:
    """CS + actuators + joints of ``joints`` decoupled joints on a fixed grid of ``period`` (module text).

    ``controller`` is any :class:`~uvm_correction.core.drives.control.Controller`; it
    should be built for the same ``period`` and ``actuator`` parameters.
    ``initial_position`` None: no state until the first command.
    """

    def __init__(
        self,
        controller: Controller,
        *,
        period: float = 1e-3,
        actuator: ActuatorParameters | Sequence[ActuatorParameters] | None = None,
        limits: PlantLimits | None = None,
        joints: int = 3,
        initial_position: ArrayLike | None = None,
        start_time: float | None = None,
        command_timeout: float = 0.1,
        max_age: float = 1.0,
        max_lead: float = 1.0,
        estimator_window: int = 5,
        estimator_degree: int = 2,
        command_delay: float = 0.0,
    ) -> None:
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"period must be finite and > 0, got {period!r}")
        if not (math.isfinite(command_timeout) and command_timeout > 0.0):
            raise ValueError(f"command_timeout must be finite and > 0, got {command_timeout!r}")
        if not (math.isfinite(max_lead) and max_lead >= 0.0):
            raise ValueError(f"max_lead must be finite and >= 0, got {max_lead!r}")
        if not (math.isfinite(command_delay) and 0.0 <= command_delay < command_timeout):
            raise ValueError(f"command_delay must be in [0, command_timeout), got {command_delay!r}")
        if not (math.isfinite(max_age) and max_age >= command_timeout):
            raise ValueError(f"max_age must be finite and >= command_timeout, got {max_age!r}")
        self.controller = controller
        self.period = float(period)
        self.joints = int(joints)
        self.joint_params = per_joint(actuator, self.joints)
        """Each joint's motor, gear and drive."""
        self.params = self.joint_params[0]
        """The first joint's (every joint's when they share one set)."""
        self.limits = limits if limits is not None else PlantLimits.unlimited(self.joints)
        if self.limits.joints != self.joints:
            raise ValueError(f"limits are for {self.limits.joints} joints, the plant has {self.joints}")
        self.command_timeout = float(command_timeout)
        self.command_delay = float(command_delay)
        self.max_lead = float(max_lead)
        self.max_age = float(max_age)
        self.actuator = DiscreteActuator(self.joint_params, self.period, joints=self.joints)
        self.estimator = ReferenceEstimator(
            joints=self.joints,
            window=estimator_window,
            degree=estimator_degree,
            max_extrapolation=self.command_timeout + self.command_delay,
            fit_extrapolation=self.command_delay + FIT_EXTRAPOLATION,
        )
        lim = self.limits
        self.limiter = ReferenceLimiter(lim.lower, lim.upper, lim.velocity, lim.acceleration, self.period)
        self._step_constants = [
            _StepConstants(
                lower=lower,
                upper=upper,
                velocity=velocity,
                speed_voltage=velocity / params.gain,
                acceleration_t1=acceleration * params.time_constant,
                gain=params.gain,
                time_constant=params.time_constant,
                voltage_limit=params.voltage_limit,
                zoh=zoh,
            )
            for lower, upper, velocity, acceleration, params, zoh in zip(
                lim.lower.tolist(),
                lim.upper.tolist(),
                lim.velocity.tolist(),
                lim.acceleration.tolist(),
                self.joint_params,
                self.actuator.joint_zoh,
                strict=True,
            )
        ]
        self._queue: deque[tuple[float, FloatArray]] = deque()
        self._latest_stamp = -math.inf
        self._applied_stamp = -math.inf
        self._t0: float | None = None if start_time is None else float(start_time)
        self._k = 0
        self._q: FloatArray | None = None
        self._qd = np.zeros(self.joints)
        self._u = np.zeros(self.joints)
        self._qdd = np.zeros(self.joints)
        self._held: Reference | None = None
        """The reference while holding (its position the hold position), else None."""
        self.hold_reason = HoldReason.NO_COMMAND
        """Why the plant holds; ``NONE`` while it follows the commands."""
        self._reference: Reference | None = None
        self.steps = 0
        """Grid steps taken since construction."""
        self.skipped_steps = 0
        """Grid steps passed over without physics by ``advance_to(..., max_steps=...)``."""
        self.limit_events = 0
        """Joint-steps on which a position (hard stop) or velocity limit acted after the step."""
        self.drive_limit_events = 0
        """Joint-steps on which the drive's acceleration or speed window clipped the control law."""
        self.refused: dict[CommandResult, int] = {r: 0 for r in CommandResult if not r.accepted}
        """Refused commands by reason."""
        self.accepted = 0
        if initial_position is not None:
            self._set_initial(initial_position)

    # ------------------------------------------------------------------ state

    @property
    def initialized(self) -> bool:
        """True once the joints have a state (initial position or first command)."""
        return self._q is not None

    @property
    def started(self) -> bool:
        """True once the time grid is fixed (first :meth:`advance_to` or ``start_time``)."""
        return self._t0 is not None

    @property
    def time(self) -> float:
        """The current grid time [s] (NaN before the grid is fixed)."""
        return math.nan if self._t0 is None else self._t0 + self._k * self.period

    @property
    def holding(self) -> bool:
        """True while the reference is held (no command yet or the latest one too old)."""
        return self._held is not None

    def set_command_timeout(self, seconds: float) -> None:
        """Change ``command_timeout`` [s] at run time (``max_age`` grows with it if needed)."""
        value = float(seconds)
        if not (math.isfinite(value) and value > self.command_delay):
            raise ValueError(f"command_timeout must be finite and > command_delay, got {seconds!r}")
        self.command_timeout = value
        self.max_age = max(self.max_age, value)
        self.estimator.max_extrapolation = value + self.command_delay

    def horizon(self, now: float, wait: float) -> float:
        """The time [s] to advance to at clock time ``now`` when late commands are waited for
        up to ``wait`` [s] (module text, "Waiting for late commands"); ``wait = 0``: ``now``."""
        if wait <= 0.0 or self.holding or not math.isfinite(self._latest_stamp):
            return now
        return min(now, max(now - wait, self._latest_stamp + self.command_delay))

    @property
    def latest_stamp(self) -> float:
        """Stamp of the latest accepted command [s] (-inf before any)."""
        return self._latest_stamp

    def state(self) -> PlantState:
        """The current state; raises ``LookupError`` before :attr:`initialized`."""
        if self._q is None:
            raise LookupError("the plant has no joint state yet (no initial position, no command)")
        reference = self._reference if self._reference is not None else Reference.hold(self._q)
        return PlantState(
            time=self.time,
            position=self._q.copy(),
            velocity=self._qd.copy(),
            acceleration=self._qdd.copy(),
            voltage=self._u.copy(),
            reference=reference,
            holding=self.holding,
        )

    def _set_initial(self, position: ArrayLike) -> None:
        q = np.array(position, dtype=float).reshape(-1)
        if q.shape != (self.joints,) or not np.all(np.isfinite(q)):
            raise ValueError(f"initial position must be {self.joints} finite values, got {position!r}")
        q = np.clip(q, self.limits.lower, self.limits.upper)
        self._q = q
        self._qd = np.zeros(self.joints)
        self._qdd = np.zeros(self.joints)
        self._u = np.zeros(self.joints)
        self._hold(q, HoldReason.NO_COMMAND)
        self._reference = Reference.hold(q)
        self.limiter.reset(q)

    def _hold(self, position: FloatArray, reason: HoldReason) -> None:
        self._held = Reference.hold(np.clip(position, self.limits.lower, self.limits.upper))
        self.hold_reason = reason

    def restart(self, time: float) -> None:
        """Re-base the grid at ``time`` (a clock that went back); keep the joints, at rest, holding.

        Pending commands and the estimator are dropped; the next command must
        only be later than ``time - max_age``.
        """
        self._t0 = float(time)
        self._k = 0
        self._queue.clear()
        self.estimator.reset()
        self._latest_stamp = -math.inf
        self._applied_stamp = -math.inf
        if self._q is not None:
            self._rest_at_reference(HoldReason.RESTART)

    def _rest_at_reference(self, reason: HoldReason) -> None:
        """Joints at rest, holding where the reference was (a restart or a stall passed over)."""
        self._qd = np.zeros(self.joints)
        self._qdd = np.zeros(self.joints)
        position = self._held_reference_position()
        self._hold(position, reason)
        self._reference = Reference.hold(position)
        self.limiter.reset(position)

    # ------------------------------------------------------------------ commands

    def command(self, stamp: float, q_star: ArrayLike) -> CommandResult:
        """Offer the joint command ``q*`` [rad] for time ``stamp`` [s]; see the module text."""
        try:
            t = float(stamp)
            q = np.array(q_star, dtype=float)  # a copy: it waits in the queue
        except (TypeError, ValueError):
            result = CommandResult.INVALID
        else:
            result = self._check(t, q)
        if not result.accepted:
            self.refused[result] += 1
            return result
        self._latest_stamp = t
        self.accepted += 1
        if self._q is None:
            self._set_initial(q)
        self._queue.append((t, q))
        return result

    def _check(self, t: float, q: FloatArray) -> CommandResult:
        # math.isfinite on the few floats: several times cheaper than np.isfinite(q).all()
        if q.shape != (self.joints,) or not (math.isfinite(t) and all(map(math.isfinite, q.tolist()))):
            return CommandResult.INVALID
        if t <= self._latest_stamp:
            return CommandResult.OUT_OF_ORDER
        if self._t0 is not None:
            now = self.time
            if t < now - self.max_age:
                return CommandResult.STALE
            if t > now + self.max_lead:
                return CommandResult.FUTURE
        return CommandResult.ACCEPTED

    # ------------------------------------------------------------------ stepping

    def advance_to(self, time: float, *, max_steps: int | None = None) -> int:
        """Take every grid step up to ``time`` [s]; return how many were taken.

        The first call fixes the grid at ``time`` (no step). With ``max_steps``,
        a longer gap (a stalled process, a clock jump) is first passed over
        without physics, the joints at rest and holding, and only the last
        ``max_steps`` steps are integrated (counted in :attr:`skipped_steps`).
        Before the joints have a state the grid moves on without physics.
        """
        t = float(time)
        if not math.isfinite(t):
            raise ValueError(f"time must be finite, got {time!r}")
        if self._t0 is None:
            self._t0 = t
            return 0
        target = math.floor((t - self._t0) / self.period + _GRID_EPS)
        count = target - self._k
        if count <= 0:
            return 0
        if self._q is None:
            self._k = target
            self._drop_queued_before(self.time)
            return 0
        if max_steps is not None and count > max_steps:
            skip = count - max(0, int(max_steps))
            self._skip(skip)
            count -= skip
        for _ in range(count):
            self._step()
        return count

    def _drop_queued_before(self, now: float) -> None:
        while len(self._queue) > 1 and self._queue[1][0] <= now:
            self._queue.popleft()

    def _skip(self, steps: int) -> None:
        self._k += steps
        self.skipped_steps += steps
        self._drop_queued_before(self.time)
        self._rest_at_reference(HoldReason.STALL)
        self.estimator.reset()

    def _held_reference_position(self) -> FloatArray:
        if self._reference is not None:
            return np.clip(self._reference.position, self.limits.lower, self.limits.upper)
        assert self._q is not None
        return self._q.copy()

    def _take_queued(self, due: float) -> FloatArray | None:
        """The queued commands stamped up to ``due`` into the estimator; the newest of them (None: none)."""
        newest = None
        while self._queue and self._queue[0][0] <= due:
            stamp, newest = self._queue.popleft()
            if self._held is not None and stamp > self._applied_stamp + self.max_age:
                self.estimator.reset()  # a new stream: do not fit it together with the old one
            self.estimator.add(stamp, newest)
            self._applied_stamp = stamp
        return newest

    def _current_reference(self, now: float) -> Reference:
        due = now - self.command_delay
        self._take_queued(due)
        fresh = len(self.estimator) > 0 and due <= self._applied_stamp + self.command_timeout
        if fresh:
            self._held = None
            self.hold_reason = HoldReason.NONE
        elif self._held is None or self.hold_reason is HoldReason.STALL:
            stop = self.limiter.stop_point()
            self._hold(stop if stop is not None else self._held_reference_position(), HoldReason.TIMEOUT)
        return self.limiter.limit(self._held if self._held is not None else self.estimator.reference(now))

    def _step(self) -> None:
        """One grid step (module text), joint by joint on floats.

        The joints are decoupled and there are a handful of them, so Python
        arithmetic costs less here than numpy's per-call overhead on tiny arrays.
        """
        assert self._q is not None
        reference = self._current_reference(self.time)
        voltages = np.asarray(self.controller.voltage(reference, self._q, self._qd), dtype=float)
        positions, velocities, applied, accelerations = [], [], [], []
        for (lower, upper, vmax, speed_voltage, acceleration_t1, k, t1, limit, zoh), q, qd, u in zip(
            self._step_constants, self._q.tolist(), self._qd.tolist(), voltages.tolist(), strict=True
        ):
            u = clamp(u, -limit, limit) if math.isfinite(u) else 0.0
            # The drive's window (module text): the speed window first, then the acceleration
            # window; should a joint already be too fast (they never meet then), it brakes as
            # hard as allowed.
            windowed = clamp(u, -speed_voltage, speed_voltage)
            windowed = clamp(windowed, (qd - acceleration_t1) / k, (qd + acceleration_t1) / k)
            self.drive_limit_events += windowed != u
            u = clamp(windowed, -limit, limit)
            a00, a01, a11, b0, b1 = zoh  # DiscreteActuator.advance, inline
            q, qd = a00 * q + a01 * qd + b0 * u, a11 * qd + b1 * u
            stopped = q < lower or q > upper  # a hard stop
            q = clamp(q, lower, upper)
            if stopped:
                qd = 0.0
            fast = abs(qd) > vmax
            qd = clamp(qd, -vmax, vmax)
            self.limit_events += stopped or fast
            positions.append(q)
            velocities.append(qd)
            applied.append(u)
            accelerations.append(0.0 if stopped else (k * u - qd) / t1)
        self._q, self._qd = np.array(positions), np.array(velocities)
        self._u, self._qdd = np.array(applied), np.array(accelerations)
        self._reference = reference
        self._k += 1
        self.steps += 1


class _StepConstants(NamedTuple):
    """One joint's limits and the drive windows' constants, as floats for :meth:`ArmPlant._step`."""

    lower: float
    upper: float
    velocity: float
    speed_voltage: float
    """``velocity / k``: the voltage of the steady speed at the velocity limit."""
    acceleration_t1: float
    """``acceleration * T1``: ``q'`` plus or minus this, over ``k``, bounds the voltage."""
    gain: float
    """The joint's motor k [rad/(V s)]."""
    time_constant: float
    """The joint's T1 [s]."""
    voltage_limit: float
    """[V]"""
    zoh: tuple[float, float, float, float, float]
    """The joint's exact discretisation ``(A00, A01, A11, B0, B1)``."""


# ---------------------------------------------------------------------- world-side histories


def _bracket(times: deque[float], time: float, max_extrapolation: float) -> tuple[int, int, float]:
    """Indices (i, j) and fraction f with value(time) = v_i + f (v_j - v_i) (see :class:`PointHistory`)."""
    found = bracket(times, time, max_extrapolation, Policy.CLAMP)
    return found.i, found.j, found.fraction


class PointHistory:
    """The last few samples of a point [m] and its value at any time.

    :meth:`at` interpolates linearly between the two samples that bracket the
    time, extrapolates linearly from the last two beyond the newest (at most
    ``max_extrapolation`` [s]; further out the value at that bound), and holds
    the oldest before the first. Samples must come in increasing time; one at
    the newest time replaces it, an older one (a clock that went back) clears
    the history first.
    """

    def __init__(self, size: int = 8, max_extrapolation: float = 0.1) -> None:
        if size < 2:
            raise ValueError(f"size must be >= 2, got {size}")
        if not (math.isfinite(max_extrapolation) and max_extrapolation >= 0.0):
            raise ValueError(f"max_extrapolation must be finite and >= 0, got {max_extrapolation!r}")
        self.max_extrapolation = float(max_extrapolation)
        self._times: deque[float] = deque(maxlen=size)
        self._values: deque[FloatArray] = deque(maxlen=size)

    def __len__(self) -> int:
        return len(self._times)

    def clear(self) -> None:
        self._times.clear()
        self._values.clear()

    @property
    def latest_time(self) -> float:
        """Time of the newest sample [s] (-inf when empty)."""
        return self._times[-1] if self._times else -math.inf

    @property
    def earliest_time(self) -> float:
        """Time of the oldest sample kept [s] (inf when empty)."""
        return self._times[0] if self._times else math.inf

    def add(self, time: float, value: ArrayLike) -> bool:
        """Add a sample; False (ignored) if not finite."""
        v = np.array(value, dtype=float).reshape(-1)
        t = float(time)
        if not (math.isfinite(t) and np.all(np.isfinite(v))):
            return False
        if self._times and t <= self._times[-1]:
            if t == self._times[-1]:
                self._values[-1] = v
                return True
            self.clear()
        self._times.append(t)
        self._values.append(v)
        return True

    def at(self, time: float) -> FloatArray:
        """The value at ``time``; raises ``LookupError`` when empty."""
        if not self._times:
            raise LookupError("no samples yet")
        i, j, f = _bracket(self._times, float(time), self.max_extrapolation)
        a, b = self._values[i], self._values[j]
        result: FloatArray = a + f * (b - a)
        return result

    def rate(self, time: float) -> FloatArray:
        """Time derivative [unit/s] at ``time``: the slope of the segment :meth:`at` uses there.

        Before the first sample the first segment's, zeros with a single sample.
        """
        if not self._times:
            raise LookupError("no samples yet")
        times, values = self._times, self._values
        if len(times) == 1:
            return np.zeros_like(values[0])
        i, j, _ = _bracket(times, float(time), self.max_extrapolation)
        if i == j:
            i, j = 0, 1
        result: FloatArray = (values[j] - values[i]) / (times[j] - times[i])
        return result


class PoseHistory:
    """Position [m] and orientation (unit quaternion x, y, z, w) at any time, like :class:`PointHistory`.

    Orientation: geodesic interpolation between the bracketing samples (slerp),
    extrapolated beyond the newest at the constant angular velocity of the last
    two, with the same bound. A quaternion far from unit norm is refused.
    """

    def __init__(self, size: int = 8, max_extrapolation: float = 0.1) -> None:
        self._positions = PointHistory(size, max_extrapolation)
        self._quaternions = PointHistory(size, max_extrapolation)

    def __len__(self) -> int:
        return len(self._positions)

    def clear(self) -> None:
        self._positions.clear()
        self._quaternions.clear()

    @property
    def latest_time(self) -> float:
        """Time of the newest sample [s] (-inf when empty)."""
        return self._positions.latest_time

    @property
    def earliest_time(self) -> float:
        """Time of the oldest sample kept [s] (inf when empty)."""
        return self._positions.earliest_time

    @property
    def max_extrapolation(self) -> float:
        """Bound [s] of the extrapolation past the newest sample."""
        return self._positions.max_extrapolation

    @max_extrapolation.setter
    def max_extrapolation(self, seconds: float) -> None:
        value = float(seconds)
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"max_extrapolation must be finite and >= 0, got {seconds!r}")
        self._positions.max_extrapolation = value
        self._quaternions.max_extrapolation = value

    def add(self, time: float, position: ArrayLike, quaternion: ArrayLike) -> bool:
        """Add a sample; False (ignored) if anything is not finite or the quaternion's norm is off."""
        p = np.array(position, dtype=float).reshape(-1)
        q = np.array(quaternion, dtype=float).reshape(-1)
        t = float(time)
        if p.shape != (3,) or q.shape != (4,) or not (math.isfinite(t) and np.all(np.isfinite([*p, *q]))):
            return False
        norm = float(np.linalg.norm(q))
        if not 0.5 < norm < 1.5:
            return False
        q = q / norm
        times = self._quaternions._times
        if times and t > times[-1] and float(np.dot(self._quaternions._values[-1], q)) < 0.0:
            q = -q  # consecutive samples on one hemisphere
        self._positions.add(t, p)
        self._quaternions.add(t, q)
        return True

    def velocity(self, time: float) -> FloatArray:
        """Linear velocity [m/s] at ``time`` (:meth:`PointHistory.rate` of the positions)."""
        return self._positions.rate(time)

    def at(self, time: float) -> tuple[FloatArray, FloatArray]:
        """(position, quaternion) at ``time``; raises ``LookupError`` when empty."""
        position = self._positions.at(time)
        quaternions = self._quaternions
        i, j, f = _bracket(quaternions._times, float(time), quaternions.max_extrapolation)
        a, b = quaternions._values[i], quaternions._values[j]
        if i == j or f == 0.0:
            return position, a.copy()
        return position, slerp(a, b, f)  # f > 1: on along the same great circle
