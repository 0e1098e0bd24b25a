"""Inverse dynamics of the arm on the moving vehicle, in water (paper section 4, "Inverse dynamics").

Rigid body
    A second Pinocchio model puts a free-flyer root (the vehicle, massless, its
    frame the body frame at C) under the arm, whose URDF root is attached at its
    pose in the body frame (``arm.root_in_body``: for the paper's arm, ``arm_base``
    at the mount point O). Any serial arm works (its controlled joints; the others
    are locked in its model); a link without a cylinder gets no water force, and
    one without an inertial no weight. :func:`pinocchio.rnea` is run with the vehicle's attitude,
    velocity and acceleration (:class:`BaseMotion`) as the free-flyer's state and
    gravity in the world frame; the arm's joint torques are ``tau[6:]``. The
    world frame is inertial and the water is at rest in it.

Water (per link, applied through ``rnea``'s external forces ``fext``)
    Each link is the cylinder of its URDF ``<collision>`` (radius r, length L,
    axis e, centre c): here r = 0.05 m, L = 0.05 / 0.5 / 0.5 m.

    Buoyancy
        The paper's links are neutrally buoyant: each displaces its own mass, so
        the buoyancy is ``-m g_vec`` (g_vec: the gravity vector, world frame)
        applied at the centre of buoyancy, the cylinder's centre (equal to the
        centre of mass here). ``WaterProperties.buoyancy = False`` turns it off.

    Added mass and added inertia (``transverse_added_mass_coefficient`` Ca,
    ``axial_added_mass_coefficient`` Ca_ax)
        Strip theory on a circular cylinder: potential flow gives an added mass
        per unit length of ``Ca rho pi r^2`` with ``Ca = 1`` for motion across
        the axis, so ``m_a = Ca rho pi r^2 L`` (4.02 kg for links 2 and 3) across
        the axis and ``Ca_ax rho pi r^2 L`` along it (default ``Ca_ax = 0``: a
        slender section displaces no fluid moving along its axis; the end
        effects are left out, and links join end to end). Integrating the strips
        gives the added inertia ``m_a L^2 / 12`` about transverse axes through
        the centre and none about the own axis (a circular section turning about
        its axis moves no fluid). This 6x6 added-mass matrix M_A (diagonal at
        the centre) acts as Kirchhoff's equations of a body in still ideal fluid
        have it: ``f = -(M_A a + v x* M_A v)`` with v, a the link's spatial
        velocity and acceleration relative to the still water (the water's
        reaction to the link's acceleration, plus the Munk moment). Strip
        theory is crude for link 1 (L/D = 0.5), whose contribution is small.

    Drag (``transverse_drag_coefficient`` Cd, ``axial_drag_coefficient`` Cf)
        Quadratic, integrated along the link by 6-point Gauss-Legendre
        quadrature (the velocity varies along a turning link, so a single
        centre point would miss the drag of a link turning about its end).
        Per unit length, at a point of velocity u relative to the water, split
        into u_t across the axis and u_a along it:
        ``df = -1/2 rho Cd (2 r) |u_t| u_t - 1/2 rho Cf (2 pi r) |u_a| u_a e``.
        Cd = 1.0: circular cylinder in cross flow, subcritical Re ~ 1e4
        (0.1 m/s across 0.1 m), where Cd is 1.0 to 1.2. Cf = 0.005: skin
        friction on the wetted surface, Blasius' laminar flat-plate mean
        ``1.328 / sqrt(Re_L)`` at Re_L ~ 7e4 (0.15 m/s along 0.5 m). The
        friction torque about the own axis is neglected. ``|u| u`` is smooth
        through u = 0: no NaN at rest.

Sign convention
    ``tau`` is the torque the joint actuators must apply (Pinocchio's: the
    torque that produces ``qdd``). The drag part of it,
    ``tau_drag = tau - tau(Cd = Cf = 0)``, satisfies ``tau_drag . qd >= 0`` on a
    still base: the actuators supply the power the water dissipates.
"""

from __future__ import annotations

import math
import weakref
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.arm.serial_arm import SerialArm

FloatArray = NDArray[np.float64]

