"""An arm from its URDF: which links and joints are the arm, where it sits on the vehicle, its limits.

Inputs (node parameters and the scenario's ``arm:`` keys, same names)
    ``urdf``: the file. ``base_link``: the arm's root link ("" = the URDF's
    root). ``tip_link``: the tool point, a link of the URDF ("" = ``effector``).
    ``joints``: the controlled joints, listed base to tip (empty = every movable
    joint between base and tip that is neither a mimic joint nor of zero range).
    ``mount_position`` [m] and ``mount_rpy`` [rad]: the pose of ``base_link`` in
    the vehicle's body frame ``X*Y*Z*`` (origin C), roll-pitch-yaw about fixed
    axes, ``R = Rz(yaw) Ry(pitch) Rx(roll)`` as URDF ``rpy``.
    ``velocity_limits`` [rad/s] and ``acceleration_limits`` [rad/s^2]: one value
    for every joint or one per joint; empty = the URDF's velocity limits and
    :data:`DEFAULT_ACCELERATION_LIMIT`. ``target_mode``: ``position`` (a 3-D
    point, 3 or more joints) or ``pose`` (point and tool orientation, 6 or more).

What is held fixed
    Every joint that is not controlled (a jaw, a mimic joint, a zero-range
    dummy, joints above ``base_link`` or beyond ``tip_link``) is locked by
    :func:`pinocchio.buildReducedModel` at 0 clipped to its range, so that the
    model's configuration is exactly the controlled joints' angles.

Joint conventions
    A ``continuous`` joint is modelled as a revolute joint without position
    limits (one angle per joint, ``nq == nv``; Pinocchio's own continuous joint
    would carry it as (cos, sin)). Ranges are used as written: a one-sided range
    such as [0, 6.3] is not wrapped to [-pi, pi] (q = 0 may be a hard stop).
    Axes may point anywhere (negative, along x): Pinocchio takes them from the
    file.

Refused at start-up (:class:`ArmDescriptionError`, naming the input)
    a file with more than one root link; an unknown ``base_link``, ``tip_link``
    or joint; ``tip_link`` not below ``base_link``; a listed joint that is not
    between them, is fixed, mimics another or has a zero range; joints not listed
    base to tip; a controlled joint with no usable velocity limit (absent or 0
    in the URDF) and no override; fewer joints than ``target_mode`` needs.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

TARGET_MODES = ("position", "pose")
MIN_JOINTS = {"position": 3, "pose": 6}
DEFAULT_ACCELERATION_LIMIT = 20.0
"""Joint acceleration limit [rad/s^2] used when none is given (the URDF format has no such field)."""
DEFAULT_TIP_LINK = "effector"
MOVABLE_TYPES = ("revolute", "continuous", "prismatic")
_UNBOUNDED = 1e9
"""Stand-in range [rad] written into the model for a continuous joint; the limits kept are +-inf."""


def rpy_matrix(rpy: Sequence[float]) -> FloatArray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` of ``rpy = (roll, pitch, yaw)`` [rad], URDF's fixed-axis convention."""
    return np.array(pin.rpy.rpyToMatrix(*(float(v) for v in rpy)))


def quaternion_from_rpy(rpy: Sequence[float]) -> FloatArray:
    """The unit quaternion (x, y, z, w), w >= 0, of :func:`rpy_matrix`."""
    q = np.array(pin.Quaternion(rpy_matrix(rpy)).coeffs())
    return q if q[3] >= 0.0 else -q


class ArmDescriptionError(ValueError):
    """An arm description that cannot be used; the message names the offending input."""


@dataclass(frozen=True)
class ArmDescription:
    """The arm inputs of the module text (SI units, radians)."""

    urdf: Path
    mount_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_link: str = ""
    tip_link: str = ""
    joints: tuple[str, ...] = ()
    velocity_limits: tuple[float, ...] = ()
    acceleration_limits: tuple[float, ...] = ()
    target_mode: str = "position"

    def mount(self) -> pin.SE3:
        """Pose of ``base_link`` in the body frame."""
        return pin.SE3(rpy_matrix(self.mount_rpy), np.array(self.mount_position, dtype=float))


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    kind: str
    parent: str
    child: str
    lower: float
    upper: float
    velocity: float
    effort: float
    mimic: bool

    @property
    def movable(self) -> bool:
        return self.kind in MOVABLE_TYPES

    @property
    def zero_range(self) -> bool:
        return self.kind in ("revolute", "prismatic") and self.upper - self.lower <= 0.0


