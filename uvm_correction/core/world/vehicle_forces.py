"""The free vehicle's external wrench: Fossen's water terms, restoring forces, thrusters, station keeping.

Fossen's model ``M dv/dt + C(v) v + D(v_r) v_r + g(eta) = tau`` is split between the engine
and this module:

* rigid-body mass, inertia and their Coriolis terms: the engine's (the vehicle is a free
  body; the arm on it is part of the same multibody, so the coupling is the engine's too);
* added mass: the rotational part and the smallest translational part are in the body's
  inertia (exact, implicit); the rest of each translational axis is applied here as
  ``-dM (dv_r/dt)`` with the relative acceleration of the last step (explicit; stable
  because the rest is below the body's mass, see docs/world.md);
* damping ``D_l v_r + D_q |v_r| v_r`` per motion on the velocity relative to the water at C;
* the water's acceleration: Froude-Krylov and added-mass force ``(rho V + M_A) a_water``;
* restoring: weight by the engine's gravity, buoyancy ``rho g V`` up at the centre of buoyancy;
* thrusters: each clipped to its range, from a least-squares allocation of the wrench asked
  by the station keeping (:class:`StationKeeper`).

Everything here is in the body frame ``X*Y*Z*`` unless a name says ``world``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from uvm_correction.core.world.config import StationKeeping, VehicleModel, body_axes

FloatArray = NDArray[np.float64]


def skew(v: FloatArray) -> FloatArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a x b`` of two 3-vectors (np.cross costs ten times more on one pair)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def rotation_log(rotation: FloatArray) -> FloatArray:
    """The rotation vector (axis times angle) of ``rotation`` (angles below pi)."""
    cosine = min(1.0, max(-1.0, 0.5 * (rotation[0, 0] + rotation[1, 1] + rotation[2, 2] - 1.0)))
    angle = math.acos(cosine)
    vee = np.array(
        [rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]]
    )
    if angle < 1e-9:
        return 0.5 * vee
    return (angle / (2.0 * math.sin(angle))) * vee


class ThrusterSet:
    """Allocation of a body wrench to the thrusters, each clipped to its range."""

    def __init__(self, vehicle: VehicleModel) -> None:
        count = len(vehicle.thrusters)
        self.matrix = np.zeros((6, count))
        for i, thruster in enumerate(vehicle.thrusters):
            direction = np.array(thruster.direction, dtype=float)
            self.matrix[:3, i] = direction
            self.matrix[3:, i] = cross(np.array(thruster.position, dtype=float), direction)
        self.allocation = np.linalg.pinv(self.matrix) if count else np.zeros((0, 6))
        self.upper = np.array([t.forward_limit for t in vehicle.thrusters])
        self.lower = -np.array([t.reverse_limit for t in vehicle.thrusters])
        self.thrust = np.zeros(count)

    def apply(self, wanted: FloatArray) -> tuple[FloatArray, bool]:
        """(the wrench the clipped thrusts give, whether any thrust was clipped)."""
        if self.matrix.shape[1] == 0:
            return np.zeros(6), bool(np.any(wanted != 0.0))
        thrust = self.allocation @ wanted
        clipped = np.minimum(np.maximum(thrust, self.lower), self.upper)
        self.thrust = clipped
        return self.matrix @ clipped, bool((clipped != thrust).any())


class StationKeeper:
    """A PID per motion on the pose error (see :class:`StationKeeping` for the gains)."""

    def __init__(self, settings: StationKeeping, vehicle: VehicleModel, timestep: float) -> None:
        self.settings = settings
        self.timestep = timestep
        rigid = np.zeros(6)
        rigid[:3] = vehicle.mass
        rigid[[4, 3, 5]] = vehicle.inertia
        inertia = rigid + body_axes(vehicle.added_mass)
        omega = np.array([settings.position_bandwidth] * 3 + [settings.attitude_bandwidth] * 3)
        self.kp = inertia * omega**2
        self.kd = np.maximum(2.0 * inertia * omega - body_axes(vehicle.linear_damping), 0.0)
        self.ki = self.kp * omega / settings.integral_ratio
        self.set_position = np.zeros(3)
        self.set_rotation = np.eye(3)
        self.integral = np.zeros(6)

    def hold(self, position: FloatArray, rotation: FloatArray, trim_wrench: FloatArray) -> None:
        """Hold this pose from now on, the integral preset to ``trim_wrench`` (body frame)."""
        self.set_position = np.array(position, dtype=float)
        self.set_rotation = np.array(rotation, dtype=float)
        # the integral term enters as -Ki * integral: preset so that it gives +trim at once
        self.integral = -np.divide(trim_wrench, self.ki, out=np.zeros(6), where=self.ki > 0.0)

    def wrench(
        self, position: FloatArray, rotation: FloatArray, v_body: FloatArray, w_body: FloatArray
    ) -> FloatArray:
        """The body wrench asked: ``-Kp e - Kd e' - Ki int e`` (e in the body frame)."""
        error = np.empty(6)
        error[:3] = rotation.T @ (position - self.set_position)
        error[3:] = rotation_log(self.set_rotation.T @ rotation)
        rate = np.concatenate([v_body, w_body])
        self.integral += error * self.timestep
        return np.asarray(-self.kp * error - self.kd * rate - self.ki * self.integral)


class FossenTerms:
    """The water's and the restoring wrench on the vehicle (body frame, at C)."""

    def __init__(
        self,
        vehicle: VehicleModel,
        density: float,
        gravity: float,
        residual_added_mass: FloatArray,
        *,
        fluid: bool,
        neutral: bool,
    ) -> None:
        self.linear = body_axes(vehicle.linear_damping) if fluid else np.zeros(6)
        self.quadratic = body_axes(vehicle.quadratic_damping) if fluid else np.zeros(6)
        self.residual = np.array(residual_added_mass, dtype=float) if fluid else np.zeros(3)
        added = body_axes(vehicle.added_mass)[:3] if fluid else np.zeros(3)
        # The residual's share of the water's acceleration is in -residual (a - a_water) already.
        self.water_inertia = density * vehicle.volume + added - self.residual if fluid else np.zeros(3)
        displaced = vehicle.mass if neutral else density * vehicle.volume
        self.buoyancy = displaced * gravity
        self.centre_of_buoyancy = np.array(vehicle.centre_of_buoyancy, dtype=float)

    def wrench(
        self,
        rotation: FloatArray,
        v_relative: FloatArray,
        w_body: FloatArray,
        a_relative: FloatArray,
        a_water_body: FloatArray,
    ) -> FloatArray:
        """Damping, the residual added mass, the water's acceleration force and buoyancy (body frame)."""
        twist = np.concatenate((v_relative, w_body))
        out = -(self.linear + self.quadratic * np.abs(twist)) * twist
        out[:3] += -self.residual * a_relative + self.water_inertia * a_water_body
        up_body = rotation.T @ np.array([0.0, 0.0, self.buoyancy])
        out[:3] += up_body
        out[3:] += cross(self.centre_of_buoyancy, up_body)
        return np.asarray(out)
