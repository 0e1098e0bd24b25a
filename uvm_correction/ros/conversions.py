"""ROS message <-> plain numbers (no maths beyond copying).

Conventions: time stamps are ``int`` nanoseconds; positions and vectors are
``float64`` arrays of shape (3,); quaternions are ``float64`` arrays in
``(x, y, z, w)`` order, shape (4,); covariances are row-major (9,) arrays.

Builders (``*_to_msg``, ``build_*``) refuse NaN/Inf: they raise ``ValueError``
naming the offending field, so no node publishes a non-finite number.

Input checks (:func:`frame_problem`, :func:`non_finite_problem`,
:func:`orientation_check`) return a :class:`FieldProblem` naming the field and
its value, so every node words a refused message the same way.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header

from uvm_correction.core.vehicle.sensor_sync import QUATERNION_NORM_TOLERANCE, repair_quaternion

NS_PER_S = 1_000_000_000
IDENTITY_QUATERNION = np.array([0.0, 0.0, 0.0, 1.0])
"""(x, y, z, w) of no rotation: the orientation of point-only poses (nav/pose, fps/target)."""
_ZERO_COVARIANCE = [0.0] * 9

ArrayLike = Sequence[float] | np.ndarray


# --------------------------------------------------------------------------- checks


def _finite_floats(name: str, value: ArrayLike, size: int) -> list[float]:
    """``value`` as ``size`` plain floats for a message field; ValueError naming ``name`` if the size
    is wrong or an element is NaN/Inf. (Plain floats: the message setters take them without
    conversion, and ``math.isfinite`` on them is cheaper than numpy on a 3-vector.)"""
    values: list[float] = np.asarray(value, dtype=np.float64).reshape(-1).tolist()
    if len(values) != size:
        raise ValueError(f"field '{name}' must have {size} elements, got shape {np.shape(value)}")
    if not all(map(math.isfinite, values)):
        require_finite(name, values)  # raises, naming the bad elements
    return values


def require_finite(name: str, value: float | ArrayLike) -> None:
    """Raise ``ValueError`` naming ``name`` if ``value`` contains NaN or Inf."""
    arr = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr.reshape(-1)))
        raise ValueError(f"field '{name}' is not finite (bad element(s) {bad.tolist()}): {arr.tolist()}")


def all_finite(msg_fields: Mapping[str, Any] | Iterable[Any]) -> bool:
    """True if every value (scalar or array) in ``msg_fields`` is finite."""
    values = msg_fields.values() if isinstance(msg_fields, Mapping) else msg_fields
    return all(bool(np.all(np.isfinite(np.asarray(v, dtype=np.float64)))) for v in values)


def non_finite_fields(msg_fields: Mapping[str, Any]) -> list[str]:
    """Names of the entries of ``msg_fields`` that contain NaN or Inf."""
    return [k for k, v in msg_fields.items() if not np.all(np.isfinite(np.asarray(v, dtype=np.float64)))]


# --------------------------------------------------------------------------- input checks


class FieldProblem(NamedTuple):
    """One bad field of an incoming message: its dotted name, its value as text, and why."""

    field: str
    value: str
    reason: str

    def text(self, topic: str) -> str:
        """``"<topic>: field <field> = <value> (<reason>)"``, the form of every input warning."""
        return f"{topic}: field {self.field} = {self.value} ({self.reason})"


def _float_values(msg: object) -> list[float] | None:
    """Every float of a PoseStamped, Imu or JointState in one list (the hot path); None for others."""
    if isinstance(msg, PoseStamped):
        p, q = msg.pose.position, msg.pose.orientation
        return [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
    if isinstance(msg, Imu):
        q, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
        return [
            q.x,
            q.y,
            q.z,
            q.w,
            w.x,
            w.y,
            w.z,
            a.x,
            a.y,
            a.z,
            *msg.orientation_covariance,
            *msg.angular_velocity_covariance,
            *msg.linear_acceleration_covariance,
        ]
    if isinstance(msg, JointState):
        return [*msg.position, *msg.velocity, *msg.effort]
    if isinstance(msg, Odometry):
        pose, twist = msg.pose, msg.twist
        p, q, v, w = pose.pose.position, pose.pose.orientation, twist.twist.linear, twist.twist.angular
        return [
            p.x,
            p.y,
            p.z,
            q.x,
            q.y,
            q.z,
            q.w,
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z,
            *pose.covariance,
            *twist.covariance,
        ]
    return None


def first_non_finite(msg: object) -> tuple[str, float] | None:
    """Dotted name (``orientation_covariance[4]``) and value of the first NaN/Inf field, or None."""
    values = _float_values(msg)
    if values is not None and all(map(math.isfinite, values)):
        return None  # integers (stamps) are always finite
    for name, value in msg_fields(msg).items():
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim == 0:
            if not np.isfinite(arr):
                return name, float(arr)
            continue
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            return f"{name}[{int(bad[0])}]", float(arr[bad[0]])
    return None


def non_finite_problem(msg: object) -> FieldProblem | None:
    """The first NaN/Inf field of ``msg`` (any numeric field, used or not), or None."""
    found = first_non_finite(msg)
    if found is None:
        return None
    name, value = found
    return FieldProblem(name, repr(value), "not finite")


def frame_problem(frame_id: str, expected: str) -> FieldProblem | None:
    """None if ``frame_id`` is ``expected``; else why not (an empty one is an unset header)."""
    if frame_id == expected:
        return None
    reason = f"empty, expected {expected!r}" if not frame_id else f"expected {expected!r}"
    return FieldProblem("header.frame_id", repr(frame_id), reason)


class OrientationCheck(NamedTuple):
    """The unit quaternion (x, y, z, w) to use, or None when refused; ``problem`` says why.

    With a quaternion and a ``problem``, the input was repaired (normalised) and
    ``problem`` says so.
    """

    quaternion: np.ndarray | None
    problem: FieldProblem | None


def orientation_check(
    quaternion: ArrayLike, field: str = "pose.orientation", tolerance: float = QUATERNION_NORM_TOLERANCE
) -> OrientationCheck:
    """Normalise a near-unit quaternion; refuse a zero, non-finite or clearly non-unit one."""
    result = repair_quaternion(quaternion, tolerance)
    if result.quaternion is not None and not result.repaired:
        return OrientationCheck(result.quaternion, None)
    value = f"{np.asarray(quaternion, dtype=np.float64).reshape(-1).tolist()} (norm {result.norm:.6g})"
    return OrientationCheck(result.quaternion, FieldProblem(field, value, result.reason))


# --------------------------------------------------------------------------- stamps


def _set_header(header: Header, stamp_ns: int, frame_id: str) -> None:
    """Fill a new message's header in place (its default ``Time`` is reused, not replaced)."""
    stamp = header.stamp
    stamp.sec, stamp.nanosec = _stamp_fields(stamp_ns)
    header.frame_id = frame_id


