"""Frames, attitude angles and rotations: the one place the conventions are fixed.

Frames (paper section 2)
    world ``XYZ``: origin at the vehicle centre C in its initial position, Z up,
    Y the vehicle's initial longitudinal (forward) axis, X = Y x Z to starboard.
    body ``X*Y*Z*``: fixed to the vehicle at C, equal to the world frame at the
    start. Both are right-forward-up, not REP 103's forward-left-up.

Attitude (paper eq. 3-4)
    alpha: trim (pitch), about the lateral axis X*;
    beta: yaw, about the vertical axis Z;
    gamma: roll, about the longitudinal axis Y*.
    ``R = Rz(beta) @ Rx(alpha) @ Ry(gamma)`` maps body coordinates to world
    coordinates: ``p_world = Pc + R @ p_body``. Angles are radians.

Quaternions
    Always ROS order ``(x, y, z, w)``, unit norm, equal to the product
    ``qz(beta) * qx(alpha) * qy(gamma)`` so that they give the same R as eq. 4.
    q and -q are the same rotation; functions that return a quaternion return
    the one with ``w >= 0``.

Gimbal lock
    ``alpha = asin(R[2, 1])`` lies in [-pi/2, pi/2]. Where ``cos(alpha)`` is
    below ``GIMBAL_LOCK_COS`` yaw and roll turn about the same axis and only
    their sum (alpha > 0) or difference (alpha < 0) is defined; the convention
    is then ``gamma = 0`` and the whole turn goes into beta.

Angular velocity
    ``omega_body = R^T omega_world``; both are derived from the angle rates by
    :func:`angular_velocity_body` and :func:`angular_velocity_world`.

All functions accept scalars or arrays of angles (any shape ``S``) and return
arrays of shape ``S + (3, 3)``, ``S + (4,)`` or ``S + (3,)``.
"""

from __future__ import annotations

import math
from typing import Any, TypeGuard, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

GIMBAL_LOCK_COS = 1e-9
"""Below this cos(alpha) yaw and roll are not separable (see module docstring)."""

_F = TypeVar("_F", float, NDArray[np.floating[Any]])
"""A float or an array of floats: one closed form serves the scalar and the array paths."""


def _is_scalar(value: object) -> TypeGuard[float]:
    """A Python int or float (numpy float64 is one): such inputs take the plain ``math`` paths,
    which cost a fraction of numpy's per-call overhead for one sample."""
    return isinstance(value, float | int)


