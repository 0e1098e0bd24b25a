"""cmt beside a probe node, for the cmt suites: hand-made nav/gyro/odom/fps messages in, cmt/target
and the status kept; a vehicle whose pairing is exact (linear motion, constant body rate)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import make_executor, ros_context, spin_until, wait_for_publishers, wait_for_subscribers
from sensor_msgs.msg import Imu

from uvm_correction.core.correction.transform import correct
from uvm_correction.core.rotation import matrix_from_quaternion, quaternion_from_angles
from uvm_correction.core.vehicle.sensor_sync import integrate_body_rate
from uvm_correction.nodes.cmt import Cmt
from uvm_correction.ros.conversions import imu_to_msg, ns_to_stamp, pose_to_msg
from uvm_correction.ros.qos import COMMAND_QOS, SENSOR_QOS, STATE_QOS

MS = 1_000_000
T0 = 1_000_000_000  # stamps start at 1 s

# A vehicle moving linearly with a constant body rate: interpolation and extrapolation are exact.
PC0 = np.array([0.05, -0.04, 0.03])
PC_VELOCITY = np.array([0.1, -0.05, 0.02])
Q0 = quaternion_from_angles(0.06, 0.04, 0.06)
BODY_RATE = np.array([0.15, -0.1, 0.3])
TARGET = np.array([0.1, 0.2, 1.0])


def vehicle_position(stamp_ns: int) -> np.ndarray:
    return PC0 + PC_VELOCITY * (stamp_ns - T0) / 1e9


def vehicle_quaternion(stamp_ns: int) -> np.ndarray:
    return integrate_body_rate(Q0, BODY_RATE, (stamp_ns - T0) / 1e9)


def raw_pose(stamp_ns: int, frame: str, position: tuple[float, float, float]) -> PoseStamped:
    """A PoseStamped built by hand (the conversion builders refuse NaN)."""
    msg = PoseStamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = position
    msg.pose.orientation.w = 1.0
    return msg


class Harness:
    """cmt beside a probe node that publishes its inputs (those its ``vehicle_input`` takes) and keeps
    its outputs."""

    def __init__(self, cmt: Cmt, probe: Node) -> None:
        self.cmt, self.probe = cmt, probe
        self.world_frame = str(cmt.get_parameter("world_frame").value)
        self.nav = probe.create_publisher(PoseStamped, "nav/pose", SENSOR_QOS)
        self.odom = probe.create_publisher(Odometry, "odom", SENSOR_QOS)
        self.gyro = probe.create_publisher(Imu, "gyro/imu", SENSOR_QOS)
        self.fps = probe.create_publisher(PoseStamped, "fps/target", SENSOR_QOS)
        self.out: list[PoseStamped] = []
        self.status: list[DiagnosticStatus] = []
        out_sub = probe.create_subscription(PoseStamped, "cmt/target", self.out.append, COMMAND_QOS)
        probe.create_subscription(DiagnosticArray, "status", self._on_status, STATE_QOS)
        self.executor = make_executor(probe.context, cmt, probe)
        vehicle = {
            "pose_imu": [self.nav, self.gyro],
            "odometry": [self.odom],
            "odometry_imu": [self.odom, self.gyro],
        }[cmt.vehicle_input]
        assert wait_for_subscribers(self.executor, [*vehicle, self.fps])
        assert wait_for_publishers(self.executor, [out_sub])

    def _on_status(self, msg: DiagnosticArray) -> None:
        self.status.extend(s for s in msg.status if s.name == "cmt")

    def _state(self) -> tuple[Any, ...]:
        sync = self.cmt.sync
        counts = sum(self.cmt.counts.values())
        estimator = self.cmt.estimator.version
        return (sync.newest_position_stamp_ns, sync.newest_attitude_stamp_ns, estimator, counts)

    def send(self, publisher: Any, msg: Any) -> None:
        """Publish and spin until cmt has handled the message."""
        before = self._state()
        publisher.publish(msg)
        assert spin_until(self.executor, lambda: self._state() != before, timeout=5.0), (
            f"cmt to handle the message on {publisher.topic_name}"
        )

    def send_nav(self, stamp_ns: int, position: Any = None, frame: str = "world") -> None:
        p = vehicle_position(stamp_ns) if position is None else position
        self.send(self.nav, pose_to_msg(stamp_ns, frame, p, [0, 0, 0, 1]))

    def send_gyro(self, stamp_ns: int, quaternion: Any = None, frame: str = "body") -> None:
        q = vehicle_quaternion(stamp_ns) if quaternion is None else quaternion
        msg = imu_to_msg(stamp_ns, frame, [0.0, 0.0, 0.0, 1.0], BODY_RATE, [0.0, 0.0, 9.81])
        msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = (float(v) for v in q)
        self.send(self.gyro, msg)

    def send_target(
        self, stamp_ns: int, position: Any = TARGET, frame: str | None = None
    ) -> PoseStamped | None:
        """Send a target (in ``world_frame`` unless ``frame`` says otherwise); return the cmt/target it
        produced, or None if cmt published none for it.

        Whether cmt published is read from its own count, so a slow delivery (a loaded machine, the
        multi-threaded executor) is waited for and never taken for a refused target."""
        count = len(self.out)
        handled, published = self.cmt.counts["targets"], self.cmt.counts["published"]
        frame = self.world_frame if frame is None else frame
        x, y, z = (float(v) for v in position)
        self.fps.publish(raw_pose(stamp_ns, frame, (x, y, z)))
        assert spin_until(self.executor, lambda: self.cmt.counts["targets"] > handled, timeout=5.0), (
            "fps/target not handled"
        )
        if self.cmt.counts["published"] == published:
            return None
        delivered = spin_until(self.executor, lambda: len(self.out) > count, timeout=5.0)
        assert delivered, "cmt/target published but not delivered"
        return self.out[-1]

    def wait_status(self, predicate: Any, timeout: float = 5.0) -> DiagnosticStatus:
        assert spin_until(self.executor, lambda: bool(self.status) and predicate(self.status[-1]), timeout), (
            f"a cmt status matching the test; the last: {self.status[-1] if self.status else 'none'}"
        )
        return self.status[-1]


@contextmanager
def cmt_harness(parameters: dict[str, Any]) -> Iterator[Harness]:
    """cmt with ``parameters`` in a context of its own, and the probe beside it."""
    with ros_context() as ctx:
        cmt = Cmt(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()])
        probe = Node("probe", context=ctx)
        h = Harness(cmt, probe)
        try:
            yield h
        finally:
            h.executor.shutdown()
            cmt.destroy_node()
            probe.destroy_node()


def harness(**parameters: Any) -> AbstractContextManager[Harness]:
    """cmt with ``parameters``; the raw pairing (``vehicle_state: interpolate``) unless they say otherwise,
    because these tests check exact pairing on exact data (test_node_cmt_estimator.py: the estimator)."""
    return cmt_harness({"vehicle_state": "interpolate", **parameters})


def target_position(msg: PoseStamped) -> np.ndarray:
    return np.array([msg.pose.position.x, msg.pose.position.y, msg.pose.position.z])


def corrected_target(stamp_ns: int) -> np.ndarray:
    return correct(TARGET, vehicle_position(stamp_ns), matrix_from_quaternion(vehicle_quaternion(stamp_ns)))
