"""The IPK stage of Fig. 3: body-frame targets P* in, joint commands q* out, ROS-free.

:class:`IkStage` wraps :class:`~uvm_correction.core.arm.closed_form.ArmModel` with the state
a stream of targets needs:

* branch continuity: each target is solved relative to the previous command,
  so the solution stays on the branch (waist facing/flipped, elbow up/down)
  it started on;
* unreachable targets give the reachable configuration nearest the target
  (:meth:`ArmModel.inverse_nearest`) and the miss distance [m], never NaN;
* every command lies within the position limits;
* optional rate limiting, with the time between two commands taken from their
  stamps [s] (no limit without stamps):

  - ``limit_velocity``: no joint moves faster than its URDF velocity limit,
    ``|q_k - q_{k-1}| <= v_max dt_k``;
  - ``max_acceleration`` [rad/s^2] (the URDF has no acceleration limits):
    the command's velocity ``v_k = (q_k - q_{k-1}) / dt_k`` changes by at most
    ``a_max (dt_k + dt_{k-1}) / 2`` (the second difference of irregular
    samples, exact for a quadratic), starting from rest after the first
    command. A joint that has to catch up brakes in time to arrive at the
    moving solution without overshoot (the speed is capped where it could
    still stop relative to the solution's own rate at ``a_max``);
  - ``max_joint_step`` [rad]: at most this per joint from one command to the
    next; this step moves every joint along the straight line towards the
    solution (the direction in joint space is kept).

  Velocity and acceleration are limited per joint, as a drive's limiter does;
  a stream within the limits passes unchanged, bit for bit.
* hold: a gap between two stamps longer than ``hold_timeout`` [s] means the
  stream stopped and the arm came to rest on the last command (the plant holds
  after its own command timeout). The next command then starts from rest, and
  is limited as if it followed the last command by the last regular interval
  (the arm could not use the gap: it did not know where to go), so fresh data
  after a hold never steps the joints faster than the limits allow.
  :meth:`IkStage.hold` declares a hold explicitly (the node saw its input go
  silent), optionally at another rest position (the measured joints): the
  next command then starts from rest there, whatever its stamp gap.

Stamps must increase; :meth:`IkStage.solve` refuses one that does not.

Solvers: ``"closed_form"`` (the paper's PUMA arm; exact, branch aware) and
``"numeric"`` (damped least squares from the previous command; results are
within the position limits, and a failure to converge is reported as a miss).
An arm without a closed form (:class:`~uvm_correction.core.arm.serial_arm.SerialArm`
of any N joints) always uses its own numeric IK, whose limits, damping and use
of spare joints :mod:`uvm_correction.core.arm.serial_arm` describes; in ``pose``
mode :meth:`IkStage.solve` also takes the tool's target rotation in the body
frame, ``R* = R^T R_target``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.arm.closed_form import ArmModel, UnreachableTargetError
from uvm_correction.core.arm.serial_arm import SerialArm, extrapolated_guess

FloatArray = NDArray[np.float64]

SOLVERS = ("closed_form", "numeric")

REACHED_TOLERANCE = 1e-9
"""Miss distance [m] below which the numeric solver's result counts as reaching the target."""


def _zeros() -> FloatArray:
    return np.zeros(3)


@dataclass(frozen=True)
class IkOutcome:
    """One solved target: ``q`` [rad] to command, how far its effector misses the target [m]."""

    q: FloatArray
    miss_distance: float
    """Distance [m] between the target and the effector at the IK solution (before step limiting)."""
    reachable: bool
    step_limited: bool
    """True if ``q`` was moved less than the solution asked (step, velocity or acceleration limit)."""
    solution: FloatArray = field(default_factory=_zeros)
    """The IK solution [rad] before rate limiting (``q`` equals it unless ``step_limited``)."""
    velocity: FloatArray = field(default_factory=_zeros)
    """Rate [rad/s] of the command relative to the previous one (zero without stamps or after a hold)."""
    resumed: bool = False
    """True if this command followed a gap longer than ``hold_timeout`` (it started from rest)."""
    limit_text: str = ""
    """Which joints were limited and how (empty unless ``step_limited``)."""


