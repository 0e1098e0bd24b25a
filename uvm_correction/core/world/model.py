"""The engine's model: the arm's URDF read by MuJoCo's own parser, mounted on a vehicle body.

Built with :class:`mujoco.MjSpec`:

* the URDF, with ``<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>`` added
  so that fixed links (the tool point) stay bodies and absent meshes of visuals do not matter;
* every joint that the package does not control (jaws, mimic fingers, zero-range dummies,
  joints above ``base_link`` or beyond ``tip_link``) locked where the package locks it (0
  clipped to its range, :mod:`uvm_correction.core.arm.description`): the joint is removed and
  its child placed at that value; mimic constraints go with it;
* the URDF's root attached under a free ``vehicle`` body at ``root_in_body`` (the mount pose
  times the fixed root-to-``base_link`` transform, as the package's own FK uses), names
  prefixed ``arm/``;
* contacts off (nothing here touches anything); the links' geoms use MuJoCo's ellipsoid fluid
  model, the vehicle's hull geom carries zero fluid coefficients (the vehicle's water forces
  are Fossen's, :mod:`uvm_correction.core.world.vehicle_forces`);
* the arm's buoyancy as MuJoCo's ``gravcomp`` (displaced mass over mass, at each link's centre
  of mass); the drive's reflected inertia and damping as joint ``armature`` and ``damping``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from uvm_correction.core.arm.description import LoadedChain, load_chain, read_joints
from uvm_correction.core.world.config import WorldConfig, body_axes

FloatArray = NDArray[np.float64]

PREFIX = "arm/"
VEHICLE = "vehicle"
NO_FLUID = (0.0, 0.0, 0.0, 0.0, 0.0)
LINK_FLUID = (0.5, 0.25, 1.5, 1.0, 1.0)
"""MuJoCo's default ellipsoid coefficients: blunt drag, slender drag, angular drag, Kutta, Magnus."""


@dataclass(frozen=True)
class BuiltModel:
    """The compiled model and where the arm's parts sit in it."""

    model: mujoco.MjModel
    chain: LoadedChain
    vehicle_body: int
    tip_body: int
    arm_bodies: tuple[int, ...]
    qpos_index: NDArray[np.intp]
    """qpos address of each controlled joint, in the chain's joint order."""
    dof_index: NDArray[np.intp]
    """qvel / qfrc address of each controlled joint."""
    rigid_mass: float
    """[kg] the vehicle's rigid-body mass (the model's body mass also carries added mass)."""
    translational_added_mass: FloatArray
    """(3,) [kg] per body axis, the whole added mass of each axis."""
    built_in_added_mass: float
    """[kg] the part of it put into the body's mass (the same on every axis)."""


def _urdf_text(chain: LoadedChain, config: WorldConfig) -> str:
    """The URDF with MuJoCo's compiler options, after the package's own checks of the links."""
    where = f"urdf {str(config.arm.urdf)!r}"
    root = ET.parse(config.arm.urdf).getroot()
    joints = read_joints(root)
    links = {link.get("name", ""): link for link in root.findall("link")}
    for name in chain.joint_names:
        child = joints[name].child
        inertial = links[child].find("inertial")
        mass = None if inertial is None else inertial.find("mass")
        value = 0.0 if mass is None else float(mass.get("value", "0"))
        if not value > 0.0:
            raise ValueError(
                f"{where}: link {child!r} (moved by joint {name!r}) has no inertia "
                "(no <inertial> with a mass > 0): the engine cannot move a massless link"
            )
    for element in root.findall("mujoco"):
        root.remove(element)
    extra = ET.SubElement(root, "mujoco")
    ET.SubElement(extra, "compiler", {"fusestatic": "false", "discardvisual": "true"})
    return ET.tostring(root, encoding="unicode")


def _lock_value(kind: mujoco.mjtJoint, lower: float, upper: float, limited: bool) -> float:
    if not limited or kind not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
        return 0.0
    return min(max(0.0, lower), upper)


def _lock_uncontrolled(arm: mujoco.MjSpec, controlled: tuple[str, ...]) -> None:
    """Remove every joint not controlled, its child body placed at the locked value."""
    for equality in list(arm.equalities):
        arm.delete(equality)
    for joint in list(arm.joints):
        if joint.name in controlled:
            continue
        value = _lock_value(joint.type, float(joint.range[0]), float(joint.range[1]), bool(joint.limited))
        body = joint.parent
        if value != 0.0:
            axis = np.array(joint.axis, dtype=float)
            axis /= np.linalg.norm(axis)
            if joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
                rotation = np.zeros(9)
                mujoco.mju_quat2Mat(rotation, np.array(body.quat, dtype=float))
                body.pos = np.array(body.pos) + rotation.reshape(3, 3) @ (axis * value)
            else:
                turn = np.zeros(4)
                mujoco.mju_axisAngle2Quat(turn, axis, value)
                quat = np.zeros(4)
                mujoco.mju_mulQuat(quat, np.array(body.quat, dtype=float), turn)
                body.quat = quat
        arm.delete(joint)