@dataclass(frozen=True)
class LoadedChain:
    """The reduced Pinocchio model of the controlled joints and what the arm classes need from the file."""

    model: pin.Model
    joint_names: tuple[str, ...]
    tip_link: str
    root_in_body: pin.SE3
    """Pose of the model's world frame (the URDF root) in the body frame."""
    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    effort: FloatArray
    acceleration: FloatArray
    continuous: NDArray[np.bool_]
    has_inertials: bool
    urdf_velocity: FloatArray
    """[rad/s] the URDF's own velocity limits (0 where absent), whatever the overrides."""
    warnings: tuple[str, ...] = field(default=())


def _attribute(element: ET.Element | None, key: str, default: float) -> float:
    if element is None or element.get(key) is None:
        return default
    return float(element.get(key, "0"))


def read_joints(root: ET.Element) -> dict[str, UrdfJoint]:
    """Every ``<joint>`` of the file by name."""
    joints = {}
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        parent, child = joint.find("parent"), joint.find("child")
        name = joint.get("name", "")
        joints[name] = UrdfJoint(
            name=name,
            kind=joint.get("type", ""),
            parent="" if parent is None else parent.get("link", ""),
            child="" if child is None else child.get("link", ""),
            lower=_attribute(limit, "lower", 0.0),
            upper=_attribute(limit, "upper", 0.0),
            velocity=_attribute(limit, "velocity", 0.0),
            effort=_attribute(limit, "effort", 0.0),
            mimic=joint.find("mimic") is not None,
        )
    return joints


def _chain(joints: dict[str, UrdfJoint], base: str, tip: str, where: str) -> list[UrdfJoint]:
    """The joints from ``base`` down to ``tip``, base first."""
    by_child = {j.child: j for j in joints.values()}
    chain: list[UrdfJoint] = []
    link = tip
    while link != base:
        joint = by_child.get(link)
        if joint is None:
            raise ArmDescriptionError(f"{where}: tip_link {tip!r} is not below base_link {base!r}")
        chain.append(joint)
        link = joint.parent
    return chain[::-1]


def _select(
    chain: list[UrdfJoint], joints: dict[str, UrdfJoint], wanted: Sequence[str], where: str
) -> list[UrdfJoint]:
    if not wanted:
        return [j for j in chain if j.movable and not j.mimic and not j.zero_range]
    on_chain = [j.name for j in chain]
    for name in wanted:
        joint = joints.get(name)
        if joint is None:
            raise ArmDescriptionError(f"{where}: joints: no joint named {name!r} in the URDF")
        if name not in on_chain:
            raise ArmDescriptionError(f"{where}: joints: {name!r} is not between base_link and tip_link")
        if not joint.movable:
            raise ArmDescriptionError(f"{where}: joints: {name!r} is a {joint.kind} joint, it cannot move")
        if joint.mimic:
            raise ArmDescriptionError(
                f"{where}: joints: {name!r} mimics another joint, it cannot be controlled"
            )
        if joint.zero_range:
            raise ArmDescriptionError(
                f"{where}: joints: {name!r} has a zero range [{joint.lower:g}, {joint.upper:g}]"
            )
    if len(set(wanted)) != len(wanted) or sorted(wanted, key=on_chain.index) != list(wanted):
        order = [n for n in on_chain if n in wanted]
        raise ArmDescriptionError(f"{where}: joints: list them once each, base to tip: {order}")
    return [joints[name] for name in wanted]


def _per_joint(values: Sequence[float], names: Sequence[str], key: str, where: str) -> FloatArray | None:
    if not values:
        return None
    array = np.array(values, dtype=float).reshape(-1)
    if array.size not in (1, len(names)):
        raise ArmDescriptionError(
            f"{where}: {key}: expected 1 or {len(names)} values (joints {list(names)}), got {array.size}"
        )
    if not np.all(np.isfinite(array)) or np.any(array <= 0.0):
        raise ArmDescriptionError(f"{where}: {key}: every value must be finite and > 0, got {list(values)}")
    return np.broadcast_to(array, (len(names),)).copy()