STANDARD_GRAVITY = 9.81
"""Gravity [m/s^2] for the dry case (``water=None``)."""

DRAG_QUADRATURE_POINTS = 6
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(DRAG_QUADRATURE_POINTS)


@dataclass(frozen=True)
class WaterProperties:
    """Sea water and the links' hydrodynamic coefficients (reasoning in the module docstring)."""

    density: float = 1025.0
    """Sea water [kg/m^3]."""
    gravity: float = 9.81
    """[m/s^2], for the links' weight and buoyancy."""
    transverse_drag_coefficient: float = 1.0
    """Cd of a circular cylinder in cross flow, subcritical Re ~ 1e4; reference area 2 r L."""
    axial_drag_coefficient: float = 0.005
    """Skin-friction Cf along the axis (Blasius at Re_L ~ 7e4); reference area 2 pi r L."""
    transverse_added_mass_coefficient: float = 1.0
    """Ca of a circular cylinder (potential flow): added mass Ca rho pi r^2 L across the axis."""
    axial_added_mass_coefficient: float = 0.0
    """Added mass along the axis, in units of rho pi r^2 L (strip theory: none)."""
    buoyancy: bool = True
    """Neutral buoyancy (each link displaces its own mass) at the centre of buoyancy."""


DEFAULT_WATER = WaterProperties()


def _vector(value: ArrayLike, name: str) -> FloatArray:
    v = np.array(value, dtype=float).reshape(3)
    if not all(map(math.isfinite, v.tolist())):  # for 3 floats, cheaper than np.isfinite(v).all()
        raise ValueError(f"{name} is not finite: {v}")
    v.setflags(write=False)
    return v


_ORTHONORMAL_TOLERANCE = 1e-9 + 1e-5 * np.eye(3)
"""|R^T R - I| bound per element: ``np.allclose(R.T @ R, np.eye(3), atol=1e-9)``'s, precomputed."""


def _is_rotation(R: FloatArray) -> bool:
    """Whether the 3x3 ``R`` is orthonormal (within :data:`_ORTHONORMAL_TOLERANCE`) and proper."""
    if not bool((np.abs(R.T @ R - np.eye(3)) <= _ORTHONORMAL_TOLERANCE).all()):
        return False  # also for NaN or Inf
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) >= 0.0  # det, near +-1 here


@dataclass(frozen=True)
class BaseMotion:
    """State of the vehicle carrying the arm.

    ``rotation``: body-to-world R of eq. (4); ``angular_velocity`` and
    ``angular_acceleration`` in the body frame [rad/s, rad/s^2];
    ``linear_velocity`` and ``linear_acceleration`` of the centre C in the world
    frame [m/s, m/s^2].
    """

    rotation: FloatArray = field(default_factory=lambda: np.eye(3))
    angular_velocity: FloatArray = field(default_factory=lambda: np.zeros(3))
    angular_acceleration: FloatArray = field(default_factory=lambda: np.zeros(3))
    linear_velocity: FloatArray = field(default_factory=lambda: np.zeros(3))
    linear_acceleration: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        R = np.array(self.rotation, dtype=float).reshape(3, 3)
        if not _is_rotation(R):
            raise ValueError("rotation is not a proper rotation matrix")
        R.setflags(write=False)
        object.__setattr__(self, "rotation", R)
        for name in ("angular_velocity", "angular_acceleration", "linear_velocity", "linear_acceleration"):
            object.__setattr__(self, name, _vector(getattr(self, name), name))

    @classmethod
    def trusted(
        cls,
        rotation: FloatArray,
        angular_velocity: FloatArray,
        angular_acceleration: FloatArray,
        linear_velocity: FloatArray,
        linear_acceleration: FloatArray,
    ) -> BaseMotion:
        """A motion from values known to be a proper rotation and finite vectors (a physics engine's
        own state, at 1 kHz), copied without the checks (which cost more than the rest of the call)."""
        motion = object.__new__(cls)
        for name, value in (
            ("rotation", rotation),
            ("angular_velocity", angular_velocity),
            ("angular_acceleration", angular_acceleration),
            ("linear_velocity", linear_velocity),
            ("linear_acceleration", linear_acceleration),
        ):
            copy = np.array(value, dtype=float)
            copy.setflags(write=False)
            object.__setattr__(motion, name, copy)
        return motion

    @classmethod
    def still(cls) -> BaseMotion:
        """The vehicle at rest in its initial attitude."""
        return cls()


