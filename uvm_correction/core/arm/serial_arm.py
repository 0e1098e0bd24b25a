"""Any serial arm of N joints from its URDF: forward kinematics and a limited, damped numeric IK.

Frames
    ``body``: the vehicle's body frame ``X*Y*Z*`` (origin C, see
    :mod:`uvm_correction.core.rotation`). ``root``: the Pinocchio model's world
    frame, the URDF's root link; its pose in the body frame is ``root_in_body``
    (the mount pose of ``base_link`` times the fixed transform from the root to
    ``base_link``, see :mod:`uvm_correction.core.arm.description`). Every
    position and rotation this module takes or returns is in the body frame:
    ``p_body = root_in_body * p_root(q)``; the tool's rotation ``R_tool`` maps
    the ``tip_link`` frame's axes to the body frame's.

Joint vector
    ``q`` [rad] has one angle per controlled joint, in the order of
    ``joint_names`` (base to tip); continuous joints are angles too, unbounded.

IK (:meth:`SerialArm.solve`), warm-started from the previous solution
    Gauss-Newton steps ``dq = J^T (J J^T + lambda^2 I)^-1 e`` on Pinocchio's
    frame Jacobian (``LOCAL_WORLD_ALIGNED``, root axes), ``e`` the position
    error [m] (``position`` mode) stacked with the rotation error
    ``log3(R_target R^T)`` [rad, root axes] (``pose`` mode). Damping:
    ``lambda^2 = |e|^2 + lambda_s^2``; the ``|e|^2`` part (Levenberg-Marquardt
    after Sugihara) makes an unreachable target converge to the nearest
    reachable configuration instead of oscillating; ``lambda_s^2`` grows from 0
    to ``SINGULAR_DAMPING^2`` as the smallest Cholesky pivot of ``J J^T`` (an
    upper bound of its smallest singular value) falls below
    ``SINGULAR_THRESHOLD``. Limits: a step that would take joints past a
    limit puts them on it and solves again for the others (clamping loop), so
    every iterate lies within the limits. Spare freedom (more joints than task
    rows): the minimum-norm step stays nearest the previous solution; joints
    within ``LIMIT_MARGIN`` of the range's ends are pushed back in the null
    space by ``limit_gain`` per solve. Without a previous solution a few fixed
    seeds are tried (zero clipped to the limits, mid-range, then fixed random
    ones); of those that reach the target, the one farthest from the limits
    (:meth:`SerialArm.clearance`) is kept, else the one that misses least.
    The miss distance is the position error left. A stream of targets starts
    each solve from the previous two solutions extrapolated
    (:func:`extrapolated_guess`): at 1 kHz that is within ~1e-7 m of the
    answer, and one step reaches it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import eigenpy
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.arm.description import DEFAULT_ACCELERATION_LIMIT, ArmDescription, load_chain

FloatArray = NDArray[np.float64]

POSITION_TOLERANCE = 1e-8
"""[m] position error below which the IK has converged (and the target counts as reached)."""
ROTATION_TOLERANCE = 1e-8
"""[rad] rotation error below which the IK has converged (pose mode)."""
REACHED_TOLERANCE = 1e-6
"""[m] / [rad] error left below which a target counts as reached though not converged."""
WARM_ITERATIONS = 30
COLD_ITERATIONS = 200
COLD_SEEDS = 24
"""Random seeds tried (after zero and mid-range) when there is no previous solution."""
BIAS_DAMPING = 1e-9
"""Constant part of lambda^2 [m^2]: keeps J J^T positive definite."""
SINGULAR_THRESHOLD = 0.005
"""Smallest Cholesky pivot of J J^T [m] below which the singularity damping starts."""
SINGULAR_DAMPING = 0.005
"""lambda_s [m] at an exact singularity."""
LIMIT_MARGIN = 0.1
"""Fraction of a joint's range at each end within which the null space pushes it back."""
DEFAULT_LIMIT_GAIN = 1e-3
"""Fraction of the intrusion into the margin undone per solve (1/s at 1 kHz)."""


