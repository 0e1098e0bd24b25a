"""Kinematics of the 3-DOF PUMA-type arm (paper section 4): URDF model, closed-form and numeric IK.

Frames
    The arm's base frame ``arm_base`` sits at the mount point O with axes
    parallel to the vehicle's body frame ``X*Y*Z*`` (right-forward-up, origin at
    the vehicle centre C; see :mod:`uvm_correction.core.rotation`). The mount
    position ``O`` in the body frame is a parameter (``mount_position``), not
    part of the URDF. Every position this module takes or returns is in the
    body frame with origin C: ``p_body = O + DK(q)``.

Zero pose and signs (``config/puma3.urdf``)
    ``q = 0``: link 1 stands up ``l1`` along +Z from O to the shoulder S; the
    upper arm (``l2``) and forearm (``l3``) are stretched forward along +Y,
    horizontal.

    - ``q1`` (waist, ``joint_1``, axis +Z): positive turns counter-clockwise
      seen from above, so the arm's forward direction is ``(-sin q1, cos q1, 0)``.
    - ``q2`` (shoulder, ``joint_2``, axis +X at ``q1 = 0``): elevation of the
      upper arm above the horizontal, positive up.
    - ``q3`` (elbow, ``joint_3``, parallel to joint 2): the forearm's angle
      relative to the upper arm, positive up (``q2 + q3`` is the forearm's
      elevation).

    Closed form, with ``r = l2 cos q2 + l3 cos(q2 + q3)``::

        DK(q) = (-r sin q1,  r cos q1,  l1 + l2 sin q2 + l3 sin(q2 + q3))

Inverse kinematics branches
    A reachable point has up to four solutions: the waist *facing* the target
    (``q1 = atan2(-x, y)``) or *flipped* by pi (the arm reaches over the top),
    times elbow *up* or *down*. Elbow up means the elbow lies above the line
    from the shoulder to the target: ``q3 <= 0`` when facing, ``q3 >= 0`` when
    flipped. Without a previous configuration the preference order is facing
    elbow-up, facing elbow-down, flipped elbow-up, flipped elbow-down; with one,
    the solution within the position limits nearest to it wins, every angle
    being taken as the representative (mod 2 pi) nearest the previous value that
    lies within its limits.

Reachable shell
    Centred on the shoulder S = O + (0, 0, l1): the distance D from S must lie
    in ``[D_min, D_max]`` with ``D(q3) = sqrt(l2^2 + l3^2 + 2 l2 l3 cos q3)``,
    ``D_max = l2 + l3`` (q3 = 0 allowed) and ``D_min = D(2.9) ~ 0.12 m`` set by
    the elbow's limit. The waist axis (horizontal distance from it below
    ``WAIST_AXIS_TOLERANCE``) is a singularity: every q1 reaches the point.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.arm.description import DEFAULT_ACCELERATION_LIMIT, ArmDescription, load_chain
from uvm_correction.core.arm.serial_arm import JointLimits, SerialArm, UnreachableTargetError
from uvm_correction.paths import config_dir

FloatArray = NDArray[np.float64]

URDF_NAME = "puma3.urdf"

__all__ = [
    "DEFAULT_ACCELERATION_LIMIT",
    "ArmModel",
    "JointLimits",
    "NumericIkResult",
    "UnreachableTargetError",
    "arm_from_description",
]

WAIST_AXIS_TOLERANCE = 1e-9
"""Below this horizontal distance from the waist axis [m] q1 is undefined."""

_LIMIT_SLACK = 1e-12
_TWO_PI = 2.0 * math.pi


def default_urdf_path() -> Path:
    """``config/puma3.urdf``: from the source tree if present, else from the package's installed share."""
    path = config_dir() / URDF_NAME
    if not path.is_file():
        raise FileNotFoundError(f"{URDF_NAME} not in {path.parent} (the source tree or the installed share)")
    return path


@dataclass(frozen=True)
class NumericIkResult:
    """Outcome of :meth:`ArmModel.inverse_numeric`: ``error`` is the final position error [m]."""

    q: FloatArray
    success: bool
    iterations: int
    error: float


