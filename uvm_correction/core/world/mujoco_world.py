"""The vehicle and the arm in MuJoCo: joint torques in, poses and the vehicle's motion out.

Frames and conventions (the package's, :mod:`uvm_correction.core.rotation`)
    world: z up, the vehicle's centre C at the origin at ``reset`` (right-handed; in
    REP 103 / 105 terms ENU when x is east). body ``X*Y*Z*``: fixed at C (the vehicle's
    centre of gravity), right-forward-up, the frame the arm's mount and the package's FK
    are written in. Rotations ``R`` map body to world. Velocities: ``v`` [m/s] and ``w``
    [rad/s] in the body frame (as an IMU and a DVL report them). Joint vectors in the arm
    description's joint order (base to tip), radians. SI units throughout.

Vehicles
    ``prescribed``: before each step the vehicle body is put on the state last given to
    :meth:`MujocoWorld.set_vehicle_state` and the generalised force on its free joint is
    chosen so that its acceleration is the given (or finite-differenced) one: the arm feels
    the base's motion, the base does not feel the arm. ``free``: the vehicle is a free body
    under Fossen's terms, buoyancy, thrusters and station keeping
    (:mod:`uvm_correction.core.world.vehicle_forces`), in the sea's current and waves
    (:mod:`uvm_correction.core.world.sea`); the arm moves it through the engine.

The links' drag is MuJoCo's ellipsoid fluid model on the velocity relative to the water at
C (``option.wind``, uniform over the arm); MuJoCo has neither buoyancy nor the added-mass
inertia, see :mod:`uvm_correction.core.world.model` and docs/world.md for what is added.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.arm.dynamics import BaseMotion
from uvm_correction.core.arm.serial_arm import SerialArm
from uvm_correction.core.world.config import WorldConfig
from uvm_correction.core.world.model import BuiltModel, build_model
from uvm_correction.core.world.sea import Sea
from uvm_correction.core.world.vehicle_forces import FossenTerms, StationKeeper, ThrusterSet

FloatArray = NDArray[np.float64]

BASE = slice(0, 6)
"""The vehicle's free joint in qvel: linear velocity (world frame), angular velocity (body frame)."""


def _vector(name: str, value: ArrayLike, size: int) -> FloatArray:
    array = np.asarray(value, dtype=float).reshape(-1)
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: expected {size} finite values, got {np.asarray(value).tolist()}")
    return array


def _rotation(name: str, value: ArrayLike) -> FloatArray:
    rotation = np.asarray(value, dtype=float)
    if rotation.shape != (3, 3) or not np.all(np.isfinite(rotation)):
        raise ValueError(f"{name}: expected a finite 3x3 rotation matrix")
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6) or np.linalg.det(rotation) < 0.0:
        raise ValueError(f"{name}: not a rotation matrix (R^T R != I or det R < 0)")
    return rotation


