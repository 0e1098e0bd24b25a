"""NED / FRD inputs converted to the z-up frames by the standard fixed rotations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvm_correction.core.rotation import matrix_from_quaternion
from uvm_correction.core.vehicle.frame_convention import FrameConvention

M = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
B = np.diag([1.0, -1.0, -1.0])


def random_quaternion(rng: np.random.Generator) -> tuple[float, float, float, float]:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def test_enu_flu_is_the_identity() -> None:
    c = FrameConvention()
    assert c.identity
    q = (0.1, 0.2, 0.3, math.sqrt(1 - 0.14))
    assert c.orientation(q) == pytest.approx(q, abs=1e-15)
    assert c.world_vector((1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)
    assert c.body_vector((1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)


def test_a_ned_heading_becomes_the_enu_yaw() -> None:
    """Level, heading psi clockwise from north in NED/FRD is yaw pi/2 - psi in ENU/FLU."""
    c = FrameConvention("ned", "frd")
    for psi in (0.0, 0.3, math.pi / 2, 2.5, -1.0):
        q = c.orientation((0.0, 0.0, math.sin(psi / 2), math.cos(psi / 2)))
        yaw = math.pi / 2 - psi
        expected = np.array(
            [[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
        )
        assert np.allclose(matrix_from_quaternion(q), expected, atol=1e-12)
    assert c.world_vector((1.0, 0.0, 0.0)) == (0.0, 1.0, -0.0)  # 1 m north is ENU y
    assert c.world_vector((0.0, 0.0, 2.0)) == (0.0, 0.0, -2.0)  # 2 m down
    assert c.body_vector((1.0, 2.0, 3.0)) == (1.0, -2.0, -3.0)


@pytest.mark.parametrize("world, body", [("ned", "frd"), ("ned", "flu"), ("enu", "frd")])
def test_the_conversion_is_m_r_b_and_keeps_every_physical_point(world: str, body: str) -> None:
    c = FrameConvention(world, body)
    m = M if world == "ned" else np.eye(3)
    b = B if body == "frd" else np.eye(3)
    rng = np.random.default_rng(3)
    for _ in range(50):
        q_in = random_quaternion(rng)
        r_in = matrix_from_quaternion(q_in)
        r = matrix_from_quaternion(c.orientation(q_in))
        assert np.allclose(r, m @ r_in @ b, atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
        position = tuple(rng.normal(size=3).tolist())
        lever = tuple(rng.normal(size=3).tolist())
        point_in = np.array(position) + r_in @ np.array(lever)  # a body point, in the input world
        point = np.array(c.world_vector(position)) + r @ np.array(c.body_vector(lever))
        assert np.allclose(point, m @ point_in, atol=1e-12)


def test_variances_follow_their_axes() -> None:
    assert FrameConvention("ned", "frd").world_variances((1.0, 2.0, 3.0)) == (2.0, 1.0, 3.0)
    assert FrameConvention("enu", "flu").world_variances((1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)


def test_an_unknown_convention_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="'nwu'"):
        FrameConvention("nwu", "flu")
    with pytest.raises(ValueError, match="'rfu'"):
        FrameConvention("enu", "rfu")