def _elementary_rotation(angle: ArrayLike, axis: int) -> FloatArray:
    """Rotation about coordinate axis ``axis`` (0, 1, 2: X, Y, Z) by ``angle`` [rad], any shape of angles
    (the matrices in the last two dimensions): [[c, -s], [s, c]] in the plane of the two other axes,
    taken in cyclic order."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    j, k = (axis + 1) % 3, (axis + 2) % 3
    rows = [[zero, zero, zero] for _ in range(3)]
    rows[axis][axis] = one
    rows[j][j], rows[j][k] = c, -s
    rows[k][j], rows[k][k] = s, c
    return np.stack([np.stack(row, -1) for row in rows], -2)


def rotation_x(angle: ArrayLike) -> FloatArray:
    """Elementary rotation about X by ``angle`` [rad] (paper eq. 3, R_X*,alpha)."""
    return _elementary_rotation(angle, 0)


def rotation_y(angle: ArrayLike) -> FloatArray:
    """Elementary rotation about Y by ``angle`` [rad] (paper eq. 3, R_Y*,gamma)."""
    return _elementary_rotation(angle, 1)


def rotation_z(angle: ArrayLike) -> FloatArray:
    """Elementary rotation about Z by ``angle`` [rad] (paper eq. 3, R_Z,beta)."""
    return _elementary_rotation(angle, 2)


def rotation_matrix(alpha: ArrayLike, beta: ArrayLike, gamma: ArrayLike) -> FloatArray:
    """Body-to-world rotation of eq. (4): ``Rz(beta) @ Rx(alpha) @ Ry(gamma)``.

    Multiplied out entry by entry (with plain ``math`` for three scalars) rather than built
    from the elementary matrices: the nodes evaluate it per sample at up to 1 kHz, the
    offline simulator per time series.
    """
    if _is_scalar(alpha) and _is_scalar(beta) and _is_scalar(gamma):
        ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
        return np.array(_matrix_entries(ca, sa, cb, sb, math.cos(gamma), math.sin(gamma)))
    a, b, g = np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float), np.asarray(gamma, dtype=float)
    entries = _matrix_entries(np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g))
    out = np.empty((*np.broadcast_shapes(a.shape, b.shape, g.shape), 3, 3))
    for i, row in enumerate(entries):
        for j, entry in enumerate(row):
            out[..., i, j] = entry
    return out


def _matrix_entries(ca: _F, sa: _F, cb: _F, sb: _F, cg: _F, sg: _F) -> tuple[tuple[_F, _F, _F], ...]:
    """Rows of eq. (4) from the cosines and sines of alpha, beta and gamma."""
    sb_sa, cb_sa = sb * sa, cb * sa
    return (
        (cb * cg - sb_sa * sg, -(sb * ca), cb * sg + sb_sa * cg),
        (sb * cg + cb_sa * sg, cb * ca, sb * sg - cb_sa * cg),
        (-(ca * sg), sa, ca * cg),
    )


def quaternion_multiply(left: ArrayLike, right: ArrayLike) -> FloatArray:
    """Hamilton product ``left * right`` of (x, y, z, w) quaternions."""
    a, b = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        -1,
    )


def canonical_quaternion(quaternion: ArrayLike) -> FloatArray:
    """The same rotation with ``w >= 0`` (q and -q are equal rotations)."""
    q = np.asarray(quaternion, dtype=float)
    return np.where(q[..., 3:4] < 0.0, -q, q)


_NLERP_DOT = 1.0 - 1e-12
"""Above this |q0 . q1| slerp falls back to normalised linear interpolation (identical to rounding)."""


def slerp(q0: ArrayLike, q1: ArrayLike, fraction: float) -> FloatArray:
    """Shortest-arc spherical interpolation of (x, y, z, w) quaternions, ``w >= 0`` result.

    ``fraction`` 0 gives q0, 1 gives q1 (as rotations); values outside [0, 1]
    extrapolate along the same great circle. On four floats, not numpy: the plant calls it at
    every 1 ms step, where numpy's per-call overhead was most of its cost.
    """
    ax, ay, az, aw = np.asarray(q0, dtype=float).reshape(4).tolist()
    bx, by, bz, bw = np.asarray(q1, dtype=float).reshape(4).tolist()
    na = math.sqrt(ax * ax + ay * ay + az * az + aw * aw)
    nb = math.sqrt(bx * bx + by * by + bz * bz + bw * bw)
    ax, ay, az, aw = ax / na, ay / na, az / na, aw / na
    bx, by, bz, bw = bx / nb, by / nb, bz / nb, bw / nb
    dot = ax * bx + ay * by + az * bz + aw * bw
    if dot < 0.0:
        bx, by, bz, bw, dot = -bx, -by, -bz, -bw, -dot
    if dot > _NLERP_DOT:
        ka, kb = 1.0 - fraction, fraction
    else:
        theta = math.acos(min(1.0, dot))
        s = math.sin(theta)
        ka, kb = math.sin((1.0 - fraction) * theta) / s, math.sin(fraction * theta) / s
    x, y, z, w = ka * ax + kb * bx, ka * ay + kb * by, ka * az + kb * bz, ka * aw + kb * bw
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        n = -n
    return np.array([x / n, y / n, z / n, w / n])


def quaternion_from_rotation_vector(rotation_vector: ArrayLike) -> FloatArray:
    """Unit quaternion (x, y, z, w) of a rotation by ``|v|`` [rad] about ``v / |v|``."""
    v = np.asarray(rotation_vector, dtype=float)
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        q = np.array([0.5 * v[0], 0.5 * v[1], 0.5 * v[2], 1.0])
        return q / np.linalg.norm(q)
    axis = v / angle
    half = 0.5 * angle
    return np.array([*(math.sin(half) * axis), math.cos(half)])


def integrate_body_rate(
    quaternion: ArrayLike, angular_velocity_body: ArrayLike, duration: float
) -> FloatArray:
    """Attitude after ``duration`` [s] at a constant body rate [rad/s]: ``q * exp(omega dt / 2)``."""
    step = quaternion_from_rotation_vector(np.asarray(angular_velocity_body, dtype=float) * duration)
    q = quaternion_multiply(np.asarray(quaternion, dtype=float), step)
    return canonical_quaternion(q / np.linalg.norm(q))


def quaternion_from_angles(alpha: ArrayLike, beta: ArrayLike, gamma: ArrayLike) -> FloatArray:
    """Unit quaternion (x, y, z, w) of eq. (4): ``qz(beta) * qx(alpha) * qy(gamma)``.

    The product is multiplied out (with plain ``math`` for three scalars), for the same
    reason as :func:`rotation_matrix`.
    """
    if _is_scalar(alpha) and _is_scalar(beta) and _is_scalar(gamma):
        a, b, g = 0.5 * alpha, 0.5 * beta, 0.5 * gamma
        ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
        q = _quaternion_entries(ca, sa, cb, sb, math.cos(g), math.sin(g))
        return np.array([-v for v in q] if q[3] < 0.0 else q)
    ha, hb, hg = (0.5 * np.asarray(angle, dtype=float) for angle in (alpha, beta, gamma))
    entries = _quaternion_entries(np.cos(ha), np.sin(ha), np.cos(hb), np.sin(hb), np.cos(hg), np.sin(hg))
    out = np.empty((*np.broadcast_shapes(ha.shape, hb.shape, hg.shape), 4))
    for i, entry in enumerate(entries):
        out[..., i] = entry
    return canonical_quaternion(out)


def _quaternion_entries(ca: _F, sa: _F, cb: _F, sb: _F, cg: _F, sg: _F) -> tuple[_F, _F, _F, _F]:
    """(x, y, z, w) of ``qz(beta) * qx(alpha) * qy(gamma)`` from the half angles' cosines and sines."""
    px, py, pz, pw = cb * sa, sb * sa, sb * ca, cb * ca  # qz(beta) * qx(alpha)
    return (px * cg - pz * sg, pw * sg + py * cg, px * sg + pz * cg, pw * cg - py * sg)