@dataclass(frozen=True)
class _Links:
    """The links' cylinders, stacked (n links, k quadrature points), link frames."""

    joint_ids: tuple[int, ...]  # in the floating model
    mass: FloatArray  # (n,) [kg]
    centre: FloatArray  # (n, 3) centre of buoyancy = cylinder centre [m]
    axis: FloatArray  # (n, 3) unit
    radius: FloatArray  # (n,) [m]
    length: FloatArray  # (n,) [m]
    nodes: FloatArray = field(init=False)  # (n, k) quadrature abscissae along the axis from the centre [m]
    weights: FloatArray = field(init=False)  # (n, k) quadrature weights [m]
    points: FloatArray = field(init=False)  # (n, k, 3) quadrature points [m]
    skew_centre: FloatArray = field(init=False)  # (n, 3, 3)
    skew_axis: FloatArray = field(init=False)  # (n, 3, 3)

    def __post_init__(self) -> None:
        half = 0.5 * self.length[:, None]
        nodes = half * _GAUSS_X
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "weights", half * _GAUSS_W)
        object.__setattr__(
            self, "points", self.centre[:, None, :] + nodes[:, :, None] * self.axis[:, None, :]
        )
        object.__setattr__(self, "skew_centre", _skews(self.centre))
        object.__setattr__(self, "skew_axis", _skews(self.axis))


class _FloatingArm:
    """The arm on a free-flyer vehicle, with each link's cylinder."""

    def __init__(self, arm: SerialArm) -> None:
        ff = pin.Model()
        vehicle = ff.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "vehicle")
        frame = ff.addFrame(pin.Frame("vehicle", vehicle, 0, pin.SE3.Identity(), pin.FrameType.BODY))
        mount = arm.root_in_body
        self.model = pin.appendModel(ff, arm.model, frame, mount)
        self.data = self.model.createData()
        self.idx_q = [self.model.joints[self.model.getJointId(n)].idx_q for n in arm.joint_names]
        self.idx_v = [self.model.joints[self.model.getJointId(n)].idx_v for n in arm.joint_names]
        self.links = self._links(arm)
        self._added_mass: dict[WaterProperties, FloatArray] = {}

    def _links(self, arm: SerialArm) -> _Links:
        cylinders = _urdf_cylinders(arm.urdf_path) if arm.urdf_path is not None else {}
        child_of = _urdf_children(arm.urdf_path) if arm.urdf_path is not None else {}
        rows = []
        for name in arm.joint_names:
            jid = self.model.getJointId(name)
            cyl = cylinders.get(child_of.get(name, ""))
            if cyl is not None:
                rows.append((jid, float(self.model.inertias[jid].mass), *cyl))
        return _Links(
            joint_ids=tuple(r[0] for r in rows),
            mass=np.array([r[1] for r in rows]),
            centre=np.array([r[2] for r in rows]).reshape(-1, 3),
            axis=np.array([r[3] for r in rows]).reshape(-1, 3),
            radius=np.array([r[4] for r in rows]),
            length=np.array([r[5] for r in rows]),
        )

    def added_mass(self, water: WaterProperties) -> FloatArray:
        """(n, 6, 6): per link, the added-mass matrix in the link (joint) frame, [linear; angular] order."""
        cached = self._added_mass.get(water)
        if cached is not None:
            return cached
        L = self.links
        out = np.zeros((len(L.joint_ids), 6, 6))
        for i in range(len(L.joint_ids)):
            per_length = water.density * math.pi * L.radius[i] ** 2
            m_t = water.transverse_added_mass_coefficient * per_length * L.length[i]
            m_a = water.axial_added_mass_coefficient * per_length * L.length[i]
            ee = np.outer(L.axis[i], L.axis[i])
            across = np.eye(3) - ee
            M_c = np.zeros((6, 6))
            M_c[:3, :3] = m_t * across + m_a * ee
            M_c[3:, 3:] = m_t * L.length[i] ** 2 / 12.0 * across
            X = pin.SE3(np.eye(3), L.centre[i]).inverse().toActionMatrix()  # motion: link frame -> centre
            out[i] = X.T @ M_c @ X
        self._added_mass[water] = out
        return out