def _vehicle_inertia(config: WorldConfig) -> tuple[float, FloatArray, FloatArray, float]:
    """(body mass, body inertia (3,), added mass per body axis (3,), added mass inside the body mass)."""
    vehicle = config.vehicle_model
    rigid = np.zeros(6)
    rigid[:3] = vehicle.mass
    rigid[[4, 3, 5]] = vehicle.inertia  # roll about Y*, pitch about X*, yaw about Z*
    added = body_axes(vehicle.added_mass) if config.fluid_forces and config.water_density > 0 else np.zeros(6)
    # Added mass differs per axis, a body's mass in the engine does not: the smallest of the three
    # goes into the mass (implicit, exact), the rest is applied as a force (vehicle_forces).
    built_in = float(np.min(added[:3]))
    inertia = rigid[3:] + added[3:]
    return vehicle.mass + built_in, inertia, added[:3], built_in


def _check_mount(chain: LoadedChain, config: WorldConfig) -> None:
    base = np.array(config.arm.mount_position, dtype=float)
    half = 0.5 * np.array(config.vehicle_model.hull_size, dtype=float)
    if np.all(np.abs(base) < half):
        raise ValueError(
            f"mount_position {list(config.arm.mount_position)} m puts the arm's base inside the vehicle's "
            f"hull (a box of {list(config.vehicle_model.hull_size)} m centred on C): mount it outside"
        )


def build_model(config: WorldConfig) -> BuiltModel:
    """Compile the world of ``config`` (ValueError naming the input when it cannot be built)."""
    chain = load_chain(config.arm)
    _check_mount(chain, config)
    text = _urdf_text(chain, config)
    try:
        arm = mujoco.MjSpec.from_string(text)
    except Exception as error:  # MuJoCo raises its own ValueError / mujoco.FatalError kinds
        raise ValueError(f"urdf {str(config.arm.urdf)!r}: MuJoCo cannot load it: {error}") from None
    _lock_uncontrolled(arm, chain.joint_names)
    for geom in arm.geoms:
        geom.contype, geom.conaffinity = 0, 0
        geom.fluid_ellipsoid = 1.0
        geom.fluid_coefs = LINK_FLUID if config.fluid_forces else NO_FLUID
    for body in arm.bodies:
        if body.name != "world":
            body.gravcomp = config.arm_buoyancy if config.water_density > 0.0 else 0.0

    spec = mujoco.MjSpec()
    spec.option.timestep = config.timestep
    spec.option.gravity = (0.0, 0.0, -config.gravity)
    spec.option.density = config.water_density if config.fluid_forces else 0.0
    spec.option.viscosity = config.water_viscosity if config.fluid_forces else 0.0
    rk4 = config.vehicle == "free" and config.integrator == "rk4"
    integrators = mujoco.mjtIntegrator
    spec.option.integrator = integrators.mjINT_RK4 if rk4 else integrators.mjINT_IMPLICITFAST
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    mass, inertia, added, built_in = _vehicle_inertia(config)
    vehicle = spec.worldbody.add_body(name=VEHICLE)
    vehicle.add_freejoint(name=f"{VEHICLE}_free")
    vehicle.explicitinertial = True
    vehicle.mass, vehicle.inertia, vehicle.ipos = mass, inertia, (0.0, 0.0, 0.0)
    # The added mass has no weight: its share of gravity is cancelled.
    vehicle.gravcomp = built_in / mass
    hull = vehicle.add_geom(name=f"{VEHICLE}_hull", type=mujoco.mjtGeom.mjGEOM_BOX)
    hull.size = 0.5 * np.array(config.vehicle_model.hull_size, dtype=float)
    hull.contype, hull.conaffinity, hull.density = 0, 0, 0.0
    hull.fluid_ellipsoid, hull.fluid_coefs = 1.0, NO_FLUID
    frame = vehicle.add_frame()
    frame.pos = np.array(chain.root_in_body.translation, dtype=float)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.array(chain.root_in_body.rotation, dtype=float).reshape(-1))
    frame.quat = quat
    frame.attach_body(arm.worldbody.first_body(), PREFIX, "")
    armature, damping = config.drive.per_joint(len(chain.joint_names))
    for joint in spec.joints:
        if joint.name.startswith(PREFIX) and joint.name[len(PREFIX) :] in chain.joint_names:
            i = chain.joint_names.index(joint.name[len(PREFIX) :])
            joint.armature = float(armature[i])
            joint.damping = np.array([float(damping[i]), 0.0, 0.0])  # per-dof slots; a hinge uses the first
    try:
        model = spec.compile()
    except Exception as error:
        raise ValueError(
            f"urdf {str(config.arm.urdf)!r}: MuJoCo cannot load it (compiling the world): {error}"
        ) from None

    tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PREFIX + chain.tip_link)
    if tip < 0:
        raise ValueError(f"tip_link {chain.tip_link!r}: not a body of the engine's model")
    joint_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, PREFIX + n) for n in chain.joint_names]
    vehicle_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, VEHICLE)
    arm_bodies = tuple(
        i
        for i in range(model.nbody)
        if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i).startswith(PREFIX)
    )
    if not math.isclose(float(model.body_mass[vehicle_id]), mass):
        raise ValueError("vehicle body mass changed at compile time")
    return BuiltModel(
        model=model,
        chain=chain,
        vehicle_body=vehicle_id,
        tip_body=tip,
        arm_bodies=arm_bodies,
        qpos_index=np.array([model.jnt_qposadr[j] for j in joint_ids], dtype=np.intp),
        dof_index=np.array([model.jnt_dofadr[j] for j in joint_ids], dtype=np.intp),
        rigid_mass=config.vehicle_model.mass,
        translational_added_mass=added,
        built_in_added_mass=built_in,
    )
