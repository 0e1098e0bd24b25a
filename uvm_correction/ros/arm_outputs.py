"""The arm-command messages of ``ipk``: its own JointState, and the two ros2_control controllers' inputs.

=====================  ============================  ===========================================
output (``outputs``)   message                       topic (parameter)
=====================  ============================  ===========================================
``joint_state``        sensor_msgs/JointState        ``ipk/joint_command`` (COMMAND QoS)
``forward_command``    std_msgs/Float64MultiArray    ``forward_command_topic`` (CONTROLLER QoS)
``joint_trajectory``   trajectory_msgs/              ``joint_trajectory_topic`` (CONTROLLER QoS)
                       JointTrajectory
=====================  ============================  ===========================================

A ``forward_command_controller`` checks only the array's length against its
``joints`` list (a wrong length is logged and ignored) and holds the last
command for ever. A JointTrajectoryController starts a trajectory whose header
stamp is zero at once and replaces the one it is following; the single point
carries positions only, because Jazzy's JTC refuses a trajectory that ends with
a non-zero velocity (``allow_nonzero_velocity_at_trajectory_end`` false by default).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from builtin_interfaces.msg import Duration
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from uvm_correction.core.rotation import canonical_quaternion

OUTPUTS = ("joint_state", "forward_command", "joint_trajectory")
FORWARD_INTERFACES = ("position", "velocity")


def finite(values: Sequence[float]) -> bool:
    """True if every value is finite."""
    return all(map(math.isfinite, values))


def forward_command_msg(values: Sequence[float]) -> Float64MultiArray:
    """A ``forward_command_controller`` command: ``values`` in its ``joints`` order, no layout."""
    msg = Float64MultiArray()
    msg.data = [float(v) for v in values]
    return msg


def duration_msg(seconds: float) -> Duration:
    """``builtin_interfaces/Duration`` of ``seconds`` >= 0."""
    ns = round(seconds * 1e9)
    msg = Duration()
    msg.sec, msg.nanosec = divmod(ns, 1_000_000_000)
    return msg


def joint_trajectory_msg(names: Sequence[str], positions: Sequence[float], lead: float) -> JointTrajectory:
    """One point at ``lead`` [s] from now (header stamp zero: the controller starts it on receipt)."""
    point = JointTrajectoryPoint()
    point.positions = [float(v) for v in positions]
    point.time_from_start = duration_msg(lead)
    msg = JointTrajectory()
    msg.joint_names = [str(n) for n in names]
    msg.points = [point]
    return msg


def quaternion_of(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w), w >= 0, of a rotation matrix."""
    coeffs = np.array(pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs(), dtype=float)
    result: np.ndarray = canonical_quaternion(coeffs / np.linalg.norm(coeffs))
    return result