class IkStage:
    """Stateful IK for a stream of targets (module text)."""

    def __init__(
        self,
        arm: SerialArm,
        *,
        solver: str = "closed_form",
        max_joint_step: float = 0.0,
        limit_velocity: bool = False,
        max_acceleration: ArrayLike | None = None,
        hold_timeout: float | None = None,
        numeric_tolerance: float = 1e-10,
        numeric_iterations: int = 200,
    ) -> None:
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
        if not (math.isfinite(max_joint_step) and max_joint_step >= 0.0):
            raise ValueError(f"max_joint_step must be finite and >= 0 (0 = off), got {max_joint_step!r}")
        self.arm = arm
        self.joints = arm.dof
        self.solver = solver if isinstance(arm, ArmModel) else "numeric"
        self.max_joint_step = float(max_joint_step)
        self.limit_velocity = bool(limit_velocity)
        self.max_acceleration = None if max_acceleration is None else self._acceleration(max_acceleration)
        self.hold_timeout = hold_timeout
        self.numeric_tolerance = float(numeric_tolerance)
        self.numeric_iterations = int(numeric_iterations)
        self._previous: FloatArray | None = None
        self._previous_stamp: float | None = None
        self._previous_solution: FloatArray | None = None
        self._solution_before: FloatArray | None = None
        self._velocity = np.zeros(self.joints)
        self._interval: float | None = None
        self._held = False
        self._hold_interval: float | None = None

    def _acceleration(self, value: ArrayLike) -> FloatArray:
        a = np.asarray(value, dtype=float).reshape(-1)
        n = self.joints
        if a.size not in (1, n) or not np.all(np.isfinite(a)) or np.any(a <= 0.0):
            raise ValueError(f"max_acceleration must be 1 or {n} finite values > 0 [rad/s^2], got {value!r}")
        return np.broadcast_to(a, (n,)).copy()

    @property
    def hold_timeout(self) -> float | None:
        """[s] stamp gap after which the next command starts from rest (None: never)."""
        return self._hold_timeout

    @hold_timeout.setter
    def hold_timeout(self, seconds: float | None) -> None:
        if seconds is not None and not (math.isfinite(seconds) and seconds > 0.0):
            raise ValueError(f"hold_timeout must be > 0 s or None, got {seconds!r}")
        self._hold_timeout = None if seconds is None else float(seconds)

    @property
    def previous(self) -> FloatArray | None:
        """The last command [rad] (None before the first)."""
        return None if self._previous is None else self._previous.copy()

    @property
    def previous_stamp(self) -> float | None:
        """Stamp [s] of the last command (None before the first stamped one)."""
        return self._previous_stamp

    def reset(self, q: ArrayLike | None = None) -> None:
        """Forget the history, or restart it from the configuration ``q`` (at rest)."""
        start = None if q is None else np.asarray(q, dtype=float).reshape(self.joints)
        self._previous = None if start is None else self.arm.limits.clip(start)
        self._previous_solution = None if self._previous is None else self._previous.copy()
        self._solution_before = None
        self._previous_stamp = None
        self._velocity = np.zeros(self.joints)
        self._interval = None
        self._held = False
        self._hold_interval = None

    def hold(self, q: ArrayLike | None = None, interval: float | None = None) -> FloatArray | None:
        """The arm rests at ``q`` [rad] (default: the last command); the next command starts from rest there.

        That command is limited as a start from rest at ``q`` over the last regular interval
        between commands, or over ``interval`` [s] when there is none yet (the first command
        after :meth:`reset` or start-up; without either, it is not rate limited, as a first
        command is not). The next solve is seeded at ``q`` (branch, numeric guess). Returns
        the rest position (None with no ``q`` and no command yet).
        """
        if interval is not None and not (math.isfinite(interval) and interval > 0.0):
            raise ValueError(f"interval must be > 0 s or None, got {interval!r}")
        if q is not None:
            rest = self.arm.limits.clip(np.asarray(q, dtype=float).reshape(self.joints))
            if self._previous is None or not np.array_equal(rest, self._previous):
                self._previous = rest
                self._previous_solution = rest.copy()
                self._solution_before = None
        if self._previous is None:
            return None
        self._velocity = np.zeros(self.joints)
        self._held = True
        self._hold_interval = None if interval is None else float(interval)
        return self._previous.copy()

    def solve(
        self, target_body: ArrayLike, stamp: float | None = None, rotation_body: ArrayLike | None = None
    ) -> IkOutcome:
        """The command for ``target_body`` [m, body frame, origin C] at time ``stamp`` [s].

        ``rotation_body``: in pose mode, the tool's target rotation in the body frame.
        Raises ``ValueError`` for a target that is not three finite numbers, or
        a stamp that is not finite or not later than the previous one.
        """
        p = np.asarray(target_body, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"target must be three finite numbers, got {target_body!r}")
        if stamp is not None:
            if not math.isfinite(stamp):
                raise ValueError(f"stamp must be finite, got {stamp!r}")
            if self._previous_stamp is not None and stamp <= self._previous_stamp:
                raise ValueError(
                    f"stamp {stamp!r} s is not later than the previous command's {self._previous_stamp!r} s"
                )
        if self.solver == "closed_form":
            solution, miss = self._closed_form(p)
        elif isinstance(self.arm, ArmModel):
            solution, miss = self._numeric(p)
        else:
            solution, miss = self._serial(p, rotation_body)
        q, velocity, interval, resumed, text = self._limit(solution, stamp)
        if not np.all(np.isfinite(q)):  # defensive: never hand on NaN
            home = self.arm.limits.clip(np.zeros(self.joints))
            q = self._previous.copy() if self._previous is not None else home
            velocity, text = np.zeros(self.joints), "non-finite command replaced by the previous one"
            miss = float(np.linalg.norm(self.arm.forward(q) - p))
        limited = not np.array_equal(q, solution)
        self._previous = q
        self._solution_before = self._previous_solution
        self._previous_solution = solution
        self._velocity = velocity
        if stamp is not None:
            self._previous_stamp = float(stamp)
            self._interval = interval
        self._held = False
        return IkOutcome(
            q=q.copy(),
            miss_distance=miss,
            reachable=miss == 0.0,
            step_limited=limited,
            solution=solution.copy(),
            velocity=velocity.copy(),
            resumed=resumed,
            limit_text=text if limited else "",
        )

    def _serial(self, p: FloatArray, rotation: ArrayLike | None) -> tuple[FloatArray, float]:
        guess = extrapolated_guess(self._previous_solution, self._solution_before)
        result = self.arm.solve(p, self._previous, rotation, guess=guess)
        return result.q, 0.0 if result.reached else result.miss_distance

    def _closed_form(self, p: FloatArray) -> tuple[FloatArray, float]:
        try:
            return self.arm.inverse(p, self._previous), 0.0
        except UnreachableTargetError:
            q, miss = self.arm.inverse_nearest(p, self._previous)
            return self.arm.limits.clip(q), float(miss)

    def _numeric(self, p: FloatArray) -> tuple[FloatArray, float]:
        assert isinstance(self.arm, ArmModel)
        seed = self._previous if self._previous is not None else self.arm.limits.clip(np.zeros(3))
        result = self.arm.inverse_numeric(
            p, seed, tolerance=self.numeric_tolerance, max_iterations=self.numeric_iterations
        )
        q = self.arm.limits.clip(result.q)
        miss = float(np.linalg.norm(self.arm.forward(q) - p))
        if result.success and miss < max(REACHED_TOLERANCE, self.numeric_tolerance):
            miss = 0.0
        return q, miss

    def _timing(self, stamp: float | None) -> tuple[float | None, bool]:
        """The interval [s] the limits use for this command, and whether it follows a hold."""
        if stamp is None:
            return None, False
        if self._previous_stamp is None:
            held = self._held and self._hold_interval is not None
            return (self._hold_interval, True) if held else (None, False)
        dt = float(stamp) - self._previous_stamp
        hold = self._hold_timeout
        if not self._held and (hold is None or dt <= hold):
            return dt, False
        fallback = (
            self._hold_interval if self._hold_interval is not None else hold if hold is not None else dt
        )
        return (self._interval if self._interval is not None else fallback), True

    def _limit(
        self, solution: FloatArray, stamp: float | None
    ) -> tuple[FloatArray, FloatArray, float | None, bool, str]:
        """(command, its velocity, the interval used, resumed after a hold, what was limited)."""
        prev = self._previous
        h, resumed = self._timing(stamp)
        n = self.joints
        if prev is None:
            return solution.copy(), np.zeros(n), h, False, ""
        if h is None:
            q, text = self._limit_step(prev, solution)
            return q, np.zeros(n), None, False, text
        # The solution's own rate and the lag behind it (the gap left if the command moved
        # at that rate); a fresh start (first interval, or after a hold) knows no rate.
        # Per joint on plain floats: a handful of joints, where numpy's per-call cost would dominate.
        sol, before = solution.tolist(), prev.tolist()
        direct_list = [(s - p) / h for s, p in zip(sol, before, strict=True)]
        v_prev, h_prev = [0.0] * n, h
        v_solution, gap = [0.0] * n, [s - p for s, p in zip(sol, before, strict=True)]
        if not resumed and self._interval is not None:
            v_prev, h_prev = self._velocity.tolist(), self._interval
            if self._previous_solution is not None:
                earlier = self._previous_solution.tolist()
                v_solution = [(s - e) / h for s, e in zip(sol, earlier, strict=True)]
                gap = [e - p for e, p in zip(earlier, before, strict=True)]
        vmax = self.arm.limits.velocity.tolist() if self.limit_velocity else [math.inf] * n
        accelerations = None if self.max_acceleration is None else self.max_acceleration.tolist()
        lo_list, hi_list, ok_list, wanted_list = [], [], [], []
        for j in range(n):
            lo, hi, d = -vmax[j], vmax[j], direct_list[j]
            a = None if accelerations is None else accelerations[j]
            if a is not None:
                window = a * 0.5 * (h + h_prev)
                lo_a, hi_a = v_prev[j] - window, v_prev[j] + window
                # Where the two windows do not overlap, the velocity limit wins.
                lo, hi = (hi, hi) if lo_a > hi else (lo, lo) if hi_a < lo else (max(lo, lo_a), min(hi, hi_a))
            # A joint takes its solution when that is within the window and, with an acceleration
            # limit, when the next command can match the solution's rate again (|gap| <= a h^2).
            ok = lo <= d <= hi
            wanted = d
            if a is not None:
                g = gap[j]
                ok = ok and abs(g) <= a * h * h
                # Catching up, the relative speed u is one that can still stop within the gap
                # left after this step at a_max: u h + u^2 / (2 a) <= |gap|, so no overshoot.
                u = (math.sqrt((a * h) ** 2 + 2.0 * a * abs(g)) - a * h) if g != 0.0 else 0.0
                wanted = v_solution[j] + math.copysign(u, g)
            lo_list.append(lo)
            hi_list.append(hi)
            ok_list.append(ok)
            wanted_list.append(wanted)
        direct = np.array(direct_list)
        if all(ok_list) and self.max_joint_step == 0.0:
            return solution.copy(), direct, h, resumed, ""
        ok_mask = np.array(ok_list)
        velocity = np.where(ok_mask, direct, np.clip(np.array(wanted_list), lo_list, hi_list))
        q = np.where(ok_mask, solution, prev + velocity * h)
        q, step_text = self._limit_step(prev, q)
        q = self.arm.limits.clip(q)
        velocity = (q - prev) / h
        texts = [
            f"{name}: {asked:.4g} rad/s asked, {got:.4g} rad/s commanded"
            for name, asked, got, kept in zip(
                self.arm.joint_names, direct, velocity, q == solution, strict=True
            )
            if not kept
        ]
        if step_text:
            texts.append(step_text)
        return q, velocity, h, resumed, "; ".join(texts)

    def _limit_step(self, prev: FloatArray, q: FloatArray) -> tuple[FloatArray, str]:
        if self.max_joint_step <= 0.0:
            return q, ""
        step = q - prev
        largest = float(np.max(np.abs(step)))
        if largest <= self.max_joint_step:
            return q, ""
        scale = self.max_joint_step / largest
        return (
            self.arm.limits.clip(prev + scale * step),
            f"step {largest:.4g} rad scaled to max_joint_step {self.max_joint_step:g} rad",
        )
