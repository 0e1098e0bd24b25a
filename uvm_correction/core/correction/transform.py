"""The correction of eq. (2): the world target re-expressed in the moving body frame.

``P* = R^T (P - Pc)``: P is the desired effector point in the world frame, Pc
the measured offset of the vehicle centre C, R the measured body-to-world
rotation of eq. (4) (see :mod:`uvm_correction.core.rotation`). P* has its
origin at C and body axes. Inputs broadcast: one sample (shapes (3,), (3,),
(3, 3)) or a time series ((N, 3), (N, 3), (N, 3, 3)).

In pose mode the tool's world orientation ``R_target`` is corrected the same
way, ``R* = R^T R_target`` (:func:`correct_orientation`, on quaternions
(x, y, z, w)), so that the tool keeps its orientation in the world while the
vehicle turns.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.rotation import canonical_quaternion, quaternion_multiply


def correct(target_world: ArrayLike, vehicle_position: ArrayLike, rotation: ArrayLike) -> NDArray[np.float64]:
    """Body-frame target ``R^T (P - Pc)`` [m]."""
    offset = np.asarray(target_world, dtype=float) - np.asarray(vehicle_position, dtype=float)
    r = np.asarray(rotation, dtype=float)
    if r.ndim == 2 and offset.ndim == 1:  # one sample, the node's case: a plain product is cheapest
        corrected: NDArray[np.float64] = offset @ r
        return corrected
    return np.einsum("...ji,...j->...i", r, offset)


def uncorrect(
    target_body: ArrayLike, vehicle_position: ArrayLike, rotation: ArrayLike
) -> NDArray[np.float64]:
    """World point ``Pc + R P*`` [m]: the inverse of :func:`correct`."""
    rotated = np.einsum(
        "...ij,...j->...i", np.asarray(rotation, dtype=float), np.asarray(target_body, dtype=float)
    )
    return np.asarray(vehicle_position, dtype=float) + rotated


def correct_orientation(vehicle_quaternion: ArrayLike, target_quaternion: ArrayLike) -> NDArray[np.float64]:
    """Body-frame tool orientation ``q_R^-1 q_target`` (x, y, z, w), w >= 0: ``R^T R_target``."""
    x, y, z, w = np.asarray(vehicle_quaternion, dtype=float)
    return canonical_quaternion(quaternion_multiply([-x, -y, -z, w], target_quaternion))