def stamp_to_ns(stamp: Time) -> int:
    """``builtin_interfaces/Time`` -> int nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    """int nanoseconds (>= 0) -> ``builtin_interfaces/Time``."""
    sec, nanosec = _stamp_fields(ns)
    return Time(sec=sec, nanosec=nanosec)


def _stamp_fields(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a stamp; ValueError naming the field if it does not fit ``Time``."""
    ns = int(ns)
    if ns < 0:
        raise ValueError(f"field 'stamp' must be >= 0 ns, got {ns}")
    sec, nanosec = divmod(ns, NS_PER_S)
    if sec > 2**31 - 1:
        raise ValueError(f"field 'stamp' out of range for builtin_interfaces/Time: {ns} ns")
    return sec, nanosec


# --------------------------------------------------------------------------- PoseStamped


class PoseData(NamedTuple):
    """Plain content of a ``geometry_msgs/PoseStamped``."""

    stamp_ns: int
    frame_id: str
    position: np.ndarray  # (3,)
    quaternion: np.ndarray  # (4,) xyzw


def pose_from_msg(msg: PoseStamped) -> PoseData:
    """``PoseStamped`` -> :class:`PoseData`."""
    p = msg.pose.position
    q = msg.pose.orientation
    return PoseData(
        stamp_to_ns(msg.header.stamp),
        msg.header.frame_id,
        np.array([p.x, p.y, p.z], dtype=np.float64),
        np.array([q.x, q.y, q.z, q.w], dtype=np.float64),
    )