class UnreachableTargetError(ValueError):
    """The target is outside the reachable set, outside the joint limits or on a singular axis."""

    def __init__(
        self, target: ArrayLike, miss_distance: float, nearest_q: ArrayLike, reason: str = ""
    ) -> None:
        self.target = np.array(target, dtype=float)
        self.miss_distance = float(miss_distance)
        self.nearest_q = np.array(nearest_q, dtype=float)
        detail = f" ({reason})" if reason else ""
        super().__init__(
            f"target {np.array2string(self.target, precision=6)} m (body frame) is unreachable{detail}: "
            f"miss distance {self.miss_distance:.6g} m"
        )


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits: position [rad], velocity [rad/s], effort [N m], acceleration [rad/s^2]."""

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    effort: FloatArray
    acceleration: FloatArray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        if np.size(self.acceleration) == 0:
            object.__setattr__(self, "acceleration", np.full(np.size(self.lower), DEFAULT_ACCELERATION_LIMIT))
        for name in ("lower", "upper", "velocity", "effort", "acceleration"):
            value = np.array(getattr(self, name), dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        if np.any(self.lower > self.upper):
            raise ValueError("lower position limit above upper")

    def clip(self, q: ArrayLike) -> FloatArray:
        """``q`` clipped to the position limits (a new array)."""
        # np.minimum/np.maximum: a third of np.clip's call overhead on a few joints.
        return np.minimum(np.maximum(np.asarray(q, dtype=float), self.lower), self.upper)


@dataclass(frozen=True)
class IkSolution:
    """One IK solve: ``q`` within the limits, the errors left, how many Jacobians it took."""

    q: FloatArray
    miss_distance: float
    """[m] position error left."""
    rotation_miss: float
    """[rad] rotation error left (0 in position mode)."""
    iterations: int

    @property
    def reached(self) -> bool:
        return self.miss_distance <= REACHED_TOLERANCE and self.rotation_miss <= REACHED_TOLERANCE


def extrapolated_guess(previous: FloatArray | None, before: FloatArray | None) -> FloatArray | None:
    """``2 q_k-1 - q_k-2``: a regular stream's next solution to first order (None without two)."""
    if previous is None or before is None:
        return None
    return np.asarray(2.0 * previous - before)


