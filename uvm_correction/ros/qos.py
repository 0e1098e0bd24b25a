"""QoS profiles of the pipeline topics.

=====================  ==============  ==================================================
profile                settings        topics
=====================  ==============  ==================================================
``SENSOR_QOS``         best effort,    ``nav/pose``, ``gyro/imu``, ``fps/target``,
                       volatile,       ``truth/vehicle_pose``, ``truth/imu``
                       keep last 5     (high-rate streams: a late sample is worthless,
                                       a newer one follows)
``COMMAND_QOS``        reliable,       ``cmt/target``, ``ipk/joint_command``
                       volatile,       (every command must arrive, in order; 100 deep
                       keep last 100   so that a subscriber stalled for 0.1 s at 1 kHz,
                                       such as a recorder, loses none)
``STATE_QOS``          reliable,       ``joint_states``, ``arm/effector_pose``,
                       volatile,       ``arm/deviation``, ``status``
                       keep last 100   (state for other nodes, recording and reports;
                                       100 deep: after a stall the plant publishes
                                       every 10 ms state it passed, up to 1 s, at once)
``CONTROLLER_QOS``     reliable,       ``ipk`` to ros2_control: ``<controller>/commands``,
                       volatile,       ``<controller>/joint_trajectory``; and the
                       keep last 10    ``joint_states`` subscription of ``ipk``
                                       (rclcpp's system default, what controllers and
                                       the joint_state_broadcaster use; it matches
                                       ``STATE_QOS`` publishers too)
``CLOCK_QOS``          reliable,       ``/clock`` published by ``replay``
                       keep last 1
``LATCHED_QOS``        reliable,       ``fps/program_start`` (the program's t = 0, for
                       transient local, nodes and recorders that start later)
                       keep last 1
=====================  ==============  ==================================================

A reliable subscription does not match a best-effort publisher; a best-effort
subscription matches both. Subscribers of sensor streams therefore use
``SENSOR_QOS`` too. :data:`TOPIC_QOS` maps relative topic names to profiles.
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)


def _keep_last(
    depth: int, reliability: ReliabilityPolicy, durability: DurabilityPolicy = DurabilityPolicy.VOLATILE
) -> QoSProfile:
    """A keep-last profile ``depth`` deep (every profile here keeps the last N)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability, durability=durability
    )


def keep_last(depth: int, *, best_effort: bool, transient_local: bool) -> QoSProfile:
    """A keep-last profile ``depth`` deep: best effort or reliable, transient local or volatile (the
    recorder's and replay's profiles, made from what the publishers offered)."""
    return _keep_last(
        depth,
        ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE,
    )


SENSOR_QOS = _keep_last(5, ReliabilityPolicy.BEST_EFFORT)

COMMAND_QOS = _keep_last(100, ReliabilityPolicy.RELIABLE)

STATE_QOS = _keep_last(100, ReliabilityPolicy.RELIABLE)

CONTROLLER_QOS = _keep_last(10, ReliabilityPolicy.RELIABLE)

CLOCK_QOS = _keep_last(1, ReliabilityPolicy.RELIABLE)

TOPIC_QOS: dict[str, QoSProfile] = {
    "nav/pose": SENSOR_QOS,
    "gyro/imu": SENSOR_QOS,
    "fps/target": SENSOR_QOS,
    "truth/vehicle_pose": SENSOR_QOS,
    "truth/imu": SENSOR_QOS,
    "cmt/target": COMMAND_QOS,
    "ipk/joint_command": COMMAND_QOS,
    "joint_states": STATE_QOS,
    "arm/effector_pose": STATE_QOS,
    "arm/deviation": STATE_QOS,
    "ipk/effector_pose": STATE_QOS,
    "status": STATE_QOS,
}


def qos_for(topic: str) -> QoSProfile:
    """Profile for a pipeline topic (relative or absolute name); ``STATE_QOS`` if unknown."""
    return TOPIC_QOS.get(topic.lstrip("/"), STATE_QOS)


LATCHED_QOS = _keep_last(1, ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
"""``fps/program_start``: one value that a late subscriber must still get."""
TOPIC_QOS["fps/program_start"] = LATCHED_QOS
