"""Frames and rotation (eq. 3-4) and the correction (eq. 2) against the paper's printed formulas."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import ArrayLike

from uvm_correction.core.correction.transform import correct, uncorrect
from uvm_correction.core.rotation import (
    angles_from_matrix,
    angles_from_quaternion,
    angular_acceleration_body,
    angular_velocity_body,
    angular_velocity_world,
    canonical_quaternion,
    matrix_from_quaternion,
    quaternion_from_angles,
    quaternion_multiply,
    rotation_matrix,
    rotation_x,
    rotation_y,
    rotation_z,
)

RNG = np.random.default_rng(20150401)


def paper_matrix(alpha: float, beta: float, gamma: float) -> np.ndarray:
    """Eq. (4) exactly as printed, element by element."""
    sa, ca = np.sin(alpha), np.cos(alpha)
    sb, cb = np.sin(beta), np.cos(beta)
    sg, cg = np.sin(gamma), np.cos(gamma)
    return np.array(
        [
            [cb * cg - sa * sb * sg, -sb * ca, sg * cb + sa * sb * cg],
            [sb * cg + sa * sg * cb, ca * cb, sb * sg - sa * cb * cg],
            [-sg * ca, sa, ca * cg],
        ]
    )


def paper_expanded_correction(
    p: np.ndarray, pc: np.ndarray, alpha: float, beta: float, gamma: float
) -> np.ndarray:
    """The expanded product P* = R^T (P - Pc) as printed after eq. (4)."""
    sa, ca = np.sin(alpha), np.cos(alpha)
    sb, cb = np.sin(beta), np.cos(beta)
    sg, cg = np.sin(gamma), np.cos(gamma)
    dx, dy, dz = p - pc
    return np.array(
        [
            (cb * cg - sa * sb * sg) * dx + (sb * cg + sa * sg * cb) * dy - sg * ca * dz,
            -sb * ca * dx + ca * cb * dy + sa * dz,
            (sg * cb + sa * sb * cg) * dx + (sb * sg - sa * cb * cg) * dy + ca * cg * dz,
        ]
    )


def random_angles(count: int, limit: float = np.pi) -> np.ndarray:
    angles = RNG.uniform(-limit, limit, (count, 3))
    angles[:, 0] = RNG.uniform(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3, count)
    return angles


def test_rotation_matches_printed_eq4() -> None:
    for alpha, beta, gamma in random_angles(200):
        np.testing.assert_allclose(
            rotation_matrix(alpha, beta, gamma), paper_matrix(alpha, beta, gamma), atol=1e-15
        )


def test_rotation_is_vectorised_and_orthonormal() -> None:
    angles = random_angles(500)
    rotations = rotation_matrix(angles[:, 0], angles[:, 1], angles[:, 2])
    assert rotations.shape == (500, 3, 3)
    eye = np.broadcast_to(np.eye(3), rotations.shape)
    np.testing.assert_allclose(np.swapaxes(rotations, -1, -2) @ rotations, eye, atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(rotations), 1.0, atol=1e-14)


def test_angles_follow_the_gyro_axes() -> None:
    # Trim alone tips the nose (Y*) up: the longitudinal axis gains a +Z component.
    assert rotation_matrix(0.1, 0.0, 0.0)[2, 1] == pytest.approx(np.sin(0.1))
    # Yaw alone turns Y* towards -X (counter-clockwise seen from above).
    assert rotation_matrix(0.0, 0.1, 0.0)[0, 1] == pytest.approx(-np.sin(0.1))
    # Roll alone lowers the starboard side (X*): X* gains a -Z component.
    assert rotation_matrix(0.0, 0.0, 0.1)[2, 0] == pytest.approx(-np.sin(0.1))


def test_correction_matches_printed_expansion() -> None:
    for alpha, beta, gamma in random_angles(300, limit=1.0):
        p, pc = RNG.uniform(-2, 2, 3), RNG.uniform(-0.5, 0.5, 3)
        expected = paper_expanded_correction(p, pc, alpha, beta, gamma)
        np.testing.assert_allclose(correct(p, pc, rotation_matrix(alpha, beta, gamma)), expected, atol=1e-14)


def test_correction_vectorised_over_time_and_inverse() -> None:
    angles = random_angles(1000, limit=0.5)
    rotations = rotation_matrix(angles[:, 0], angles[:, 1], angles[:, 2])
    p, pc = RNG.uniform(-2, 2, (1000, 3)), RNG.uniform(-0.1, 0.1, (1000, 3))
    body = correct(p, pc, rotations)
    assert body.shape == (1000, 3)
    for i in (0, 499, 999):
        np.testing.assert_allclose(body[i], correct(p[i], pc[i], rotations[i]), atol=1e-15)
    np.testing.assert_allclose(uncorrect(body, pc, rotations), p, atol=1e-14)


def test_quaternion_follows_eq4_and_round_trips() -> None:
    angles = random_angles(2000)
    quaternions = quaternion_from_angles(angles[:, 0], angles[:, 1], angles[:, 2])
    np.testing.assert_allclose(np.linalg.norm(quaternions, axis=-1), 1.0, atol=1e-15)
    assert np.all(quaternions[:, 3] >= 0.0)
    rotations = rotation_matrix(angles[:, 0], angles[:, 1], angles[:, 2])
    np.testing.assert_allclose(matrix_from_quaternion(quaternions), rotations, atol=1e-14)
    for i in (0, 1000, 1999):  # one quaternion takes the plain-float path: the same matrix
        np.testing.assert_array_equal(
            matrix_from_quaternion(quaternions[i]), matrix_from_quaternion(quaternions)[i]
        )
    assert matrix_from_quaternion(quaternions.reshape(40, 50, 4)).shape == (40, 50, 3, 3)
    recovered = np.stack(angles_from_quaternion(quaternions), -1)
    np.testing.assert_allclose(recovered, angles, atol=1e-12)
    # -q is the same rotation and gives the same angles.
    np.testing.assert_allclose(np.stack(angles_from_quaternion(-quaternions), -1), angles, atol=1e-12)
    np.testing.assert_allclose(canonical_quaternion(-quaternions), quaternions, atol=0.0)


@pytest.mark.parametrize("alpha", [np.pi / 2, -np.pi / 2])
def test_gimbal_lock_puts_the_turn_into_yaw(alpha: float) -> None:
    for beta, gamma in RNG.uniform(-1.0, 1.0, (50, 2)):
        rotation = rotation_matrix(alpha, beta, gamma)
        a, b, g = angles_from_matrix(rotation)
        assert float(g) == 0.0
        assert float(a) == pytest.approx(alpha, abs=1e-7)
        # The rebuilt rotation is the same even though the split of yaw and roll is not.
        np.testing.assert_allclose(rotation_matrix(a, b, g), rotation, atol=1e-7)


def test_angular_velocity_matches_finite_differences() -> None:
    angles, rates, accels = (
        random_angles(200, 1.0),
        RNG.uniform(-1, 1, (200, 3)),
        RNG.uniform(-1, 1, (200, 3)),
    )
    h = 1e-6
    rotation = rotation_matrix(*angles.T)
    later = rotation_matrix(*(angles + h * rates).T)
    earlier = rotation_matrix(*(angles - h * rates).T)
    skew = np.swapaxes(rotation, -1, -2) @ (later - earlier) / (2 * h)
    body = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], -1)
    np.testing.assert_allclose(angular_velocity_body(angles, rates), body, atol=1e-8)
    world = np.einsum("nij,nj->ni", rotation, body)
    np.testing.assert_allclose(angular_velocity_world(angles, rates), world, atol=1e-8)
    ahead = angular_velocity_body(angles + h * rates + 0.5 * h * h * accels, rates + h * accels)
    behind = angular_velocity_body(angles - h * rates + 0.5 * h * h * accels, rates - h * accels)
    np.testing.assert_allclose(
        angular_acceleration_body(angles, rates, accels), (ahead - behind) / (2 * h), atol=1e-7
    )


def elementary_product(alpha: ArrayLike, beta: ArrayLike, gamma: ArrayLike) -> np.ndarray:
    """Eq. (4) as the product of the elementary rotations of eq. (3)."""
    return rotation_z(beta) @ rotation_x(alpha) @ rotation_y(gamma)


def axis_quaternion(axis: int, angle: ArrayLike) -> np.ndarray:
    half = 0.5 * np.asarray(angle, dtype=float)
    q = np.zeros((*half.shape, 4))
    q[..., axis] = np.sin(half)
    q[..., 3] = np.cos(half)
    return q


def product_quaternion(alpha: ArrayLike, beta: ArrayLike, gamma: ArrayLike) -> np.ndarray:
    """``qz(beta) * qx(alpha) * qy(gamma)`` as Hamilton products, with w >= 0."""
    q = quaternion_multiply(
        quaternion_multiply(axis_quaternion(2, beta), axis_quaternion(0, alpha)), axis_quaternion(1, gamma)
    )
    return canonical_quaternion(q)


@pytest.mark.parametrize("shape", [(), (1,), (300,), (4, 5)])
def test_closed_forms_equal_the_elementary_products(shape: tuple[int, ...]) -> None:
    alpha, beta, gamma = RNG.uniform(-4.0, 4.0, (3, *shape))  # every quadrant, both signs of w
    rotations = rotation_matrix(alpha, beta, gamma)
    quaternions = quaternion_from_angles(alpha, beta, gamma)
    assert rotations.shape == (*shape, 3, 3) and quaternions.shape == (*shape, 4)
    np.testing.assert_allclose(rotations, elementary_product(alpha, beta, gamma), rtol=0, atol=1e-15)
    np.testing.assert_allclose(quaternions, product_quaternion(alpha, beta, gamma), rtol=0, atol=1e-15)
    assert np.all(quaternions[..., 3] >= 0.0)
    # One sample given as Python floats or numpy float64 takes the plain-math path: same values.
    for index in list(np.ndindex(shape))[:50]:
        for angles in (
            [float(x[index]) for x in (alpha, beta, gamma)],
            [x[index] for x in (alpha, beta, gamma)],
        ):
            rotation, quaternion = rotation_matrix(*angles), quaternion_from_angles(*angles)
            assert rotation.shape == (3, 3) and rotation.dtype == np.float64
            assert quaternion.shape == (4,) and quaternion.dtype == np.float64 and quaternion[3] >= 0.0
            np.testing.assert_allclose(rotation, rotations[index], rtol=0, atol=1e-15)
            np.testing.assert_allclose(quaternion, quaternions[index], rtol=0, atol=1e-15)


def test_closed_forms_take_any_scalar_and_broadcast() -> None:
    alpha, beta = RNG.uniform(-2.0, 2.0, (5, 1)), RNG.uniform(-2.0, 2.0, (1, 4))
    gamma = 0.3
    assert rotation_matrix(alpha, beta, gamma).shape == (5, 4, 3, 3)
    np.testing.assert_allclose(
        rotation_matrix(alpha, beta, gamma), elementary_product(alpha, beta, gamma), rtol=0, atol=1e-15
    )
    np.testing.assert_allclose(
        quaternion_from_angles(alpha, beta, gamma), product_quaternion(alpha, beta, gamma), rtol=0, atol=1e-15
    )
    for scalars in ((1, 0, 2), (np.float32(0.5), 0.1, -0.2), (np.asarray(0.5), 0.1, -0.2), (True, 0.0, 0.0)):
        expected = elementary_product(*(np.asarray(s, dtype=float) for s in scalars))
        np.testing.assert_allclose(rotation_matrix(*scalars), expected, rtol=0, atol=1e-15)
        assert rotation_matrix(*scalars).shape == (3, 3) and quaternion_from_angles(*scalars).shape == (4,)
    np.testing.assert_array_equal(rotation_matrix(0, 0, 0), np.eye(3))
    np.testing.assert_array_equal(quaternion_from_angles(0, 0, 0), [0.0, 0.0, 0.0, 1.0])
    with pytest.raises(ValueError):
        rotation_matrix(np.zeros(2), np.zeros(3), 0.0)


def test_angular_velocity_of_one_sample_equals_the_batch() -> None:
    angles, rates = random_angles(100), RNG.uniform(-1, 1, (100, 3))
    batch = angular_velocity_body(angles, rates)
    assert batch.shape == (100, 3)
    for i in range(0, 100, 7):
        one = angular_velocity_body(angles[i], rates[i])
        assert one.shape == (3,) and one.dtype == np.float64
        np.testing.assert_allclose(one, batch[i], rtol=0, atol=1e-15)
        np.testing.assert_allclose(
            angular_velocity_body(list(angles[i]), tuple(rates[i])), batch[i], atol=1e-15
        )
    # One attitude with many rates broadcasts like the batch.
    np.testing.assert_allclose(
        angular_velocity_body(angles[3], rates),
        angular_velocity_body(np.broadcast_to(angles[3], (100, 3)), rates),
        rtol=0,
        atol=0,
    )
    assert angular_velocity_body(angles.reshape(4, 25, 3), rates.reshape(4, 25, 3)).shape == (4, 25, 3)