def pose_to_msg(stamp_ns: int, frame_id: str, position: ArrayLike, quaternion: ArrayLike) -> PoseStamped:
    """Build a ``PoseStamped``; quaternion in xyzw order. Refuses NaN/Inf."""
    p = _finite_floats("pose.position", position, 3)
    q = _finite_floats("pose.orientation", quaternion, 4)
    msg = PoseStamped()
    _set_header(msg.header, stamp_ns, frame_id)
    point, orientation = msg.pose.position, msg.pose.orientation
    point.x, point.y, point.z = p
    orientation.x, orientation.y, orientation.z, orientation.w = q
    return msg


# --------------------------------------------------------------------------- Imu


class ImuData(NamedTuple):
    """Plain content of a ``sensor_msgs/Imu``."""

    stamp_ns: int
    frame_id: str
    quaternion: np.ndarray  # (4,) xyzw
    angular_velocity: np.ndarray  # (3,) [rad/s]
    linear_acceleration: np.ndarray  # (3,) [m/s^2]
    orientation_covariance: np.ndarray  # (9,) row-major
    angular_velocity_covariance: np.ndarray  # (9,)
    linear_acceleration_covariance: np.ndarray  # (9,)


def imu_from_msg(msg: Imu) -> ImuData:
    """``Imu`` -> :class:`ImuData` (covariances as row-major (9,) arrays)."""
    q, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    return ImuData(
        stamp_to_ns(msg.header.stamp),
        msg.header.frame_id,
        np.array([q.x, q.y, q.z, q.w], dtype=np.float64),
        np.array([w.x, w.y, w.z], dtype=np.float64),
        np.array([a.x, a.y, a.z], dtype=np.float64),
        np.array(msg.orientation_covariance, dtype=np.float64),
        np.array(msg.angular_velocity_covariance, dtype=np.float64),
        np.array(msg.linear_acceleration_covariance, dtype=np.float64),
    )


def imu_to_msg(
    stamp_ns: int,
    frame_id: str,
    quaternion: ArrayLike,
    angular_velocity: ArrayLike,
    linear_acceleration: ArrayLike,
    orientation_covariance: ArrayLike | None = None,
    angular_velocity_covariance: ArrayLike | None = None,
    linear_acceleration_covariance: ArrayLike | None = None,
) -> Imu:
    """Build an ``Imu``. Covariances default to zeros ("unknown"). Refuses NaN/Inf.

    ROS convention: a covariance whose first element is -1 means "not provided";
    -1 is finite and therefore allowed.
    """
    q = _finite_floats("orientation", quaternion, 4)
    w = _finite_floats("angular_velocity", angular_velocity, 3)
    a = _finite_floats("linear_acceleration", linear_acceleration, 3)
    covariances = [
        _ZERO_COVARIANCE if cov is None else _finite_floats(name, cov, 9)
        for name, cov in (
            ("orientation_covariance", orientation_covariance),
            ("angular_velocity_covariance", angular_velocity_covariance),
            ("linear_acceleration_covariance", linear_acceleration_covariance),
        )
    ]
    msg = Imu()
    _set_header(msg.header, stamp_ns, frame_id)
    o, av, la = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    o.x, o.y, o.z, o.w = q
    av.x, av.y, av.z = w
    la.x, la.y, la.z = a
    msg.orientation_covariance = covariances[0]
    msg.angular_velocity_covariance = covariances[1]
    msg.linear_acceleration_covariance = covariances[2]
    return msg


# --------------------------------------------------------------------------- Odometry


