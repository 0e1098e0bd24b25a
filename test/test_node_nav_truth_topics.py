"""nav_gyro_sim with ``truth_source: topics``: a simulated vehicle's truth/* through the sensor model."""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from ros_helpers import make_executor, ros_context, spin_until
from sensor_msgs.msg import Imu
from test_node_nav_gyro_sim import Probe, _params

from uvm_correction.core.rotation import angles_from_quaternion
from uvm_correction.core.vehicle.motion import VehicleMotion
from uvm_correction.nodes.nav_gyro_sim import NavGyroSim, exact_reading
from uvm_correction.ros.conversions import NS_PER_S, imu_to_msg, pose_to_msg, stamp_to_ns
from uvm_correction.ros.qos import SENSOR_QOS

ZERO_COVARIANCE = np.zeros(9)


class TruthFeeder:
    """Publishes the paper's motion law on truth/* at 200 Hz, stamped now (as a simulated vehicle does),
    and one message in a wrong frame first."""

    def __init__(self, node: Node, origin_ns: int) -> None:
        self.node = node
        self.origin_ns = origin_ns
        self.motion = VehicleMotion.paper()
        self.pose_pub = node.create_publisher(PoseStamped, "truth/vehicle_pose", SENSOR_QOS)
        self.imu_pub = node.create_publisher(Imu, "truth/imu", SENSOR_QOS)
        self.sent = 0
        node.create_timer(0.005, self._tick)

    def reading_at(self, stamp_ns: int):  # type: ignore[no-untyped-def]
        return exact_reading(self.motion, (stamp_ns - self.origin_ns) / NS_PER_S, 9.81)

    def _tick(self) -> None:
        now = self.node.get_clock().now().nanoseconds
        r = self.reading_at(now)
        frame = "wrong" if self.sent == 0 else "world"
        self.pose_pub.publish(pose_to_msg(now, frame, r.position, r.quaternion))
        self.imu_pub.publish(
            imu_to_msg(
                now, "body", r.quaternion, r.rates, r.force, ZERO_COVARIANCE, ZERO_COVARIANCE, ZERO_COVARIANCE
            )
        )
        self.sent += 1


def test_nav_and_gyro_sample_the_truth_topics_and_publish_no_truth_of_their_own() -> None:
    with ros_context() as ctx:
        sim = NavGyroSim(
            context=ctx,
            parameter_overrides=_params(truth_source="topics", nav_rate=20.0, gyro_rate=100.0, latency=0.02),
        )
        feeder = TruthFeeder(Node("feeder", context=ctx), time.time_ns() - 3 * NS_PER_S)
        probe = Probe(Node("probe", context=ctx))
        executor = make_executor(ctx, sim, feeder.node, probe.node)
        try:
            assert spin_until(
                executor,
                lambda: (
                    probe.count("nav/pose") >= 10 and probe.count("gyro/imu") >= 40 and bool(probe.status)
                ),
                timeout=10.0,
            ), f"received only {probe.counts()}"
            # Only the feeder publishes the truth: the node made no publisher of its own.
            assert sim.count_publishers("truth/vehicle_pose") == 1
            assert sim.count_publishers("truth/imu") == 1
        finally:
            executor.shutdown()
            sim.destroy_node()
            feeder.node.destroy_node()
            probe.node.destroy_node()
    assert "truth/vehicle_pose" not in sim.counts
    assert sim.truth_refused >= 1  # the message in a wrong frame
    worst_position = worst_angle = worst_rate = 0.0
    for msg, _ in probe.received["nav/pose"]:
        exact = feeder.reading_at(stamp_to_ns(msg.header.stamp))
        p = msg.pose.position
        worst_position = max(worst_position, float(np.abs(np.array([p.x, p.y, p.z]) - exact.position).max()))
    for msg, _ in probe.received["gyro/imu"]:
        exact = feeder.reading_at(stamp_to_ns(msg.header.stamp))
        o, w = msg.orientation, msg.angular_velocity
        angles = np.array([float(a) for a in angles_from_quaternion([o.x, o.y, o.z, o.w])])
        worst_angle = max(worst_angle, float(np.abs(angles - exact.angles).max()))
        worst_rate = max(worst_rate, float(np.abs(np.array([w.x, w.y, w.z]) - exact.rates).max()))
    # Noise-free sensors 20 ms late: the truth interpolated between its 5 ms samples (measured
    # 2.1e-6 m, 1.0e-5 to 1.3e-5 rad, 1.1e-5 to 1.2e-5 rad/s: the paper's motion's curvature).
    # Without the latency the newest sample is extrapolated by the feeder's scheduling lag:
    # 8e-6 to 7e-5 m, 4e-5 to 1.6e-4 rad measured, depending on the load.
    assert worst_position < 6e-6
    assert worst_angle < 4e-5
    assert worst_rate < 4e-5
    assert probe.status[-1].status[0].level == DiagnosticStatus.OK


def test_no_truth_yet_is_a_warn_status_and_no_sample() -> None:
    with ros_context() as ctx:
        sim = NavGyroSim(context=ctx, parameter_overrides=_params(truth_source="topics"))
        probe = Probe(Node("probe", context=ctx))
        executor = make_executor(ctx, sim, probe.node)
        try:
            assert spin_until(
                executor,
                lambda: any(s.status[0].level == DiagnosticStatus.WARN for s in probe.status),
                timeout=8.0,
            ), "no WARN status without truth"
        finally:
            executor.shutdown()
            sim.destroy_node()
            probe.node.destroy_node()
    assert probe.count("nav/pose") == 0 and probe.count("gyro/imu") == 0
    warn = next(s.status[0] for s in probe.status if s.status[0].level == DiagnosticStatus.WARN)
    assert "waiting for" in warn.message and "truth/vehicle_pose" in warn.message
