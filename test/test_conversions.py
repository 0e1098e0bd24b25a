"""Message <-> plain number conversions; builders refuse NaN/Inf."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, JointState

from uvm_correction.ros.conversions import (
    all_finite,
    imu_from_msg,
    imu_to_msg,
    joint_state_from_msg,
    joint_state_to_msg,
    message_class,
    msg_fields,
    msg_is_finite,
    non_finite_fields,
    ns_to_stamp,
    pose_from_msg,
    pose_to_msg,
    stamp_to_ns,
)


@pytest.mark.parametrize("ns", [0, 1, 999_999_999, 1_000_000_000, 1_700_000_000_123_456_789])
def test_stamp_round_trip(ns: int) -> None:
    stamp = ns_to_stamp(ns)
    assert 0 <= stamp.nanosec < 1_000_000_000
    assert stamp_to_ns(stamp) == ns


def test_stamp_refuses_negative() -> None:
    with pytest.raises(ValueError, match="stamp"):
        ns_to_stamp(-1)
    assert stamp_to_ns(Time(sec=3, nanosec=5)) == 3_000_000_005


def test_pose_round_trip_through_cdr() -> None:
    pos = np.array([1.5, -2.25, 3.0])
    quat = np.array([0.0, 0.0, math.sin(0.25), math.cos(0.25)])
    msg = pose_to_msg(12_345_678_901, "world", pos, quat)
    back = deserialize_message(serialize_message(msg), type(msg))
    stamp_ns, frame, p, q = pose_from_msg(back)
    assert stamp_ns == 12_345_678_901 and frame == "world"
    np.testing.assert_array_equal(p, pos)
    np.testing.assert_array_equal(q, quat)
    assert p.shape == (3,) and q.shape == (4,)


def test_imu_round_trip() -> None:
    cov = np.arange(9, dtype=float) * 0.01
    msg = imu_to_msg(5, "imu", [0, 0, 0, 1], [0.1, 0.2, 0.3], [0.0, 0.0, 9.81], cov, cov * 2, -np.ones(9))
    back = imu_from_msg(deserialize_message(serialize_message(msg), Imu))
    assert back.stamp_ns == 5 and back.frame_id == "imu"
    np.testing.assert_array_equal(back.quaternion, [0, 0, 0, 1])
    np.testing.assert_array_equal(back.angular_velocity, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(back.linear_acceleration, [0.0, 0.0, 9.81])
    np.testing.assert_array_equal(back.orientation_covariance, cov)
    np.testing.assert_array_equal(back.angular_velocity_covariance, cov * 2)
    np.testing.assert_array_equal(back.linear_acceleration_covariance, -np.ones(9))
    default = imu_from_msg(imu_to_msg(0, "", [0, 0, 0, 1], [0, 0, 0], [0, 0, 0]))
    np.testing.assert_array_equal(default.orientation_covariance, np.zeros(9))


def test_joint_state_round_trip() -> None:
    names = ["waist", "shoulder", "elbow"]
    msg = joint_state_to_msg(42, names, [0.1, 0.2, 0.3], [1.0, 2.0, 3.0])
    back = joint_state_from_msg(deserialize_message(serialize_message(msg), JointState))
    assert back.stamp_ns == 42 and back.names == names
    np.testing.assert_array_equal(back.positions, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(back.velocities, [1.0, 2.0, 3.0])
    assert back.efforts.shape == (0,)


def test_joint_state_refuses_wrong_length() -> None:
    with pytest.raises(ValueError, match="velocity"):
        joint_state_to_msg(0, ["a", "b"], [0.0, 0.0], [1.0])
    with pytest.raises(ValueError, match="position"):
        joint_state_to_msg(0, ["a", "b"], [0.0])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_builders_refuse_non_finite_naming_the_field(bad: float) -> None:
    with pytest.raises(ValueError, match=r"'pose\.position'"):
        pose_to_msg(0, "w", [0.0, bad, 0.0], [0, 0, 0, 1])
    with pytest.raises(ValueError, match=r"'pose\.orientation'"):
        pose_to_msg(0, "w", [0.0, 0.0, 0.0], [0, 0, bad, 1])
    with pytest.raises(ValueError, match="'angular_velocity'"):
        imu_to_msg(0, "", [0, 0, 0, 1], [bad, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="'linear_acceleration_covariance'"):
        imu_to_msg(0, "", [0, 0, 0, 1], [0, 0, 0], [0, 0, 0], None, None, [bad] * 9)
    with pytest.raises(ValueError, match="'effort'"):
        joint_state_to_msg(0, ["a"], [0.0], [0.0], [bad])


def test_shape_errors_name_the_field() -> None:
    with pytest.raises(ValueError, match=r"'pose\.position' must have 3"):
        pose_to_msg(0, "w", [0.0, 0.0], [0, 0, 0, 1])


def test_finite_helpers() -> None:
    assert all_finite({"a": 1.0, "b": np.zeros(3)})
    assert not all_finite([1.0, np.array([0.0, math.nan])])
    assert non_finite_fields({"a": 1.0, "b": [0.0, math.inf]}) == ["b"]
    msg = pose_to_msg(0, "w", [1, 2, 3], [0, 0, 0, 1])
    fields = msg_fields(msg)
    assert fields["pose.position.y"] == 2.0
    assert msg_is_finite(msg)
    msg.pose.position.y = math.nan  # a received message may carry NaN
    assert not msg_is_finite(msg)
    assert non_finite_fields(msg_fields(msg)) == ["pose.position.y"]
    js = JointState(name=["a"], position=[math.inf])
    assert not msg_is_finite(js)


def test_message_class() -> None:
    assert message_class("sensor_msgs/msg/JointState") is JointState
    with pytest.raises(ValueError):
        message_class("JointState")
    with pytest.raises(ImportError):
        message_class("no_such_pkg/msg/Thing")