class OdometryData(NamedTuple):
    """Plain content of a ``nav_msgs/Odometry`` (REP 105: pose in ``frame_id``, twist in
    ``child_frame_id``); variances are the 6x6 covariances' diagonals, per axis."""

    stamp_ns: int
    frame_id: str
    child_frame_id: str
    position: np.ndarray  # (3,) [m] world
    quaternion: np.ndarray  # (4,) xyzw, body to world
    linear_velocity: np.ndarray  # (3,) [m/s] body (child frame)
    angular_velocity: np.ndarray  # (3,) [rad/s] body
    position_variance: np.ndarray  # (3,) [m^2]
    orientation_variance: np.ndarray  # (3,) [rad^2]
    linear_velocity_variance: np.ndarray  # (3,) [m^2/s^2]
    angular_velocity_variance: np.ndarray  # (3,) [rad^2/s^2]


def odometry_from_msg(msg: Odometry) -> OdometryData:
    """``Odometry`` -> :class:`OdometryData`."""
    pose, twist = msg.pose, msg.twist
    p, q = pose.pose.position, pose.pose.orientation
    v, w = twist.twist.linear, twist.twist.angular
    pc, tc = pose.covariance, twist.covariance
    return OdometryData(
        stamp_to_ns(msg.header.stamp),
        msg.header.frame_id,
        msg.child_frame_id,
        np.array([p.x, p.y, p.z], dtype=np.float64),
        np.array([q.x, q.y, q.z, q.w], dtype=np.float64),
        np.array([v.x, v.y, v.z], dtype=np.float64),
        np.array([w.x, w.y, w.z], dtype=np.float64),
        np.array([pc[0], pc[7], pc[14]], dtype=np.float64),
        np.array([pc[21], pc[28], pc[35]], dtype=np.float64),
        np.array([tc[0], tc[7], tc[14]], dtype=np.float64),
        np.array([tc[21], tc[28], tc[35]], dtype=np.float64),
    )


def odometry_to_msg(
    stamp_ns: int,
    frame_id: str,
    child_frame_id: str,
    position: ArrayLike,
    quaternion: ArrayLike,
    linear_velocity: ArrayLike,
    angular_velocity: ArrayLike,
    pose_variance: Sequence[float],
    twist_variance: Sequence[float],
) -> Odometry:
    """Build an ``Odometry`` (twist in the child frame); the variances are the 6 diagonal
    entries of each covariance (x, y, z, rotation x, y, z). Refuses NaN/Inf."""
    msg = Odometry()
    _set_header(msg.header, stamp_ns, frame_id)
    msg.child_frame_id = child_frame_id
    point, orientation = msg.pose.pose.position, msg.pose.pose.orientation
    point.x, point.y, point.z = _finite_floats("pose.pose.position", position, 3)
    orientation.x, orientation.y, orientation.z, orientation.w = _finite_floats(
        "pose.pose.orientation", quaternion, 4
    )
    linear, angular = msg.twist.twist.linear, msg.twist.twist.angular
    linear.x, linear.y, linear.z = _finite_floats("twist.twist.linear", linear_velocity, 3)
    angular.x, angular.y, angular.z = _finite_floats("twist.twist.angular", angular_velocity, 3)
    pose_cov, twist_cov = [0.0] * 36, [0.0] * 36
    for i, (pv, tv) in enumerate(
        zip(
            _finite_floats("pose.covariance", pose_variance, 6),
            _finite_floats("twist.covariance", twist_variance, 6),
            strict=True,
        )
    ):
        pose_cov[7 * i], twist_cov[7 * i] = pv, tv
    msg.pose.covariance, msg.twist.covariance = pose_cov, twist_cov
    return msg


# --------------------------------------------------------------------------- JointState


class JointStateData(NamedTuple):
    """Plain content of a ``sensor_msgs/JointState`` (empty arrays where not filled)."""

    stamp_ns: int
    names: list[str]
    positions: np.ndarray  # (n,) [rad] or [m]
    velocities: np.ndarray  # (n,) or (0,)
    efforts: np.ndarray  # (n,) or (0,)
    frame_id: str = ""