def _edited_xml(root: ET.Element) -> str:
    """The file with continuous joints turned into revolute joints of (numerically) unbounded range."""
    for joint in root.findall("joint"):
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit")
            limit.set("lower", str(-_UNBOUNDED))
            limit.set("upper", str(_UNBOUNDED))
            limit.set("velocity", limit.get("velocity", "0"))
            limit.set("effort", limit.get("effort", "0"))
    return ET.tostring(root, encoding="unicode")


def load_chain(description: ArmDescription) -> LoadedChain:
    """Read, check and reduce the URDF of ``description`` (module text); ArmDescriptionError if unusable."""
    where = f"urdf {str(description.urdf)!r}"
    if description.target_mode not in TARGET_MODES:
        raise ArmDescriptionError(f"target_mode: {description.target_mode!r} is not one of {TARGET_MODES}")
    try:
        root = ET.parse(description.urdf).getroot()
    except (OSError, ET.ParseError) as error:
        raise ArmDescriptionError(f"{where}: cannot read the file: {error}") from None
    links = [link.get("name", "") for link in root.findall("link")]
    joints = read_joints(root)
    children = {j.child for j in joints.values()}
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise ArmDescriptionError(
            f"{where}: expected one root link, found {len(roots)}: {roots} "
            "(attach the loose part with a fixed joint or remove it)"
        )
    base = description.base_link or roots[0]
    tip = description.tip_link or DEFAULT_TIP_LINK
    for key, name in (("base_link", base), ("tip_link", tip)):
        if name not in links:
            raise ArmDescriptionError(f"{where}: {key}: no link named {name!r} (links: {links})")
    chain = _chain(joints, base, tip, where)
    controlled = _select(chain, joints, description.joints, where)
    names = [j.name for j in controlled]
    needed = MIN_JOINTS[description.target_mode]
    if len(names) < needed:
        raise ArmDescriptionError(
            f"{where}: target_mode {description.target_mode!r} needs {needed} or more joints, "
            f"the arm has {len(names)} between {base!r} and {tip!r}: {names}"
        )

    velocity = _per_joint(description.velocity_limits, names, "velocity_limits", where)
    if velocity is None:
        unusable = [j.name for j in controlled if not j.velocity > 0.0]
        if unusable:
            raise ArmDescriptionError(
                f"{where}: joint(s) {unusable} have no usable velocity limit (absent or 0 in the URDF); "
                "give velocity_limits"
            )
        velocity = np.array([j.velocity for j in controlled])
    acceleration = _per_joint(description.acceleration_limits, names, "acceleration_limits", where)
    if acceleration is None:
        acceleration = np.full(len(names), DEFAULT_ACCELERATION_LIMIT)

    full = pin.buildModelFromXML(_edited_xml(root))
    reference = pin.neutral(full)
    lock = []
    for jid in range(1, full.njoints):
        name = full.names[jid]
        if name in names:
            continue
        lock.append(jid)
        idx, joint = full.joints[jid].idx_q, joints.get(name)
        if joint is not None and full.joints[jid].nq == 1 and joint.kind != "continuous":
            reference[idx] = min(max(0.0, joint.lower), joint.upper)
    model = pin.buildReducedModel(full, lock, reference) if lock else full
    if tuple(model.names[1:]) != tuple(names):
        raise ArmDescriptionError(
            f"{where}: the reduced model's joints {list(model.names[1:])} are not {names}"
        )

    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    root_to_base = data.oMf[model.getFrameId(base)]
    continuous = np.array([j.kind == "continuous" for j in controlled])
    masses = [float(model.inertias[jid].mass) for jid in range(1, model.njoints)]
    has_inertials = all(m > 0.0 for m in masses)
    warnings: list[str] = []
    if not has_inertials:
        bare = [names[i] for i, m in enumerate(masses) if not m > 0.0]
        warnings.append(
            f"{where}: no inertial data moved by joint(s) {bare}: kinematics only, no inverse dynamics"
        )
    return LoadedChain(
        model=model,
        joint_names=tuple(names),
        tip_link=tip,
        root_in_body=description.mount() * root_to_base.inverse(),
        lower=np.where(continuous, -math.inf, [j.lower for j in controlled]),
        upper=np.where(continuous, math.inf, [j.upper for j in controlled]),
        velocity=velocity,
        effort=np.array([j.effort for j in controlled]),
        acceleration=acceleration,
        continuous=continuous,
        has_inertials=has_inertials,
        urdf_velocity=np.array([j.velocity for j in controlled]),
        warnings=tuple(warnings),
    )
