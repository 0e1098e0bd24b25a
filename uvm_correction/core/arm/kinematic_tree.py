"""Every link of a URDF placed from joint positions: the transforms a TF tree and a link drawing need.

ROS-free and independent of Pinocchio: the joints' ``<origin>`` and ``<axis>`` are read
from the file and composed with plain 4x4 homogeneous matrices, so a test can check
this tree against the arm model's own forward kinematics.

Joint values
    A joint named in the positions given takes that value. Every other movable joint
    (a jaw, a mimic finger, a zero-range dummy, a joint the arm does not control) is
    held where :mod:`~uvm_correction.core.arm.description` locks it: 0 clipped to its
    range (0 for a continuous joint), so the drawn arm is the modelled arm.

Frames
    Each link's frame is its URDF frame; ``parent -> child`` of a joint is
    ``origin * motion(q)`` (a rotation about ``axis`` for revolute and continuous joints,
    a translation along it for prismatic ones, none for fixed joints). Floating and
    planar joints are refused (no arm file has them).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

MOVING_TYPES = ("revolute", "continuous", "prismatic")
KNOWN_TYPES = (*MOVING_TYPES, "fixed")


class KinematicTreeError(ValueError):
    """A URDF the tree cannot be built from; the message names the file and the element."""


def rpy_rotation(roll: float, pitch: float, yaw: float) -> FloatArray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (URDF's fixed-axis ``rpy``)."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def axis_rotation(axis: FloatArray, angle: float) -> FloatArray:
    """Rotation by ``angle`` [rad] about the unit vector ``axis`` (Rodrigues)."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    v = 1.0 - c
    return np.array(
        [
            [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
            [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
            [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
        ]
    )


def homogeneous(rotation: FloatArray, translation: FloatArray) -> FloatArray:
    """The 4x4 matrix of a rotation and a translation."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


@dataclass(frozen=True)
class TreeJoint:
    """One URDF joint: its type, links, origin (4x4, parent frame) and unit axis."""

    name: str
    kind: str
    parent: str
    child: str
    origin: FloatArray
    axis: FloatArray
    held: float
    """Its value when no position is given for it [rad or m]."""

    @property
    def moving(self) -> bool:
        return self.kind in MOVING_TYPES

    def transform(self, value: float) -> FloatArray:
        """``parent -> child`` at joint value ``value``."""
        if self.kind == "prismatic":
            motion = homogeneous(np.eye(3), self.axis * value)
        elif self.kind in ("revolute", "continuous"):
            motion = homogeneous(axis_rotation(self.axis, value), np.zeros(3))
        else:
            return self.origin
        result: FloatArray = self.origin @ motion
        return result


def _floats(text: str | None, default: tuple[float, float, float], where: str) -> FloatArray:
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(v) for v in text.split()], dtype=float)
    except ValueError:
        raise KinematicTreeError(f"{where}: {text!r} is not three numbers") from None
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise KinematicTreeError(f"{where}: {text!r} is not three finite numbers")
    return values


def _held_value(kind: str, limit: ET.Element | None) -> float:
    if kind == "continuous" or limit is None:
        return 0.0
    lower = float(limit.get("lower", "0"))
    upper = float(limit.get("upper", "0"))
    return min(max(0.0, lower), upper)


class KinematicTree:
    """The links and joints of one URDF file (module text)."""

    def __init__(self, joints: list[TreeJoint], root: str, text: str) -> None:
        self.joints = joints
        self.root = root
        self.text = text
        """The URDF as read (for ``/robot_description``)."""
        self._order = self._top_down()

    @classmethod
    def from_urdf(cls, path: str | Path) -> KinematicTree:
        """Read ``path``; KinematicTreeError names the file and the joint that cannot be used."""
        where = f"urdf {str(path)!r}"
        try:
            text = Path(path).read_text(encoding="utf-8")
            root_element = ET.fromstring(text)
        except (OSError, ET.ParseError) as error:
            raise KinematicTreeError(f"{where}: cannot read the file: {error}") from None
        links = [link.get("name", "") for link in root_element.findall("link")]
        joints = []
        for element in root_element.findall("joint"):
            name, kind = element.get("name", ""), element.get("type", "")
            here = f"{where}, joint {name!r}"
            if kind not in KNOWN_TYPES:
                raise KinematicTreeError(f"{here}: type {kind!r} is not one of {KNOWN_TYPES}")
            parent, child = element.find("parent"), element.find("child")
            if parent is None or child is None:
                raise KinematicTreeError(f"{here}: needs a parent and a child link")
            origin = element.find("origin")
            xyz = _floats(
                None if origin is None else origin.get("xyz"), (0.0, 0.0, 0.0), f"{here} origin xyz"
            )
            rpy = _floats(
                None if origin is None else origin.get("rpy"), (0.0, 0.0, 0.0), f"{here} origin rpy"
            )
            axis_element = element.find("axis")
            axis = _floats(
                None if axis_element is None else axis_element.get("xyz"), (1.0, 0.0, 0.0), f"{here} axis"
            )
            norm = float(np.linalg.norm(axis))
            if kind in MOVING_TYPES and not norm > 0.0:
                raise KinematicTreeError(f"{here}: axis {axis.tolist()} has no direction")
            joints.append(
                TreeJoint(
                    name,
                    kind,
                    parent.get("link", ""),
                    child.get("link", ""),
                    homogeneous(rpy_rotation(*rpy), xyz),
                    axis / norm if norm > 0.0 else axis,
                    _held_value(kind, element.find("limit")),
                )
            )
        children = {j.child for j in joints}
        roots = [name for name in links if name not in children]
        if len(roots) != 1:
            raise KinematicTreeError(f"{where}: expected one root link, found {roots}")
        return cls(joints, roots[0], text)

    def _top_down(self) -> list[TreeJoint]:
        """The joints ordered so that each parent link is placed before its children."""
        by_parent: dict[str, list[TreeJoint]] = {}
        for joint in self.joints:
            by_parent.setdefault(joint.parent, []).append(joint)
        order: list[TreeJoint] = []
        stack = [self.root]
        while stack:
            link = stack.pop()
            for joint in by_parent.get(link, []):
                order.append(joint)
                stack.append(joint.child)
        return order

    @property
    def links(self) -> list[str]:
        """Every link, the root first, each after its parent."""
        return [self.root, *(j.child for j in self._order)]

    def value(self, joint: TreeJoint, positions: Mapping[str, float]) -> float:
        """The joint's value: the one given, else where it is held."""
        return float(positions.get(joint.name, joint.held))

    def relative(self, positions: Mapping[str, float]) -> Iterator[tuple[TreeJoint, FloatArray]]:
        """Each joint (top down) with its ``parent -> child`` transform at ``positions``."""
        for joint in self._order:
            yield joint, joint.transform(self.value(joint, positions))

    def poses(
        self, positions: Mapping[str, float], root_pose: FloatArray | None = None
    ) -> dict[str, FloatArray]:
        """Every link's pose (4x4) in the frame where the root link sits at ``root_pose`` (identity)."""
        out = {self.root: np.eye(4) if root_pose is None else np.asarray(root_pose, dtype=float)}
        for joint, transform in self.relative(positions):
            out[joint.child] = out[joint.parent] @ transform
        return out


def quaternion_from_matrix(rotation: FloatArray) -> FloatArray:
    """Unit quaternion (x, y, z, w), w >= 0, of a rotation matrix (Shepperd's method)."""
    m = np.asarray(rotation, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = np.array([(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1e-300, 1.0 + m[i, i] - m[j, j] - m[k, k]))
        q = np.empty(4)
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
        q[3] = (m[k, j] - m[j, k]) / s
    q /= np.linalg.norm(q)
    return q if q[3] >= 0.0 else -q


def matrix_from_quaternion_xyzw(quaternion: FloatArray) -> FloatArray:
    """Rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = np.asarray(quaternion, dtype=float) / np.linalg.norm(quaternion)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class FrameTransform:
    """One TF edge: ``parent -> child`` as translation [m] and unit quaternion (x, y, z, w)."""

    parent: str
    child: str
    translation: FloatArray
    quaternion: FloatArray


def frame_transform(parent: str, child: str, matrix: FloatArray) -> FrameTransform:
    """The :class:`FrameTransform` of a 4x4 matrix."""
    return FrameTransform(parent, child, np.array(matrix[:3, 3]), quaternion_from_matrix(matrix[:3, :3]))


def arm_transforms(
    tree: KinematicTree, body_frame: str, root_in_body: FloatArray, controlled: set[str]
) -> tuple[list[FrameTransform], list[TreeJoint]]:
    """The static edges (body -> URDF root, fixed and held joints) and the joints that move with
    ``joint_states`` (those named in ``controlled``)."""
    static = [frame_transform(body_frame, tree.root, root_in_body)]
    moving = []
    for joint, transform in tree.relative({}):
        if joint.moving and joint.name in controlled:
            moving.append(joint)
        else:
            static.append(frame_transform(joint.parent, joint.child, transform))
    return static, moving