def _urdf_children(path: Path) -> dict[str, str]:
    root = ET.parse(path).getroot()
    out = {}
    for joint in root.iter("joint"):
        child = joint.find("child")
        if child is not None:
            out[joint.get("name", "")] = child.get("link", "")
    return out


def _rpy_matrix(rpy: FloatArray) -> FloatArray:
    return np.array(pin.rpy.rpyToMatrix(*rpy))


def _floats(origin: ET.Element | None, key: str) -> FloatArray:
    """A URDF ``<origin>`` attribute as 3 floats (zeros when absent)."""
    text = "0 0 0" if origin is None else origin.get(key, "0 0 0")
    return np.array([float(v) for v in text.split()]).reshape(3)


def _urdf_cylinders(path: Path) -> dict[str, tuple[FloatArray, FloatArray, float, float]]:
    """Link -> (centre, unit axis, radius, length) of its collision (else visual) cylinder, link frame."""
    root = ET.parse(path).getroot()
    out = {}
    for link in root.iter("link"):
        for tag in ("collision", "visual"):
            element = link.find(tag)
            cylinder = None if element is None else element.find("geometry/cylinder")
            if element is None or cylinder is None:
                continue
            origin = element.find("origin")
            xyz = _floats(origin, "xyz")
            axis = _rpy_matrix(_floats(origin, "rpy")) @ np.array([0.0, 0.0, 1.0])
            out[link.get("name", "")] = (
                xyz,
                axis / np.linalg.norm(axis),
                float(cylinder.get("radius", "0")),
                float(cylinder.get("length", "0")),
            )
            break
    return out


_FLOATING: weakref.WeakKeyDictionary[SerialArm, _FloatingArm] = weakref.WeakKeyDictionary()


def floating_arm(arm: SerialArm) -> _FloatingArm:
    """The (cached) free-flyer model of ``arm`` used by :func:`inverse_dynamics`."""
    fa = _FLOATING.get(arm)
    if fa is None:
        fa = _FloatingArm(arm)
        _FLOATING[arm] = fa
    return fa


def _skew(v: FloatArray) -> FloatArray:
    """The matrix of ``v x``."""
    x, y, z = v.tolist()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _skews(v: FloatArray) -> FloatArray:
    """(n, 3) -> (n, 3, 3): the matrices of ``v_i x``."""
    S = np.zeros((v.shape[0], 3, 3))
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return S


