"""Inverse dynamics on the moving base, dry and in water, against hand-derived values."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from test_arm import L2, L3, MOUNT

from uvm_correction.core.arm.closed_form import ArmModel, default_urdf_path
from uvm_correction.core.arm.dynamics import (
    STANDARD_GRAVITY,
    BaseMotion,
    WaterProperties,
    floating_arm,
    inverse_dynamics,
)
from uvm_correction.core.rotation import rotation_matrix

M1, M2, M3 = 0.4, 3.9, 3.9
RADIUS = 0.05
WATER = WaterProperties()
NO_DRAG = dataclasses.replace(WATER, transverse_drag_coefficient=0.0, axial_drag_coefficient=0.0)
NO_ADDED_MASS = dataclasses.replace(WATER, transverse_added_mass_coefficient=0.0)
ZERO = np.zeros(3)


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    """The paper's arm as test_arm.py tests it: link lengths L1, L2, L3 on the body at MOUNT."""
    return ArmModel.from_urdf(default_urdf_path(), MOUNT)


def random_states(arm: ArmModel, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [
        (rng.uniform(arm.limits.lower, arm.limits.upper), rng.uniform(-2, 2, 3), rng.uniform(-5, 5, 3))
        for _ in range(n)
    ]


def transverse_added_mass(length: float) -> float:
    return WATER.density * math.pi * RADIUS**2 * length


def test_still_base_static_arm_neutral_buoyancy_gives_zero_torque(arm: ArmModel) -> None:
    tilted = BaseMotion(rotation=rotation_matrix(0.06, 0.04, -0.06))
    for q, _, _ in random_states(arm, 20, seed=1):
        for base in (BaseMotion.still(), tilted):
            np.testing.assert_allclose(inverse_dynamics(arm, q, ZERO, ZERO, base), ZERO, atol=1e-9)


def test_dry_static_torques_are_the_hand_derived_gravity_torques(arm: ArmModel) -> None:
    g = STANDARD_GRAVITY
    for q1, q2, q3 in [(0.3, 0.4, -0.7), (-2.0, 1.2, 0.5), (1.0, -0.6, 2.0)]:
        tau = inverse_dynamics(arm, [q1, q2, q3], ZERO, ZERO, BaseMotion.still(), None)
        # Torques holding the links up against their weight (q2, q3 positive up).
        tau3 = g * M3 * L3 / 2 * math.cos(q2 + q3)
        tau2 = g * M2 * L2 / 2 * math.cos(q2) + g * M3 * (L2 * math.cos(q2) + L3 / 2 * math.cos(q2 + q3))
        np.testing.assert_allclose(tau, [0.0, tau2, tau3], atol=1e-9)


def test_waist_acceleration_of_the_stretched_arm(arm: ArmModel) -> None:
    # About the vertical waist axis, parallel-axis theorem; link 1 turns about its own axis.
    izz = 5e-4 + (8.4e-2 + M2 * (L2 / 2) ** 2) + (8.4e-2 + M3 * (L2 + L3 / 2) ** 2)
    for qdd1 in (1.0, -3.5):
        tau = inverse_dynamics(arm, ZERO, ZERO, [qdd1, 0.0, 0.0], BaseMotion.still(), None)
        assert tau[0] == pytest.approx(izz * qdd1, abs=1e-12)


def test_base_linear_acceleration_is_gravity_changed_by_minus_it(arm: ArmModel) -> None:
    acceleration = np.array([0.3, -0.2, 1.5])
    rotation = rotation_matrix(0.06, 0.04, -0.06)
    g = np.array([0.0, 0.0, -STANDARD_GRAVITY])
    for q, qd, qdd in random_states(arm, 10, seed=2):
        moving = BaseMotion(
            rotation=rotation, linear_velocity=np.array([0.1, 0.2, -0.1]), linear_acceleration=acceleration
        )
        resting = BaseMotion(rotation=rotation)
        np.testing.assert_allclose(
            inverse_dynamics(arm, q, qd, qdd, moving, None),
            inverse_dynamics(arm, q, qd, qdd, resting, None, gravity=g - acceleration),
            atol=1e-9,
        )


def test_base_rotation_matches_the_equivalent_waist_motion(arm: ArmModel) -> None:
    # With O at C, a yaw of the base about its vertical axis moves the arm exactly as the waist would.
    mounted_at_c = ArmModel.from_urdf(default_urdf_path(), ZERO)
    base = BaseMotion(
        angular_velocity=np.array([0.0, 0.0, 0.7]), angular_acceleration=np.array([0.0, 0.0, 1.3])
    )
    for q, qd, qdd in random_states(mounted_at_c, 10, seed=3):
        on_base = inverse_dynamics(mounted_at_c, q, qd, qdd, base, None)
        as_waist = inverse_dynamics(
            mounted_at_c, q, qd + np.array([0.7, 0, 0]), qdd + np.array([1.3, 0, 0]), BaseMotion.still(), None
        )
        np.testing.assert_allclose(on_base, as_waist, atol=1e-9)


def test_dry_equals_water_without_any_water_term(arm: ArmModel) -> None:
    inert = WaterProperties(
        transverse_drag_coefficient=0.0,
        axial_drag_coefficient=0.0,
        transverse_added_mass_coefficient=0.0,
        axial_added_mass_coefficient=0.0,
        buoyancy=False,
    )
    base = BaseMotion(
        rotation=rotation_matrix(0.05, -0.1, 0.02),
        angular_velocity=np.array([0.1, -0.2, 0.3]),
        angular_acceleration=np.array([0.5, 0.1, -0.4]),
        linear_velocity=np.array([0.1, 0.0, 0.05]),
        linear_acceleration=np.array([0.2, -0.1, 0.3]),
    )
    for q, qd, qdd in random_states(arm, 5, seed=4):
        np.testing.assert_allclose(
            inverse_dynamics(arm, q, qd, qdd, base, inert),
            inverse_dynamics(arm, q, qd, qdd, base, None),
            atol=1e-10,
        )


def test_drag_dissipates(arm: ArmModel) -> None:
    still = BaseMotion.still()
    for q, qd, qdd in random_states(arm, 200, seed=5):
        tau_drag = inverse_dynamics(arm, q, qd, qdd, still, WATER) - inverse_dynamics(
            arm, q, qd, qdd, still, NO_DRAG
        )
        assert float(tau_drag @ qd) >= 0.0
        assert float(tau_drag @ qd) > 0.0 or np.allclose(qd, 0.0)


def test_no_nan_at_rest_and_no_drag_at_rest(arm: ArmModel) -> None:
    q = np.array([0.2, 0.3, -0.4])
    tau = inverse_dynamics(arm, q, ZERO, [1.0, -1.0, 2.0], BaseMotion.still(), WATER)
    assert np.all(np.isfinite(tau))
    np.testing.assert_allclose(
        tau, inverse_dynamics(arm, q, ZERO, [1.0, -1.0, 2.0], BaseMotion.still(), NO_DRAG), atol=1e-12
    )


def test_drag_of_the_forearm_turning_about_the_elbow(arm: ArmModel) -> None:
    # Transverse speed w s at distance s from the elbow: moment = int 1/2 rho Cd 2r w|w| s^3 ds.
    for w in (0.8, -1.7):
        qd = np.array([0.0, 0.0, w])
        tau_drag = inverse_dynamics(arm, ZERO, qd, ZERO, BaseMotion.still(), WATER) - inverse_dynamics(
            arm, ZERO, qd, ZERO, BaseMotion.still(), NO_DRAG
        )
        expected = (
            0.5 * WATER.density * WATER.transverse_drag_coefficient * 2 * RADIUS * w * abs(w) * L3**4 / 4
        )
        assert tau_drag[2] == pytest.approx(expected, rel=1e-12)


def test_added_inertia_of_the_forearm_turning_about_the_elbow(arm: ArmModel) -> None:
    # Strip theory: added inertia about the elbow m_a (L^2/12 + (L/2)^2) = m_a L^2 / 3.
    qdd = np.array([0.0, 0.0, 2.5])
    extra = inverse_dynamics(arm, ZERO, ZERO, qdd, BaseMotion.still(), WATER) - inverse_dynamics(
        arm, ZERO, ZERO, qdd, BaseMotion.still(), NO_ADDED_MASS
    )
    assert extra[2] == pytest.approx(transverse_added_mass(L3) * L3**2 / 3 * qdd[2], rel=1e-12)
    # Rigid part alone for comparison: I = 8.4e-2 + m3 (L/2)^2 about the elbow.
    rigid = inverse_dynamics(arm, ZERO, ZERO, qdd, BaseMotion.still(), NO_ADDED_MASS)
    assert rigid[2] == pytest.approx((8.4e-2 + M3 * (L3 / 2) ** 2) * qdd[2], rel=1e-12)


def test_added_inertia_of_the_stretched_arm_about_the_waist(arm: ArmModel) -> None:
    m_a = transverse_added_mass(L2)
    expected = m_a * (L2**2 / 12 + (L2 / 2) ** 2) + m_a * (L3**2 / 12 + (L2 + L3 / 2) ** 2)  # link 1: none
    qdd = np.array([1.5, 0.0, 0.0])
    extra = inverse_dynamics(arm, ZERO, ZERO, qdd, BaseMotion.still(), WATER) - inverse_dynamics(
        arm, ZERO, ZERO, qdd, BaseMotion.still(), NO_ADDED_MASS
    )
    assert extra[0] == pytest.approx(expected * qdd[0], rel=1e-12)


def test_added_mass_opposes_base_acceleration_relative_to_the_water(arm: ArmModel) -> None:
    # Arm stretched forward, vehicle accelerating sideways (+X): the water resists the links' sideways
    # acceleration; the waist must push the arm with the added mass's moment about its axis.
    a = 0.4
    base = BaseMotion(linear_acceleration=np.array([a, 0.0, 0.0]))
    extra = inverse_dynamics(arm, ZERO, ZERO, ZERO, base, WATER) - inverse_dynamics(
        arm, ZERO, ZERO, ZERO, base, NO_ADDED_MASS
    )
    m_a = transverse_added_mass(L2)
    # Sideways force m_a a on links 2 and 3 at lever arms L2/2 and L2 + L3/2 (+Y): moment about +Z is -y F.
    expected = -(m_a * a * (L2 / 2) + m_a * a * (L2 + L3 / 2))
    assert extra[0] == pytest.approx(expected, rel=1e-12)


def test_base_motion_validates_rotation() -> None:
    with pytest.raises(ValueError):
        BaseMotion(rotation=2.0 * np.eye(3))


def test_added_mass_torques_follow_lagrange_on_the_fluid_kinetic_energy(arm: ArmModel) -> None:
    # Kirchhoff's force -(M a + v x* M v) is what Lagrange's equations give for the fluid's kinetic energy
    # T = 1/2 sum v_i^T M_A,i v_i; checked by finite differences of T on a still base.
    fa = floating_arm(arm)
    M = fa.added_mass(WATER)
    ids = fa.links.joint_ids
    idx_q, idx_v = fa.idx_q, fa.idx_v

    def kinetic(q: np.ndarray, qd: np.ndarray) -> float:
        q_full, v_full = pin.neutral(fa.model), np.zeros(fa.model.nv)
        q_full[idx_q], v_full[idx_v] = q, qd
        pin.forwardKinematics(fa.model, fa.data, q_full, v_full)
        return 0.5 * sum(float(fa.data.v[j].vector @ M[i] @ fa.data.v[j].vector) for i, j in enumerate(ids))

    def momentum(q: np.ndarray, qd: np.ndarray) -> np.ndarray:  # dT/dqd, exact for a quadratic form
        h = 1e-3
        return np.array([(kinetic(q, qd + h * e) - kinetic(q, qd - h * e)) / (2 * h) for e in np.eye(3)])

    dt, h = 1e-4, 1e-6
    no_drag_am = dataclasses.replace(NO_DRAG, transverse_added_mass_coefficient=0.0)
    for q, qd, qdd in random_states(arm, 3, seed=9):
        dpdt = (
            momentum(q + qd * dt + qdd * dt**2 / 2, qd + qdd * dt)
            - momentum(q - qd * dt + qdd * dt**2 / 2, qd - qdd * dt)
        ) / (2 * dt)
        dTdq = np.array([(kinetic(q + h * e, qd) - kinetic(q - h * e, qd)) / (2 * h) for e in np.eye(3)])
        tau_am = inverse_dynamics(arm, q, qd, qdd, BaseMotion.still(), NO_DRAG) - inverse_dynamics(
            arm, q, qd, qdd, BaseMotion.still(), no_drag_am
        )
        np.testing.assert_allclose(tau_am, dpdt - dTdq, rtol=1e-5, atol=1e-6)