class SerialArm:
    """A serial arm: the reduced Pinocchio model of its controlled joints placed on the vehicle.

    ``model``/``data``: Pinocchio's Model and its Data (scratch space: not thread-safe).
    """

    def __init__(
        self,
        model: pin.Model,
        tip_frame: str,
        limits: JointLimits,
        root_in_body: pin.SE3,
        *,
        target_mode: str = "position",
        urdf_path: str | Path | None = None,
        has_inertials: bool = True,
        warnings: tuple[str, ...] = (),
        limit_gain: float = DEFAULT_LIMIT_GAIN,
        urdf_velocity_limits: ArrayLike | None = None,
    ) -> None:
        if model.nq != model.nv:
            raise ValueError(f"expected one coordinate per joint, got nq={model.nq}, nv={model.nv}")
        if not model.existFrame(tip_frame):
            raise ValueError(f"no frame named {tip_frame!r} in the model")
        self.model = model
        self.data = model.createData()
        self.dof = int(model.nv)
        self.urdf_path = None if urdf_path is None else Path(urdf_path)
        self.effector_frame = tip_frame
        self.effector_frame_id = model.getFrameId(tip_frame)
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        self.limits = limits
        self.root_in_body = root_in_body
        self.target_mode = target_mode
        self.has_inertials = has_inertials
        self.warnings = warnings
        self.limit_gain = float(limit_gain)
        self.urdf_velocity_limits: FloatArray = np.array(
            limits.velocity if urdf_velocity_limits is None else urdf_velocity_limits, dtype=float
        )
        """[rad/s] the URDF's own velocity limits (``limits.velocity`` may hold overrides)."""
        self._rows = 6 if target_mode == "pose" else 3
        self._rotation = np.array(root_in_body.rotation)
        self._translation = np.array(root_in_body.translation)
        self._rotation.setflags(write=False)
        self.mount_position: FloatArray = self._translation.copy()
        """[m] origin of the model's root frame in the body frame."""
        finite = np.isfinite(limits.lower) & np.isfinite(limits.upper)
        self._finite = finite
        self._margin = np.where(finite, LIMIT_MARGIN * (limits.upper - limits.lower), 0.0)
        self._home = limits.clip(np.zeros(self.dof))
        self._lower = limits.lower.tolist()
        self._upper = limits.upper.tolist()

    @classmethod
    def from_description(cls, description: ArmDescription) -> SerialArm:
        """The arm of an :class:`ArmDescription` (ArmDescriptionError when the file does not fit)."""
        chain = load_chain(description)
        limits = JointLimits(chain.lower, chain.upper, chain.velocity, chain.effort, chain.acceleration)
        return cls(
            chain.model,
            chain.tip_link,
            limits,
            chain.root_in_body,
            target_mode=description.target_mode,
            urdf_path=description.urdf,
            has_inertials=chain.has_inertials,
            warnings=chain.warnings,
            urdf_velocity_limits=chain.urdf_velocity,
        )

    # ------------------------------------------------------------------ forward kinematics

    def _check_q(self, q: ArrayLike) -> FloatArray:
        if type(q) is np.ndarray and q.shape == (self.dof,) and q.dtype == np.float64:
            return q  # the stream's own arrays: no copy
        qv = np.asarray(q, dtype=float).reshape(-1)
        if qv.shape != (self.dof,):
            raise ValueError(f"expected {self.dof} joint angles, got {qv.shape[0]}")
        return qv

    def forward_pose(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(tool position [m], tool rotation (3, 3)) in the body frame."""
        qv = self._check_q(q)
        pin.framesForwardKinematics(self.model, self.data, qv)
        placement = self.data.oMf[self.effector_frame_id]
        return (
            self._rotation @ placement.translation + self._translation,
            self._rotation @ placement.rotation,
        )

    def forward(self, q: ArrayLike) -> FloatArray:
        """Tool position [m] in the body frame."""
        return self.forward_pose(q)[0]

    def forward_many(self, Q: ArrayLike) -> FloatArray:
        """:meth:`forward` for a batch ``(M, N) -> (M, 3)``."""
        return self.forward_pose_many(Q)[0]

    def forward_pose_many(self, Q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """:meth:`forward_pose` for a batch: ``(M, N) -> ((M, 3), (M, 3, 3))``."""
        Qa = np.asarray(Q, dtype=float).reshape(-1, self.dof)
        positions, rotations = np.empty((len(Qa), 3)), np.empty((len(Qa), 3, 3))
        model, data, fid = self.model, self.data, self.effector_frame_id
        for i, q in enumerate(Qa):
            pin.framesForwardKinematics(model, data, q)
            positions[i], rotations[i] = data.oMf[fid].translation, data.oMf[fid].rotation
        return (
            positions @ self._rotation.T + self._translation,
            np.einsum("ij,njk->nik", self._rotation, rotations),
        )

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """``d p_body / d q`` (3, N)."""
        J = pin.computeFrameJacobian(
            self.model,
            self.data,
            self._check_q(q),
            self.effector_frame_id,
            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        )
        return np.asarray(self._rotation @ J[:3, :])

    # ------------------------------------------------------------------ inverse kinematics

    def solve(
        self,
        p_body: ArrayLike,
        q_previous: ArrayLike | None = None,
        rotation_body: ArrayLike | None = None,
        *,
        max_iterations: int | None = None,
        guess: ArrayLike | None = None,
    ) -> IkSolution:
        """IK of the tool point ``p_body`` [m] (and, in pose mode, ``rotation_body``), module text.

        ``guess``: where to start instead of ``q_previous`` (a stream's extrapolated
        solution, :func:`extrapolated_guess`); the spare freedom still stays near
        ``q_previous``. Never raises for finite inputs; the result lies within the
        position limits.
        """
        target = self._rotation.T @ (np.asarray(p_body, dtype=float).reshape(3) - self._translation)
        rotation = None
        if self._rows == 6:
            if rotation_body is None:
                raise ValueError("pose mode needs the tool's target rotation")
            rotation = self._rotation.T @ np.asarray(rotation_body, dtype=float).reshape(3, 3)
        if q_previous is not None:
            # q_previous only starts the solve (no guess) and says "a stream": the spare freedom's
            # minimum-norm steps stay near where they start.
            seed = self.limits.clip(self._check_q(q_previous if guess is None else guess))
            return self._iterate(target, rotation, seed, max_iterations or WARM_ITERATIONS, True)
        results = [
            self._iterate(target, rotation, seed, max_iterations or COLD_ITERATIONS, False)
            for seed in self._cold_seeds()
        ]
        reached = [r for r in results if r.reached]
        if reached:
            return max(reached, key=lambda r: self.clearance(r.q))
        return min(results, key=lambda r: r.miss_distance + r.rotation_miss)

    def clearance(self, q: FloatArray) -> float:
        """The smallest distance from a position limit as a fraction of the joint's range (1 if unbounded)."""
        lower, upper = self.limits.lower, self.limits.upper
        span = np.where(self._finite, upper - lower, 1.0)
        room = np.where(self._finite, np.minimum(q - lower, upper - q), span) / np.maximum(span, 1e-12)
        return float(np.min(room))

    def _cold_seeds(self) -> list[FloatArray]:
        lower, upper = self.limits.lower, self.limits.upper
        low = np.where(self._finite, lower, -math.pi)
        high = np.where(self._finite, upper, math.pi)
        rng = np.random.default_rng(0)
        return [self._home, 0.5 * (low + high), *rng.uniform(low, high, size=(COLD_SEEDS, self.dof))]

    def _iterate(
        self,
        target: FloatArray,
        rotation: FloatArray | None,
        q: FloatArray,
        max_iterations: int,
        stream: bool,
    ) -> IkSolution:
        model, data, fid = self.model, self.data, self.effector_frame_id
        frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        miss = rotation_miss = math.inf
        iteration = 0
        e = np.empty(self._rows)
        for iteration in range(1, max_iterations + 1):
            J = pin.computeFrameJacobian(model, data, q, fid, frame)
            placement = data.oMf[fid].homogeneous
            e[:3] = target - placement[:3, 3]
            miss = math.hypot(*e[:3].tolist())
            if rotation is None:
                J = J[:3, :]
                rotation_miss = 0.0
            else:
                # R_target R^T = exp([w]) with w in root axes, the rows of J's angular part.
                e[3:] = pin.log3(rotation @ placement[:3, :3].T)
                rotation_miss = math.hypot(*e[3:].tolist())
            if miss < POSITION_TOLERANCE and rotation_miss < ROTATION_TOLERANCE:
                break
            if iteration == max_iterations:
                break
            q = self._step(q, J, e, miss * miss + rotation_miss * rotation_miss, iteration == 1 and stream)
        return IkSolution(q=q, miss_distance=miss, rotation_miss=rotation_miss, iterations=iteration)

    def _damped_solver(self, Jf: FloatArray, error2: float) -> eigenpy.LLT:
        """Cholesky of ``Jf Jf^T + lambda^2 I`` with the damping of the module text."""
        A = Jf @ Jf.T
        rows = A.shape[0]
        diagonal = A.reshape(-1)[:: rows + 1]  # a writable view (A is C-contiguous)
        diagonal += error2 + BIAS_DAMPING
        llt = eigenpy.LLT(A)
        pivot = min(llt.matrixL().diagonal().tolist())  # positive: A is positive definite
        if pivot < SINGULAR_THRESHOLD:
            diagonal += SINGULAR_DAMPING**2 * (1.0 - (pivot / SINGULAR_THRESHOLD) ** 2)
            llt = eigenpy.LLT(A)
        return llt

    def _step(
        self, q: FloatArray, J: FloatArray, e: FloatArray, error2: float, null_space: bool
    ) -> FloatArray:
        """One clamped, damped Gauss-Newton step from ``q`` (module text)."""
        secondary = self._limit_push(q) if null_space and self.dof > self._rows else None
        llt = self._damped_solver(J, error2)
        dq = J.T @ llt.solve(e)
        if secondary is not None:
            dq += secondary - J.T @ llt.solve(J @ secondary)
        proposed = q + dq
        if all(lo <= v <= hi for v, lo, hi in zip(proposed.tolist(), self._lower, self._upper, strict=True)):
            return proposed
        return self._clamped_step(q, J, e, error2, dq, secondary)

    def _clamped_step(
        self,
        q: FloatArray,
        J: FloatArray,
        e: FloatArray,
        error2: float,
        dq: FloatArray,
        secondary: FloatArray | None,
    ) -> FloatArray:
        """The clamping loop: joints that would pass a limit stop on it, the others solve again."""
        lower, upper = self.limits.lower, self.limits.upper
        free = np.ones(self.dof, dtype=bool)
        for _ in range(self.dof):
            proposed = q + dq
            out = free & ((proposed > upper) | (proposed < lower))
            if not out.any():
                return proposed
            dq[out] = np.clip(proposed[out], lower[out], upper[out]) - q[out]
            free &= ~out
            if not free.any():
                break
            Jf = J[:, free]
            llt = self._damped_solver(Jf, error2)
            residual = e - J[:, ~free] @ dq[~free]
            step = Jf.T @ llt.solve(residual)
            if secondary is not None:
                z = secondary[free]
                step += z - Jf.T @ llt.solve(Jf @ z)
            dq[free] = step
        return np.clip(q + dq, lower, upper)

    def _limit_push(self, q: FloatArray) -> FloatArray | None:
        """Null-space motion [rad] back out of the margins at the ends of the ranges, or None."""
        lower, upper, margin = self.limits.lower, self.limits.upper, self._margin
        into_low = np.where(self._finite, lower + margin - q, 0.0)
        into_high = np.where(self._finite, q - (upper - margin), 0.0)
        push = np.maximum(into_low, 0.0) - np.maximum(into_high, 0.0)
        if not push.any():
            return None
        return np.asarray(self.limit_gain * push)

    # ------------------------------------------------------------------ the ArmModel interface

    def inverse_nearest(
        self, p_body: ArrayLike, q_previous: ArrayLike | None = None, rotation_body: ArrayLike | None = None
    ) -> tuple[FloatArray, float]:
        """(IK of the reachable configuration nearest the target, miss distance [m]; 0.0 if reached)."""
        result = self.solve(p_body, q_previous, rotation_body)
        return result.q, 0.0 if result.reached else result.miss_distance

    def inverse(
        self,
        p_body: ArrayLike,
        q_previous: ArrayLike | None = None,
        rotation_body: ArrayLike | None = None,
        *,
        guess: ArrayLike | None = None,
    ) -> FloatArray:
        """IK of the target; :class:`UnreachableTargetError` when it is not reached within the limits."""
        result = self.solve(p_body, q_previous, rotation_body, guess=guess)
        if not result.reached:
            reason = "not reached within the joint limits"
            if result.miss_distance <= REACHED_TOLERANCE:
                reason = f"orientation missed by {result.rotation_miss:.3g} rad"
            raise UnreachableTargetError(p_body, result.miss_distance, result.q, reason)
        return result.q

    def inverse_many(
        self, P: ArrayLike, q_initial: ArrayLike | None = None, rotations: ArrayLike | None = None
    ) -> FloatArray:
        """IK of a time series ``(M, 3) -> (M, N)``, each sample warm-started from the one before."""
        Pa = np.asarray(P, dtype=float).reshape(-1, 3)
        Ra = None if rotations is None else np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
        out = np.empty((len(Pa), self.dof))
        previous: FloatArray | None = None if q_initial is None else np.asarray(q_initial, dtype=float)
        before: FloatArray | None = None
        for i, p in enumerate(Pa):
            q = self.inverse(
                p, previous, None if Ra is None else Ra[i], guess=extrapolated_guess(previous, before)
            )
            out[i] = q
            previous, before = q, previous
        return out

    def inverse_many_vectorised(
        self, P: ArrayLike, q_initial: ArrayLike | None = None, rotations: ArrayLike | None = None
    ) -> FloatArray:
        """:meth:`inverse_many` (a numeric IK has no whole-array shortcut)."""
        return self.inverse_many(P, q_initial, rotations)