class _Views:
    """The engine's arrays the step touches, looked up once (each attribute access makes a new view)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, vehicle: int) -> None:
        self.qpos: FloatArray = data.qpos
        self.qvel: FloatArray = data.qvel
        self.qfrc_applied: FloatArray = data.qfrc_applied
        self.xfrc_vehicle: FloatArray = data.xfrc_applied[vehicle]
        self.wind: FloatArray = model.opt.wind


class MujocoWorld:
    """One world of :class:`WorldConfig` (see the module text); :meth:`reset` before stepping."""

    def __init__(self, config: WorldConfig) -> None:
        self.config = config
        self.built: BuiltModel = build_model(config)
        self.model = self.built.model
        self.data = mujoco.MjData(self.model)
        self.joint_names: tuple[str, ...] = self.built.chain.joint_names
        self.dof = len(self.joint_names)
        self._qpos = self.built.qpos_index
        self._dof = self.built.dof_index
        self._vehicle = self.built.vehicle_body
        self._tip = self.built.tip_body
        self.free = config.vehicle == "free"
        self._keeping = config.station_keeping.enabled
        self.sea = Sea(config.sea, config.gravity)
        vehicle = config.vehicle_model
        residual = self.built.translational_added_mass - self.built.built_in_added_mass
        self.fossen = FossenTerms(
            vehicle,
            config.water_density,
            config.gravity,
            residual,
            fluid=config.fluid_forces and config.water_density > 0.0,
            neutral=config.neutral_vehicle,
        )
        self.thrusters = ThrusterSet(vehicle)
        self.keeper = StationKeeper(config.station_keeping, vehicle, config.timestep)
        self._fresh = False
        self._rotation_flat = np.zeros(9)
        self._base_rotation = np.zeros(9)
        self._base_unit = np.eye(6, self.model.nv)  # the free joint's unit forces, solved each step
        self._base_columns = np.zeros((6, self.model.nv))
        self._base_block = np.zeros((6, 6))  # S, then its Cholesky factor (mju_cholFactor in place)
        self._base_force = np.zeros(6)
        self._free_acceleration = np.zeros(self.model.nv)
        self._rate = 1.0 / config.timestep
        self._views = _Views(self.model, self.data, self._vehicle)
        self._acceleration_world = np.zeros(3)
        self._prescribed: tuple[FloatArray, ...] | None = None
        self._last_set: tuple[float, FloatArray, FloatArray] | None = None
        self._saturated_since: float | None = None
        self.water_velocity = np.zeros(3)
        self.reset(np.zeros(self.dof))

    # ---------------------------------------------------------------- state
    @property
    def time(self) -> float:
        """[s] since :meth:`reset`."""
        return float(self.data.time)

    def reset(self, q0: ArrayLike) -> None:
        """Arm at rest at ``q0``, vehicle at rest at the origin (or its set pose), time 0."""
        q = _vector("q0", q0, self.dof)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._qpos] = q
        keeping = self.config.station_keeping
        if keeping.set_position is not None:
            self.data.qpos[0:3] = keeping.set_position
        if keeping.set_rpy is not None:
            quat = np.zeros(4)
            mujoco.mju_euler2Quat(quat, np.array(keeping.set_rpy, dtype=float), "XYZ")
            self.data.qpos[3:7] = quat
        self._acceleration_world = np.zeros(3)
        self._prescribed, self._last_set, self._saturated_since = None, None, None
        mujoco.mj_forward(self.model, self.data)
        self._fresh = True
        position, rotation = self.vehicle_pose()
        self.keeper.hold(position, rotation, self._trim_wrench(rotation))
        if not self.free:
            # Until told otherwise the prescribed vehicle holds still where it starts.
            self._prescribed = (position, np.array(self.data.qpos[3:7]), *(np.zeros(3) for _ in range(4)))

    def _trim_wrench(self, rotation: FloatArray) -> FloatArray:
        """The body wrench the thrusters hold at rest at reset: minus weight, buoyancy and their moments."""
        static = -self.data.qfrc_bias[BASE] + self.data.qfrc_passive[BASE]
        force_body = rotation.T @ static[:3]
        torque_body = static[3:].copy()
        # Buoyancy, and the drag of the steady current on a vehicle holding still in it: the
        # vehicle starts as one that has been holding station (its integrator settled).
        still_in_current = rotation.T @ -self.sea.current
        water = self.fossen.wrench(rotation, still_in_current, np.zeros(3), np.zeros(3), np.zeros(3))
        return np.asarray(-(np.concatenate([force_body, torque_body]) + water))

    def joint_positions(self) -> FloatArray:
        return np.array(self.data.qpos[self._qpos])

    def joint_velocities(self) -> FloatArray:
        return np.array(self.data.qvel[self._dof])

    def _kinematics(self) -> None:
        if not self._fresh:
            mujoco.mj_kinematics(self.model, self.data)
            self._fresh = True

    def vehicle_pose(self) -> tuple[FloatArray, FloatArray]:
        """(position of C [m], R body to world), world frame."""
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, self.data.qpos[3:7])
        return np.array(self.data.qpos[0:3]), rotation.reshape(3, 3)

    def vehicle_twist(self) -> tuple[FloatArray, FloatArray]:
        """(v_body [m/s], w_body [rad/s]) of C."""
        _, rotation = self.vehicle_pose()
        return rotation.T @ self.data.qvel[0:3], np.array(self.data.qvel[3:6])

    def base_motion(self) -> BaseMotion:
        """The vehicle's motion over the next step, as the arm's inverse dynamics takes it.

        Prescribed: the state last given to :meth:`set_vehicle_state` (or placed by the node) with
        its accelerations. Free: the engine's pose and velocities, accelerations zero (the next
        step's are not known before it is taken). What the paper drive's load feedforward uses,
        offline and in ``arm_plant`` alike. Without BaseMotion's checks: the rotation is the unit
        quaternion's (the world's own, or one the caller normalised), the vectors the world's state.
        """
        if self._prescribed is not None and not self.free:
            _, quat, v_world, w, a, dw = self._prescribed
            mujoco.mju_quat2Mat(self._base_rotation, quat)
            return BaseMotion.trusted(self._base_rotation.reshape(3, 3), w, dw, v_world, a)
        _, rotation = self.vehicle_pose()
        velocity, rate = self.data.qvel[0:3], self.data.qvel[3:6]
        return BaseMotion.trusted(rotation, rate, np.zeros(3), velocity, np.zeros(3))

    def vehicle_specific_force_body(self) -> FloatArray:
        """[m/s^2] what an accelerometer at C measures, body frame: ``R^T (a - g)`` over the last step."""
        _, rotation = self.vehicle_pose()
        gravity = np.array([0.0, 0.0, -self.config.gravity])
        return np.asarray(rotation.T @ (self._acceleration_world - gravity))

    def effector_pose_world(self) -> tuple[FloatArray, FloatArray]:
        """(position [m], R tip to world) of ``tip_link``."""
        self._kinematics()
        return np.array(self.data.xpos[self._tip]), np.array(self.data.xmat[self._tip]).reshape(3, 3)

    def effector_pose_body(self) -> tuple[FloatArray, FloatArray]:
        """(position [m], R tip to body) of ``tip_link`` in the body frame: what the package's FK gives."""
        self._kinematics()
        origin = self.data.xpos[self._vehicle]
        rotation = np.array(self.data.xmat[self._vehicle]).reshape(3, 3)
        tip = np.array(self.data.xmat[self._tip]).reshape(3, 3)
        return rotation.T @ (self.data.xpos[self._tip] - origin), rotation.T @ tip

    def fk_gap(self, arm: SerialArm) -> float:
        """[m] |engine's effector - the package's FK| at the current joints (body frame)."""
        engine, _ = self.effector_pose_body()
        own, _ = arm.forward_pose(self.joint_positions())
        return float(np.linalg.norm(engine - own))

    def thrust_saturated_for(self) -> float:
        """[s] how long some thruster has been held at its limit without a break (0 = not now)."""
        return 0.0 if self._saturated_since is None else self.time - self._saturated_since

    def thrust(self) -> FloatArray:
        """[N] each thruster's thrust in the last step."""
        return np.array(self.thrusters.thrust)

    # ---------------------------------------------------------------- inputs
    def set_vehicle_state(
        self,
        position: ArrayLike,
        rotation: ArrayLike,
        velocity: ArrayLike,
        angular_velocity: ArrayLike,
        *,
        acceleration: ArrayLike | None = None,
        angular_acceleration: ArrayLike | None = None,
    ) -> None:
        """The vehicle's state for the next step: C [m] and R (world), v [m/s] and w [rad/s] (body).

        Accelerations (``acceleration`` world frame [m/s^2], ``angular_acceleration`` body frame
        [rad/s^2]) are the finite difference of the velocities given between calls when absent.
        In ``free`` mode this only sets the initial state (the engine moves the vehicle after).
        """
        p = _vector("vehicle position", position, 3)
        r = _rotation("vehicle rotation", rotation)
        v_world = r @ _vector("vehicle velocity", velocity, 3)
        w = _vector("vehicle angular velocity", angular_velocity, 3)
        if acceleration is not None and angular_acceleration is not None:
            a = _vector("vehicle acceleration", acceleration, 3)
            dw = _vector("vehicle angular acceleration", angular_acceleration, 3)
        elif self._last_set is not None and self.time > self._last_set[0]:
            span = self.time - self._last_set[0]
            a, dw = (v_world - self._last_set[1]) / span, (w - self._last_set[2]) / span
        else:
            a, dw = np.zeros(3), np.zeros(3)
        self._last_set = (self.time, v_world, w)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, r.reshape(-1))
        self._prescribed = (p, quat, v_world, w, a, dw)
        self._place_vehicle()

    def _place_vehicle(self) -> None:
        if self._prescribed is None:
            return
        p, quat, v_world, w, _, _ = self._prescribed
        self.data.qpos[0:3], self.data.qpos[3:7] = p, quat
        self.data.qvel[0:3], self.data.qvel[3:6] = v_world, w
        self._fresh = False

    def step(self, joint_torque: ArrayLike) -> None:
        """Advance one timestep with ``joint_torque`` [N m] (or N for a prismatic joint) on the joints."""
        tau = np.asarray(joint_torque, dtype=float).reshape(-1)
        if tau.shape != (self.dof,) or not math.isfinite(float(tau.sum())):  # the cheap check, every step
            tau = _vector("joint_torque", joint_torque, self.dof)  # raises, naming the input
        data = self.data
        qpos, qvel = self._views.qpos, self._views.qvel
        position = qpos[0:3].copy()
        v_world = qvel[0:3].copy()
        water, water_acceleration = self.sea.water_motion(position, data.time)
        self.water_velocity = water
        self._views.wind[:] = water
        applied = self._views.qfrc_applied
        applied[:] = 0.0
        applied[self._dof] = tau
        if self.free:
            mujoco.mju_quat2Mat(self._rotation_flat, qpos[3:7])
            rotation = self._rotation_flat.reshape(3, 3).copy()
            self._vehicle_wrench(position, rotation, v_world, water, water_acceleration)
            mujoco.mj_step(self.model, data)
        else:  # the vehicle's wrench is not needed: the base's acceleration is prescribed
            self._views.xfrc_vehicle[:] = 0.0
            self._place_vehicle()
            mujoco.mj_step1(self.model, data)
            self._prescribe_base_acceleration()
            mujoco.mj_step2(self.model, data)
        self._acceleration_world = (qvel[0:3] - v_world) * self._rate
        self._fresh = False

    def _vehicle_wrench(
        self,
        position: FloatArray,
        rotation: FloatArray,
        v_world: FloatArray,
        water: FloatArray,
        water_acceleration: FloatArray,
    ) -> None:
        w_body = self._views.qvel[3:6].copy()
        to_body = rotation.T
        v_relative = to_body @ (v_world - water)
        a_relative = to_body @ (self._acceleration_world - water_acceleration)
        wrench = self.fossen.wrench(rotation, v_relative, w_body, a_relative, to_body @ water_acceleration)
        if self._keeping:
            wanted = self.keeper.wrench(position, rotation, to_body @ v_world, w_body)
            thrust, clipped = self.thrusters.apply(wanted)
            wrench = wrench + thrust
            if clipped and self._saturated_since is None:
                self._saturated_since = self.time
            elif not clipped:
                self._saturated_since = None
        applied = self._views.xfrc_vehicle
        applied[0:3] = rotation @ wrench[:3]
        applied[3:6] = rotation @ wrench[3:]

    def _prescribe_base_acceleration(self) -> None:
        """Set the free joint's generalised force so that its acceleration is the prescribed one.

        The acceleration is linear in the applied force: ``qacc = M^-1 (f0 + [d; 0])`` with
        ``f0`` the passive, bias and joint forces, so ``d = S^-1 (a* - qacc0_base)`` with ``S``
        the base block of ``M^-1`` (contacts are off; an active joint limit adds to ``f0``
        after this, which the base then feels for one step).
        """
        if self._prescribed is None:
            return
        _, _, _, _, a, dw = self._prescribed
        model, data = self.model, self.data
        force = data.qfrc_passive - data.qfrc_bias + data.qfrc_applied
        free_acc = self._free_acceleration
        mujoco.mj_solveM(model, data, free_acc.reshape(1, -1), force.reshape(1, -1))
        columns = self._base_columns
        mujoco.mj_solveM(model, data, columns, self._base_unit)
        # S is a block of M^-1, symmetric positive definite: MuJoCo's own small Cholesky solve
        # (a numpy solve's call overhead was a tenth of the prescribed step).
        block = self._base_block
        block[:] = columns[:, BASE]
        mujoco.mju_cholFactor(block, 0.0)
        wanted = np.concatenate([a, dw]) - free_acc[BASE]
        mujoco.mju_cholSolve(self._base_force, block, wanted)
        data.qfrc_applied[BASE] = self._base_force