def _fit_angle(angle: float, lower: float, upper: float, reference: float) -> float | None:
    """The representative ``angle + 2 pi k`` nearest ``reference`` within ``[lower, upper]``, or None."""
    a = angle + _TWO_PI * round((reference - angle) / _TWO_PI)
    if a > upper + _LIMIT_SLACK:
        a -= _TWO_PI
    elif a < lower - _LIMIT_SLACK:
        a += _TWO_PI
    if a > upper + _LIMIT_SLACK or a < lower - _LIMIT_SLACK:
        return None
    return min(max(a, lower), upper)


class ArmModel(SerialArm):
    """The paper's arm: a :class:`SerialArm` with the PUMA closed form, mounted at O, axes as the body's.

    Build it with :meth:`from_urdf`. ``model``/``data`` are Pinocchio's Model
    and its Data (scratch space: an ArmModel is not thread-safe).
    """

    def __init__(
        self,
        model: pin.Model,
        mount_position: ArrayLike,
        *,
        effector_frame: str = "effector",
        acceleration_limits: ArrayLike | None = None,
        urdf_path: str | Path | None = None,
    ) -> None:
        if model.nq != 3 or model.nv != 3:
            raise ValueError(f"expected a 3-DOF arm, got nq={model.nq}, nv={model.nv}")
        if not model.existFrame(effector_frame):
            raise ValueError(f"no frame named {effector_frame!r} in the model")
        mount = np.array(mount_position, dtype=float).reshape(3)
        acc = (
            np.full(3, DEFAULT_ACCELERATION_LIMIT)
            if acceleration_limits is None
            else np.broadcast_to(np.asarray(acceleration_limits, dtype=float), (3,))
        )
        limits = JointLimits(
            lower=np.array(model.lowerPositionLimit),
            upper=np.array(model.upperPositionLimit),
            velocity=np.array(model.velocityLimit),
            effort=np.array(model.effortLimit),
            acceleration=np.array(acc),
        )
        super().__init__(model, effector_frame, limits, pin.SE3(np.eye(3), mount), urdf_path=urdf_path)
        self.mount_position.setflags(write=False)
        frame = model.frames[self.effector_frame_id]
        self.link_lengths: tuple[float, float, float] = (
            float(np.linalg.norm(model.jointPlacements[2].translation)),
            float(np.linalg.norm(model.jointPlacements[3].translation)),
            float(np.linalg.norm(frame.placement.translation)),
        )
        self._setup_closed_form()
        self._check_closed_form()

    @classmethod
    def from_urdf(
        cls,
        urdf_path: str | Path,
        mount_position: ArrayLike,
        *,
        effector_frame: str = "effector",
        acceleration_limits: ArrayLike | None = None,
    ) -> ArmModel:
        """Load the URDF (root = ``arm_base`` at O) and place it at ``mount_position`` [m, body frame]."""
        model = pin.buildModelFromUrdf(str(urdf_path))
        return cls(
            model,
            mount_position,
            effector_frame=effector_frame,
            acceleration_limits=acceleration_limits,
            urdf_path=urdf_path,
        )

    # ------------------------------------------------------------------ closed form set-up

    def _setup_closed_form(self) -> None:
        l1, l2, l3 = self.link_lengths
        self._l = (l1, l2, l3)
        self._mount = tuple(float(v) for v in self.mount_position)
        self._lower = tuple(float(v) for v in self.limits.lower)
        self._upper = tuple(float(v) for v in self.limits.upper)
        lo3, hi3 = self._lower[2], self._upper[2]
        min_abs = 0.0 if lo3 <= 0.0 <= hi3 else min(abs(lo3), abs(hi3))
        max_abs = min(math.pi, max(abs(lo3), abs(hi3)))

        def reach(q3: float) -> float:
            return math.sqrt(max(l2 * l2 + l3 * l3 + 2.0 * l2 * l3 * math.cos(q3), 0.0))

        self.outer_radius = reach(min_abs)
        """Outer radius of the reachable shell about the shoulder [m]."""
        self.inner_radius = reach(max_abs)
        """Inner radius of the reachable shell about the shoulder [m] (set by the elbow's limit)."""
        self.shoulder_position: FloatArray = self.mount_position + np.array([0.0, 0.0, l1])

    def _check_closed_form(self) -> None:
        """Refuse a URDF whose kinematics the closed form does not describe."""
        rng = np.random.default_rng(0)
        for q in rng.uniform(-2.0, 2.0, size=(8, 3)):
            gap = np.linalg.norm(self.forward(q) - self.forward_many(q[None, :])[0])
            if not gap < 1e-9:
                raise ValueError(
                    f"the URDF's kinematics differ from the PUMA closed form documented in {__name__} "
                    f"(by {gap:.3g} m at q={q})"
                )

    # ------------------------------------------------------------------ forward kinematics

    def forward(self, q: ArrayLike) -> FloatArray:
        """Effector position [m] in the body frame (origin C) by Pinocchio: ``O + DK(q)``."""
        qv = np.asarray(q, dtype=float).reshape(3)
        pin.forwardKinematics(self.model, self.data, qv)
        pin.updateFramePlacement(self.model, self.data, self.effector_frame_id)
        return self.mount_position + self.data.oMf[self.effector_frame_id].translation

    def forward_many(self, Q: ArrayLike) -> FloatArray:
        """Closed-form ``O + DK(q)`` for a batch ``(N, 3) -> (N, 3)`` [m, body frame]."""
        Qa = np.asarray(Q, dtype=float)
        q1, q2, q3 = Qa[..., 0], Qa[..., 1], Qa[..., 2]
        l1, l2, l3 = self._l
        r = l2 * np.cos(q2) + l3 * np.cos(q2 + q3)
        z = l1 + l2 * np.sin(q2) + l3 * np.sin(q2 + q3)
        return self.mount_position + np.stack([-r * np.sin(q1), r * np.cos(q1), z], axis=-1)

    def _forward_floats(self, q1: float, q2: float, q3: float) -> tuple[float, float, float]:
        l1, l2, l3 = self._l
        r = l2 * math.cos(q2) + l3 * math.cos(q2 + q3)
        return (-r * math.sin(q1), r * math.cos(q1), l1 + l2 * math.sin(q2) + l3 * math.sin(q2 + q3))

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """``d p_body / d q`` (3, 3) by Pinocchio (LOCAL_WORLD_ALIGNED = body axes)."""
        qv = np.asarray(q, dtype=float).reshape(3)
        J = pin.computeFrameJacobian(
            self.model, self.data, qv, self.effector_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return np.array(J[:3, :])

    # ------------------------------------------------------------------ closed-form inverse kinematics

    def _relative(self, p_body: ArrayLike) -> tuple[float, float, float]:
        try:
            px, py, pz = cast("Sequence[float]", p_body)
        except (TypeError, ValueError):
            raise ValueError(f"expected a 3-vector target, got {p_body!r}") from None
        mx, my, mz = self._mount
        return float(px) - mx, float(py) - my, float(pz) - mz

    @staticmethod
    def _previous(q_previous: ArrayLike | None) -> tuple[float, float, float] | None:
        if q_previous is None:
            return None
        a, b, c = cast("Sequence[float]", q_previous)
        return float(a), float(b), float(c)

    def _candidates(
        self, dx: float, dy: float, dz: float, q1_facing: float
    ) -> list[tuple[float, float, float]]:
        """The four raw solutions (facing up, facing down, flipped up, flipped down); D within the shell."""
        _, l2, l3 = self._l
        s = dz - self._l[0]
        rho = math.hypot(dx, dy)
        c3 = (rho * rho + s * s - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
        a3 = math.acos(min(1.0, max(-1.0, c3)))
        out = []
        for q1, r, first in ((q1_facing, rho, -a3), (q1_facing + math.pi, -rho, a3)):
            phi = math.atan2(s, r)
            for q3 in (first, -first):
                q2 = phi - math.atan2(l3 * math.sin(q3), l2 + l3 * math.cos(q3))
                out.append((q1, q2, q3))
        return out

    def _select(
        self, candidates: list[tuple[float, float, float]], prev: tuple[float, float, float] | None
    ) -> tuple[float, float, float] | None:
        lo, hi = self._lower, self._upper
        ref = prev if prev is not None else (0.0, 0.0, 0.0)
        best: tuple[float, float, float] | None = None
        best_cost = math.inf
        for cand in candidates:
            a = _fit_angle(cand[0], lo[0], hi[0], ref[0])
            b = _fit_angle(cand[1], lo[1], hi[1], ref[1])
            c = _fit_angle(cand[2], lo[2], hi[2], ref[2])
            if a is None or b is None or c is None:
                continue
            if prev is None:
                return (a, b, c)
            cost = (a - ref[0]) ** 2 + (b - ref[1]) ** 2 + (c - ref[2]) ** 2
            if cost < best_cost:
                best, best_cost = (a, b, c), cost
        return best

    def inverse(
        self,
        p_body: ArrayLike,
        q_previous: ArrayLike | None = None,
        rotation_body: ArrayLike | None = None,
        *,
        guess: ArrayLike | None = None,
    ) -> FloatArray:
        """Closed-form IK of ``p_body`` [m, body frame]: the branch nearest ``q_previous`` (see module doc).

        Raises :class:`UnreachableTargetError` outside the reachable shell, when no
        branch respects the position limits, or on the waist axis without
        ``q_previous`` (with it, its q1 is kept).
        """
        dx, dy, dz = self._relative(p_body)
        prev = self._previous(q_previous)
        s = dz - self._l[0]
        rho = math.hypot(dx, dy)
        dist = math.hypot(rho, s)
        if dist > self.outer_radius or dist < self.inner_radius:
            q_near, miss = self.inverse_nearest(p_body, q_previous)
            raise UnreachableTargetError(p_body, miss, q_near, "outside the reachable shell")
        if rho < WAIST_AXIS_TOLERANCE:
            if prev is None:
                q_near, _ = self.inverse_nearest(p_body, None)
                raise UnreachableTargetError(p_body, 0.0, q_near, "on the waist axis, q1 undefined")
            q1_facing = prev[0]
        else:
            q1_facing = math.atan2(-dx, dy)
        q = self._select(self._candidates(dx, dy, dz, q1_facing), prev)
        if q is None:
            q_near, miss = self.inverse_nearest(p_body, q_previous)
            raise UnreachableTargetError(p_body, miss, q_near, "no branch within the joint limits")
        return np.array(q)

    def inverse_nearest(
        self, p_body: ArrayLike, q_previous: ArrayLike | None = None, rotation_body: ArrayLike | None = None
    ) -> tuple[FloatArray, float]:
        """IK of the reachable point nearest ``p_body`` and the miss distance [m] (0.0 if reachable).

        Never raises for a finite target; the result is within the position limits.
        """
        dx, dy, dz = self._relative(p_body)
        prev = self._previous(q_previous)
        l1 = self._l[0]
        s = dz - l1
        dist = math.sqrt(dx * dx + dy * dy + s * s)
        projected = False
        if dist > self.outer_radius or dist < self.inner_radius:
            radius = self.outer_radius if dist > self.outer_radius else self.inner_radius
            if dist > 1e-12:
                k = radius / dist
                dx, dy, s = dx * k, dy * k, s * k
            else:
                q1 = prev[0] if prev is not None else 0.0
                dx, dy, s = -radius * math.sin(q1), radius * math.cos(q1), 0.0
            projected = True
        rho = math.hypot(dx, dy)
        if rho < WAIST_AXIS_TOLERANCE:
            q1_facing = prev[0] if prev is not None else 0.0
        else:
            q1_facing = math.atan2(-dx, dy)
        candidates = self._candidates(dx, dy, s + l1, q1_facing)
        q = self._select(candidates, prev)
        if q is None:
            qa = self.limits.clip(candidates[0])
            projected = True
        else:
            qa = np.array(q)
        if not projected:
            return qa, 0.0
        ex, ey, ez = self._forward_floats(float(qa[0]), float(qa[1]), float(qa[2]))
        rx, ry, rz = self._relative(p_body)
        return qa, math.sqrt((rx - ex) ** 2 + (ry - ey) ** 2 + (rz - ez) ** 2)

    def inverse_many(
        self, P: ArrayLike, q_initial: ArrayLike | None = None, rotations: ArrayLike | None = None
    ) -> FloatArray:
        """IK of a time series ``(N, 3) -> (N, 3)``, each sample's branch nearest the previous sample's.

        The first sample is solved relative to ``q_initial`` (default branch if
        None). Raises :class:`UnreachableTargetError` at the first unreachable sample.
        """
        Pa = np.asarray(P, dtype=float).reshape(-1, 3)
        out = np.empty_like(Pa)
        prev: ArrayLike | None = q_initial
        for i, p in enumerate(Pa.tolist()):
            q = self.inverse(p, prev)
            out[i] = q
            prev = q
        return out

    MAX_BRANCH_SEGMENTS = 64
    """Most branch-consistent segments :meth:`inverse_many_vectorised` solves before stepping."""

    def inverse_many_vectorised(
        self, P: ArrayLike, q_initial: ArrayLike | None = None, rotations: ArrayLike | None = None
    ) -> FloatArray:
        """:meth:`inverse_many` with the per-sample branch choice done on whole arrays.

        All four closed-form branches are computed for every sample at once.
        A run of samples is assumed to stay on one branch, unwrapped by
        multiples of 2 pi; then every sample's choice is redone exactly as
        :meth:`inverse` would make it given the sample before, and the run is
        kept up to the first sample where that choice differs, from which a
        new run starts. Samples outside the shell or on the waist axis, and
        runs that keep breaking, are left to :meth:`inverse_many` (same
        results and errors).
        """
        Pa = np.asarray(P, dtype=float).reshape(-1, 3)
        candidates = self._candidates_many(Pa)
        if candidates is None or Pa.shape[0] < 2:
            return self.inverse_many(Pa, q_initial)
        out = np.empty_like(Pa)
        out[0] = self.inverse(Pa[0], q_initial)
        start = 0
        for _ in range(self.MAX_BRANCH_SEGMENTS):
            start = self._extend_branch(candidates, out, start)
            if start < 0:  # no branch within the limits there: let inverse() raise
                start = -start - 1
                break
            if start >= Pa.shape[0] - 1:
                return out
        out[start + 1 :] = self.inverse_many(Pa[start + 1 :], out[start])
        return out

    def _candidates_many(self, P: FloatArray) -> FloatArray | None:
        """(N, 4, 3): :meth:`_candidates` for every sample, or None if one is unreachable or on the axis."""
        l1, l2, l3 = self._l
        d = P - self.mount_position
        s = d[:, 2] - l1
        rho = np.hypot(d[:, 0], d[:, 1])
        dist = np.hypot(rho, s)
        if np.any((dist > self.outer_radius) | (dist < self.inner_radius) | (rho < WAIST_AXIS_TOLERANCE)):
            return None
        c3 = (rho * rho + s * s - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
        a3 = np.arccos(np.minimum(1.0, np.maximum(-1.0, c3)))
        q1_facing = np.arctan2(-d[:, 0], d[:, 1])
        out = np.empty((P.shape[0], 4, 3))
        for half, (q1, r, first) in enumerate(((q1_facing, rho, -a3), (q1_facing + math.pi, -rho, a3))):
            phi = np.arctan2(s, r)
            for k, q3 in enumerate((first, -first)):
                column = 2 * half + k
                out[:, column, 0] = q1
                out[:, column, 1] = phi - np.arctan2(l3 * np.sin(q3), l2 + l3 * np.cos(q3))
                out[:, column, 2] = q3
        return out

    def _extend_branch(self, candidates: FloatArray, out: FloatArray, start: int) -> int:
        """Fill ``out`` after ``start`` along the branch of ``out[start]``; return the last index known right.

        Returns ``-(index)`` instead when no branch respects the limits at ``index``.
        """
        raw = candidates[start:]
        wrapped = np.abs(np.remainder(raw[0] - out[start] + math.pi, _TWO_PI) - math.pi)
        branch = int(np.argmin(np.sum(wrapped * wrapped, axis=1)))
        path = raw[1:, branch]
        turns = np.round((out[start] - path[0]) / _TWO_PI) + np.concatenate(
            [np.zeros((1, 3)), np.cumsum(np.round((path[:-1] - path[1:]) / _TWO_PI), axis=0)]
        )
        guess = self._fit_angles(path, turns)[0]
        previous = np.concatenate([out[start : start + 1], guess[:-1]])
        chosen, valid = self._select_many(raw[1:], previous)
        wrong = np.flatnonzero(~valid | np.any(chosen != guess, axis=1))
        end = len(guess) if wrong.size == 0 else int(wrong[0])
        out[start + 1 : start + 1 + end] = guess[:end]
        if end == len(guess):
            return start + end
        if not valid[end]:
            return -(start + 1 + end)
        out[start + 1 + end] = chosen[end]
        return start + 1 + end

    def _fit_angles(self, angles: FloatArray, turns: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Vectorised :func:`_fit_angle` given the whole turns ``round((reference - angle) / 2 pi)``."""
        lower, upper = self.limits.lower, self.limits.upper
        a = angles + _TWO_PI * turns
        a = np.where(
            a > upper + _LIMIT_SLACK, a - _TWO_PI, np.where(a < lower - _LIMIT_SLACK, a + _TWO_PI, a)
        )
        valid = ~((a > upper + _LIMIT_SLACK) | (a < lower - _LIMIT_SLACK))
        return np.minimum(np.maximum(a, lower), upper), valid

    def _select_many(
        self, candidates: FloatArray, previous: FloatArray
    ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Vectorised :meth:`_select` given the previous configurations: (chosen (N, 3), any valid (N,))."""
        reference = previous[:, None, :]
        fitted, valid = self._fit_angles(candidates, np.round((reference - candidates) / _TWO_PI))
        ok = np.all(valid, axis=2)
        gap = fitted - reference
        cost = np.where(ok, gap[..., 0] ** 2 + gap[..., 1] ** 2 + gap[..., 2] ** 2, np.inf)
        best = np.argmin(cost, axis=1)
        return fitted[np.arange(len(best)), best], np.any(ok, axis=1)

    # ------------------------------------------------------------------ numeric inverse kinematics

    def inverse_numeric(
        self,
        p_body: ArrayLike,
        q_initial: ArrayLike,
        *,
        tolerance: float = 1e-10,
        max_iterations: int = 200,
        damping: float = 1e-6,
    ) -> NumericIkResult:
        """Damped least squares on the Pinocchio model, for any arm with a 3D position target.

        Step ``dq = J^T (J J^T + damping I)^-1 e``, ``q <- integrate(q, dq)``;
        stops when ``|e| < tolerance`` [m] or after ``max_iterations`` steps.
        Position limits are not enforced.
        """
        target = np.asarray(p_body, dtype=float).reshape(3) - self.mount_position
        q = np.array(q_initial, dtype=float).reshape(self.model.nq)
        model, data, fid = self.model, self.data, self.effector_frame_id
        eye = np.eye(3)
        error = math.inf
        for iteration in range(max_iterations + 1):
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacement(model, data, fid)
            e = target - data.oMf[fid].translation
            error = float(np.linalg.norm(e))
            if error < tolerance:
                return NumericIkResult(q=q, success=True, iterations=iteration, error=error)
            if iteration == max_iterations:
                break
            J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3, :]
            dq = J.T @ np.linalg.solve(J @ J.T + damping * eye, e)
            q = pin.integrate(model, q, dq)
        return NumericIkResult(q=q, success=False, iterations=max_iterations, error=error)

    # ------------------------------------------------------------------ workspace

    def reach_margin(self, p_body: ArrayLike) -> tuple[float, float]:
        """(Distance inside the reachable shell [m], negative outside; distance from the waist axis [m])."""
        dx, dy, dz = self._relative(p_body)
        s = dz - self._l[0]
        dist = math.sqrt(dx * dx + dy * dy + s * s)
        return min(self.outer_radius - dist, dist - self.inner_radius), math.hypot(dx, dy)

    def reach_margin_many(self, P: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Vectorised :meth:`reach_margin`: ``(N, 3) -> ((N,), (N,))``."""
        d = np.asarray(P, dtype=float) - self.shoulder_position
        dist = np.linalg.norm(d, axis=-1)
        return np.minimum(self.outer_radius - dist, dist - self.inner_radius), np.hypot(d[..., 0], d[..., 1])


def arm_from_description(description: ArmDescription) -> SerialArm:
    """The arm of ``description``: the PUMA closed form when the URDF is that arm, else the numeric IK.

    The closed form is used for a 3-joint arm in ``position`` mode whose base is
    the URDF's root, mounted with its axes parallel to the body's, and whose
    kinematics match the closed form (checked at random configurations).
    ArmDescriptionError for a description that does not fit the file.
    """
    chain = load_chain(description)
    parallel = not any(description.mount_rpy)
    if chain.model.nv == 3 and description.target_mode == "position" and parallel:
        root_is_base = np.allclose(chain.root_in_body.translation, description.mount_position, atol=0.0)
        if root_is_base and np.allclose(chain.root_in_body.rotation, np.eye(3), atol=0.0):
            try:
                arm = ArmModel(
                    chain.model,
                    description.mount_position,
                    effector_frame=chain.tip_link,
                    acceleration_limits=chain.acceleration,
                    urdf_path=description.urdf,
                )
            except ValueError:
                pass
            else:
                arm.limits = JointLimits(
                    arm.limits.lower, arm.limits.upper, chain.velocity, arm.limits.effort, chain.acceleration
                )
                return arm
    return SerialArm.from_description(description)