def joint_state_from_msg(msg: JointState) -> JointStateData:
    """``JointState`` -> :class:`JointStateData`."""
    return JointStateData(
        stamp_to_ns(msg.header.stamp),
        list(msg.name),
        np.array(msg.position, dtype=np.float64),
        np.array(msg.velocity, dtype=np.float64),
        np.array(msg.effort, dtype=np.float64),
        msg.header.frame_id,
    )


def joint_state_to_msg(
    stamp_ns: int,
    names: Sequence[str],
    positions: ArrayLike,
    velocities: ArrayLike | None = None,
    efforts: ArrayLike | None = None,
    frame_id: str = "",
) -> JointState:
    """Build a ``JointState``. velocities/efforts may be omitted (left empty). Refuses NaN/Inf.

    Every non-empty array must have one entry per name.
    """
    n = len(names)
    arrays: dict[str, list[float]] = {}
    for name, value in (("position", positions), ("velocity", velocities), ("effort", efforts)):
        values: list[float] = (
            [] if value is None else np.asarray(value, dtype=np.float64).reshape(-1).tolist()
        )
        if len(values) not in (0, n) or (name == "position" and len(values) != n):
            raise ValueError(f"field '{name}' must have {n} elements (one per name), got {len(values)}")
        if not all(map(math.isfinite, values)):
            require_finite(name, values)  # raises, naming the bad elements
        arrays[name] = values
    msg = JointState()
    _set_header(msg.header, stamp_ns, frame_id)
    msg.name = [str(s) for s in names]
    msg.position = arrays["position"]
    msg.velocity = arrays["velocity"]
    msg.effort = arrays["effort"]
    return msg


# --------------------------------------------------------------------------- generic


def msg_fields(msg: object, prefix: str = "") -> dict[str, float | np.ndarray]:
    """Flatten the numeric (float/int/array) fields of a ROS message, dotted names.

    Useful with :func:`all_finite` / :func:`non_finite_fields` to check an incoming
    message before using it.
    """
    out: dict[str, float | np.ndarray] = {}
    slots = getattr(msg, "get_fields_and_field_types", None)
    if slots is None:
        return out
    for name in slots():
        value = getattr(msg, name)
        key = f"{prefix}{name}"
        if isinstance(value, bool | str | bytes):
            continue
        if isinstance(value, int | float):
            out[key] = float(value)
        elif isinstance(value, np.ndarray) or (
            isinstance(value, Sequence | np.ndarray)
            and len(value) > 0
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        ):
            out[key] = np.asarray(value, dtype=np.float64)
        elif hasattr(value, "get_fields_and_field_types"):
            out.update(msg_fields(value, prefix=f"{key}."))
        elif isinstance(value, Sequence):
            for i, item in enumerate(value):
                if hasattr(item, "get_fields_and_field_types"):
                    out.update(msg_fields(item, prefix=f"{key}[{i}]."))
    return out


def msg_is_finite(msg: object) -> bool:
    """True if every numeric field of ``msg`` (recursively) is finite."""
    return all_finite(msg_fields(msg))


def message_class(msgtype: str) -> type:
    """``"pkg/msg/Name"`` (as in the graph and in bags) -> the rclpy message class.

    Raises ``ImportError`` / ``AttributeError`` if the package is not available.
    """
    parts = msgtype.split("/")
    if len(parts) != 3:
        raise ValueError(f"message type must look like 'pkg/msg/Name', got {msgtype!r}")
    pkg, sub, name = parts
    return getattr(importlib.import_module(f"{pkg}.{sub}"), name)


def worse_level(a: bytes, b: bytes) -> bytes:
    """The worse of two ``DiagnosticStatus`` levels; STALE (3) counts worst, as its value says."""
    return a if ord(a) >= ord(b) else b


def time_origin_ns(start_time: float, now_ns: int) -> int | None:
    """Stamp [ns] of t = 0: ``start_time`` [s] if set, else ``now_ns`` if the clock runs, else None."""
    if start_time > 0.0:
        return round(start_time * NS_PER_S)
    return now_ns if now_ns > 0 else None