def _water_forces(
    links: _Links,
    M_A: FloatArray,
    v: FloatArray,
    a: FloatArray,
    rotation: FloatArray,
    water: WaterProperties,
    gravity: FloatArray,
) -> FloatArray:
    """(n, 6): the water's force on each link, [linear; angular] about the link frame's origin, link frame.

    ``v``, ``a``: (n, 6) spatial velocities and accelerations (link frames);
    ``rotation``: (n, 3, 3) link-to-world.
    """
    lin = v[:, :3]
    S_ang = _skews(v[:, 3:])
    if M_A.any():
        # Added mass (Kirchhoff): -(M a + v x* (M v)).
        S_lin = _skews(lin)
        h = np.einsum("nij,nj->ni", M_A, v)
        Ma = np.einsum("nij,nj->ni", M_A, a)
        f_lin = -(Ma[:, :3] + np.einsum("nij,nj->ni", S_ang, h[:, :3]))
        f_ang = -(
            Ma[:, 3:] + np.einsum("nij,nj->ni", S_ang, h[:, 3:]) + np.einsum("nij,nj->ni", S_lin, h[:, :3])
        )
    else:  # no added mass (the load feedforward's drag model at 1 kHz): its terms are zeros, not computed
        f_lin, f_ang = np.zeros_like(lin), np.zeros_like(lin)
    if water.buoyancy:
        lift = np.einsum("nji,j->ni", rotation, -gravity) * links.mass[:, None]
        f_lin += lift
        f_ang += np.einsum("nij,nj->ni", links.skew_centre, lift)
    # Quadratic drag, Gauss-Legendre along the axis.
    if water.transverse_drag_coefficient or water.axial_drag_coefficient:
        axis = links.axis[:, None, :]
        u = lin[:, None, :] + np.einsum("nij,nkj->nki", S_ang, links.points)  # (n, k, 3)
        u_a = (u * axis).sum(axis=-1)
        u_t = u - u_a[..., None] * axis
        k_t = (0.5 * water.density * water.transverse_drag_coefficient * 2.0) * links.radius[:, None]
        k_a = (0.5 * water.density * water.axial_drag_coefficient * 2.0 * math.pi) * links.radius[:, None]
        speed_t = np.sqrt((u_t * u_t).sum(axis=-1))
        df = -(
            (k_t * links.weights * speed_t)[..., None] * u_t
            + (k_a * links.weights * np.abs(u_a) * u_a)[..., None] * axis
        )
        total = df.sum(axis=1)
        f_lin += total
        # sum of p_k x df_k with p_k = c + s_k e
        moment_arm = (links.nodes[..., None] * df).sum(axis=1)
        f_ang += np.einsum("nij,nj->ni", links.skew_centre, total) + np.einsum(
            "nij,nj->ni", links.skew_axis, moment_arm
        )
    return np.concatenate([f_lin, f_ang], axis=1)


def inverse_dynamics(
    arm: SerialArm,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    base: BaseMotion,
    water: WaterProperties | None = DEFAULT_WATER,
    *,
    gravity: ArrayLike | None = None,
) -> FloatArray:
    """Joint torques (N,) [N m] for ``q, qd, qdd`` of the arm on the moving ``base``.

    ``water=None``: dry (rigid body only, gravity ``STANDARD_GRAVITY``).
    ``gravity``: world-frame gravity vector [m/s^2] overriding
    ``(0, 0, -water.gravity)``; buoyancy follows it.
    Uses the arm's cached floating model and its Data: not thread-safe.
    """
    fa = floating_arm(arm)
    model, data = fa.model, fa.data
    if gravity is None:
        g = np.array([0.0, 0.0, -(STANDARD_GRAVITY if water is None else water.gravity)])
    else:
        g = _vector(gravity, "gravity")
    R = base.rotation
    omega = base.angular_velocity
    v_body = R.T @ base.linear_velocity
    q_full = np.zeros(model.nq)
    q_full[3:7] = pin.Quaternion(R).coeffs()  # (x, y, z, w)
    v_full = np.zeros(model.nv)
    a_full = np.zeros(model.nv)
    v_full[:3], v_full[3:6] = v_body, omega
    a_full[:3] = R.T @ base.linear_acceleration - _skew(omega) @ v_body
    a_full[3:6] = base.angular_acceleration
    q_full[fa.idx_q] = np.asarray(q, dtype=float).reshape(arm.dof)
    v_full[fa.idx_v] = np.asarray(qd, dtype=float).reshape(arm.dof)
    a_full[fa.idx_v] = np.asarray(qdd, dtype=float).reshape(arm.dof)
    model.gravity = pin.Motion(g, np.zeros(3))
    if water is None:
        tau = pin.rnea(model, data, q_full, v_full, a_full)
    else:
        pin.forwardKinematics(model, data, q_full, v_full, a_full)
        ids = fa.links.joint_ids
        forces = _water_forces(
            fa.links,
            fa.added_mass(water),
            np.array([data.v[j].vector for j in ids]),
            np.array([data.a[j].vector for j in ids]),
            np.array([data.oMi[j].rotation for j in ids]),
            water,
            g,
        )
        fext = [pin.Force.Zero() for _ in range(model.njoints)]
        for j, f in zip(ids, forces, strict=True):
            fext[j] = pin.Force(f)
        tau = pin.rnea(model, data, q_full, v_full, a_full, fext)
    return np.array(tau[fa.idx_v])