def matrix_from_quaternion(quaternion: ArrayLike) -> FloatArray:
    """Rotation matrix of a unit quaternion (x, y, z, w); one quaternion (shape (4,)) in plain floats."""
    q = np.asarray(quaternion, dtype=float)
    if q.shape == (4,):  # cmt's case, per target: numpy's per-call cost would dominate
        return np.array(_quaternion_matrix_entries(*q.tolist()))
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([np.stack(row, -1) for row in _quaternion_matrix_entries(x, y, z, w)], -2)


def _quaternion_matrix_entries(x: _F, y: _F, z: _F, w: _F) -> tuple[tuple[_F, _F, _F], ...]:
    """Rows of the rotation matrix of the unit quaternion (x, y, z, w)."""
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )


def angles_from_matrix(rotation: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(alpha, beta, gamma) of a rotation matrix, inverse of :func:`rotation_matrix`.

    Reads eq. (4): ``R[2,1] = sin(alpha)``, ``R[0,1] = -sin(beta) cos(alpha)``,
    ``R[1,1] = cos(beta) cos(alpha)``, ``R[2,0] = -sin(gamma) cos(alpha)``,
    ``R[2,2] = cos(gamma) cos(alpha)``. At gimbal lock gamma is 0.
    """
    r = np.asarray(rotation, dtype=float)
    sin_alpha = np.clip(r[..., 2, 1], -1.0, 1.0)
    alpha = np.arcsin(sin_alpha)
    cos_alpha = np.sqrt(np.maximum(0.0, r[..., 0, 1] ** 2 + r[..., 1, 1] ** 2))
    locked = cos_alpha < GIMBAL_LOCK_COS
    beta = np.where(locked, np.arctan2(r[..., 1, 0], r[..., 0, 0]), np.arctan2(-r[..., 0, 1], r[..., 1, 1]))
    gamma = np.where(locked, 0.0, np.arctan2(-r[..., 2, 0], r[..., 2, 2]))
    return alpha, beta, gamma


def angles_from_quaternion(quaternion: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(alpha, beta, gamma) of a unit quaternion (x, y, z, w)."""
    return angles_from_matrix(matrix_from_quaternion(quaternion))


def angular_velocity_body(angles: ArrayLike, angle_rates: ArrayLike) -> FloatArray:
    """Body-frame angular velocity [rad/s] from (alpha, beta, gamma) and their rates.

    ``omega_body = alpha' [cg, 0, sg] + beta' [-sg ca, sa, cg ca] + gamma' [0, 1, 0]``.
    ``angles`` and ``angle_rates`` have shape ``S + (3,)`` in the order
    (alpha, beta, gamma). One sample (both of shape (3,)) is computed with plain ``math``.
    """
    angle_array, rate_array = np.asarray(angles, dtype=float), np.asarray(angle_rates, dtype=float)
    if angle_array.shape == rate_array.shape == (3,):
        alpha, _, gamma = angle_array.tolist()
        ca, sa, cg, sg = math.cos(alpha), math.sin(alpha), math.cos(gamma), math.sin(gamma)
        return np.array(_body_rate_entries(ca, sa, cg, sg, *rate_array.tolist()))
    a, _, g = np.moveaxis(angle_array, -1, 0)
    da, db, dg = np.moveaxis(rate_array, -1, 0)
    return np.stack(_body_rate_entries(np.cos(a), np.sin(a), np.cos(g), np.sin(g), da, db, dg), -1)


def _body_rate_entries(ca: _F, sa: _F, cg: _F, sg: _F, da: _F, db: _F, dg: _F) -> tuple[_F, _F, _F]:
    """The components of :func:`angular_velocity_body` from cos/sin of alpha, gamma and the rates."""
    return (da * cg - db * sg * ca, db * sa + dg, da * sg + db * cg * ca)


def angular_acceleration_body(
    angles: ArrayLike, angle_rates: ArrayLike, angle_accelerations: ArrayLike
) -> FloatArray:
    """Time derivative of :func:`angular_velocity_body` [rad/s^2]."""
    a, _, g = np.moveaxis(np.asarray(angles, dtype=float), -1, 0)
    da, db, dg = np.moveaxis(np.asarray(angle_rates, dtype=float), -1, 0)
    dda, ddb, ddg = np.moveaxis(np.asarray(angle_accelerations, dtype=float), -1, 0)
    ca, sa, cg, sg = np.cos(a), np.sin(a), np.cos(g), np.sin(g)
    return np.stack(
        [
            dda * cg - da * dg * sg - ddb * sg * ca - db * (dg * cg * ca - da * sg * sa),
            ddb * sa + db * da * ca + ddg,
            dda * sg + da * dg * cg + ddb * cg * ca - db * (dg * sg * ca + da * cg * sa),
        ],
        -1,
    )


def angular_velocity_world(angles: ArrayLike, angle_rates: ArrayLike) -> FloatArray:
    """World-frame angular velocity [rad/s]: ``R @ omega_body``."""
    a, b, g = np.moveaxis(np.asarray(angles, dtype=float), -1, 0)
    rotation = rotation_matrix(a, b, g)
    body = angular_velocity_body(angles, angle_rates)
    return np.einsum("...ij,...j->...i", rotation, body)


# --------------------------------------------------------------------------------------------
# One quaternion on plain floats: the per-sample paths (sensor model, vehicle-state estimator),
# where numpy's per-call cost would exceed the arithmetic.
# --------------------------------------------------------------------------------------------

Quaternion4 = tuple[float, float, float, float]
"""A unit quaternion (x, y, z, w) as plain floats."""


def quaternion_product(a: tuple[_F, _F, _F, _F], b: tuple[_F, _F, _F, _F]) -> tuple[_F, _F, _F, _F]:
    """Hamilton product ``a * b`` of two (x, y, z, w) tuples (:func:`quaternion_multiply` on floats,
    or per element on tuples of equal-shape arrays)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quaternion_exp(x: float, y: float, z: float) -> Quaternion4:
    """Unit quaternion of the rotation vector (x, y, z) [rad]: a turn by its norm about its direction."""
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-8:  # second order in the angle: exact to rounding there
        q = (0.5 * x, 0.5 * y, 0.5 * z, 1.0 - angle * angle / 8.0)
        norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        return (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)
    s = math.sin(0.5 * angle) / angle
    return (s * x, s * y, s * z, math.cos(0.5 * angle))


def quaternion_log(q: Quaternion4) -> tuple[float, float, float]:
    """Rotation vector [rad] of a unit (x, y, z, w) quaternion, the shortest turn (angle <= pi)."""
    x, y, z, w = q
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-8:
        k = 2.0 / w if w > 0.0 else 2.0
        return (k * x, k * y, k * z)
    k = 2.0 * math.atan2(s, w) / s
    return (k * x, k * y, k * z)


def quaternion_conjugate(q: Quaternion4) -> Quaternion4:
    """The inverse rotation of a unit quaternion."""
    return (-q[0], -q[1], -q[2], q[3])


def quaternion_normalised(q: Quaternion4) -> Quaternion4:
    """``q / |q|`` with ``w >= 0``."""
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[3] < 0.0:
        norm = -norm
    return (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)


def quaternion_rotate(q: Quaternion4, v: tuple[float, float, float]) -> tuple[float, float, float]:
    """``R(q) v`` for a unit quaternion: the body vector v in the world frame."""
    x, y, z, w = q
    vx, vy, vz = v
    # t = 2 (q_vec x v); R v = v + w t + q_vec x t
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def quaternion_rotate_inverse(q: Quaternion4, v: tuple[float, float, float]) -> tuple[float, float, float]:
    """``R(q)^T v``: the world vector v in the body frame."""
    return quaternion_rotate((-q[0], -q[1], -q[2], q[3]), v)
