"""The IPK stage of Fig. 3: body-frame targets P* in, joint commands q* out, ROS-free.

:class:`IkStage` wraps :class:`~uvm_correction.core.arm.ArmModel` with the state
a stream of targets needs:

* branch continuity: each target is solved relative to the previous command,
  so the solution stays on the branch (waist facing/flipped, elbow up/down)
  it started on;
* unreachable targets give the reachable configuration nearest the target
  (:meth:`ArmModel.inverse_nearest`) and the miss distance [m], never NaN;
* every command lies within the position limits;
* optional step limiting: at most ``max_joint_step`` [rad] per joint from one
  command to the next, and, with ``limit_velocity``, at most the joint's
  velocity limit times the time between the two targets' stamps. A limited
  step moves every joint along the straight line towards the solution (the
  direction in joint space is kept), so the arm keeps converging.

Solvers: ``"closed_form"`` (the paper's PUMA arm; exact, branch aware) and
``"numeric"`` (damped least squares from the previous command; for any 3-DOF
position target; results are clipped to the position limits, and a failure to
converge is reported as a miss).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.arm import ArmModel, UnreachableTargetError

FloatArray = NDArray[np.float64]

SOLVERS = ("closed_form", "numeric")

REACHED_TOLERANCE = 1e-9
"""Miss distance [m] below which the numeric solver's result counts as reaching the target."""


@dataclass(frozen=True)
class IkOutcome:
    """One solved target: ``q`` [rad] to command, how far its effector misses the target [m]."""

    q: FloatArray
    miss_distance: float
    """Distance [m] between the target and the effector at the IK solution (before step limiting)."""
    reachable: bool
    step_limited: bool
    """True if ``q`` was moved less than the solution asked (step or velocity limit)."""


class IkStage:
    """Stateful IK for a stream of targets (module text)."""

    def __init__(
        self,
        arm: ArmModel,
        *,
        solver: str = "closed_form",
        max_joint_step: float = 0.0,
        limit_velocity: bool = False,
        numeric_tolerance: float = 1e-10,
        numeric_iterations: int = 200,
    ) -> None:
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
        if not (math.isfinite(max_joint_step) and max_joint_step >= 0.0):
            raise ValueError(f"max_joint_step must be finite and >= 0 (0 = off), got {max_joint_step!r}")
        self.arm = arm
        self.solver = solver
        self.max_joint_step = float(max_joint_step)
        self.limit_velocity = bool(limit_velocity)
        self.numeric_tolerance = float(numeric_tolerance)
        self.numeric_iterations = int(numeric_iterations)
        self._previous: FloatArray | None = None
        self._previous_stamp: float | None = None

    @property
    def previous(self) -> FloatArray | None:
        """The last command [rad] (None before the first)."""
        return None if self._previous is None else self._previous.copy()

    def reset(self, q: ArrayLike | None = None) -> None:
        """Forget the history, or restart it from the configuration ``q``."""
        self._previous = None if q is None else self.arm.limits.clip(np.asarray(q, dtype=float).reshape(3))
        self._previous_stamp = None

    def solve(self, target_body: ArrayLike, stamp: float | None = None) -> IkOutcome:
        """The command for ``target_body`` [m, body frame, origin C] at time ``stamp`` [s].

        Raises ``ValueError`` for a target that is not three finite numbers.
        """
        p = np.asarray(target_body, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"target must be three finite numbers, got {target_body!r}")
        if self.solver == "closed_form":
            q, miss = self._closed_form(p)
        else:
            q, miss = self._numeric(p)
        q, limited = self._limit_step(q, stamp)
        if not np.all(np.isfinite(q)):  # defensive: never hand on NaN
            q = self._previous.copy() if self._previous is not None else self.arm.limits.clip(np.zeros(3))
            miss = float(np.linalg.norm(self.arm.forward(q) - p))
        self._previous = q
        if stamp is not None and math.isfinite(stamp):
            self._previous_stamp = float(stamp)
        return IkOutcome(q=q.copy(), miss_distance=miss, reachable=miss == 0.0, step_limited=limited)

    def _closed_form(self, p: FloatArray) -> tuple[FloatArray, float]:
        try:
            return self.arm.inverse(p, self._previous), 0.0
        except UnreachableTargetError:
            q, miss = self.arm.inverse_nearest(p, self._previous)
            return self.arm.limits.clip(q), float(miss)

    def _numeric(self, p: FloatArray) -> tuple[FloatArray, float]:
        seed = self._previous if self._previous is not None else self.arm.limits.clip(np.zeros(3))
        result = self.arm.inverse_numeric(
            p, seed, tolerance=self.numeric_tolerance, max_iterations=self.numeric_iterations
        )
        q = self.arm.limits.clip(result.q)
        miss = float(np.linalg.norm(self.arm.forward(q) - p))
        if result.success and miss < max(REACHED_TOLERANCE, self.numeric_tolerance):
            miss = 0.0
        return q, miss

    def _limit_step(self, q: FloatArray, stamp: float | None) -> tuple[FloatArray, bool]:
        prev = self._previous
        if prev is None:
            return q, False
        bound = np.full(3, math.inf)
        if self.max_joint_step > 0.0:
            bound = np.minimum(bound, self.max_joint_step)
        if self.limit_velocity and stamp is not None and self._previous_stamp is not None:
            dt = float(stamp) - self._previous_stamp
            if dt > 0.0:
                bound = np.minimum(bound, self.arm.limits.velocity * dt)
        step = q - prev
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios = np.where(np.abs(step) > bound, bound / np.abs(step), 1.0)
        scale = float(np.min(ratios))
        if scale >= 1.0:
            return q, False
        return self.arm.limits.clip(prev + scale * step), True
