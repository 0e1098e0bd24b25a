"""nav_gyro_sim in-process: rates, values equal to the motion law at the stamp, frames, noise, remapping."""

from __future__ import annotations

import signal
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import (
    PROCESS_START,
    make_executor,
    ros_context,
    spin_until,
    start_node_process,
    timer_period,
)
from sensor_msgs.msg import Imu

from uvm_correction.core.rotation import angles_from_quaternion, rotation_matrix
from uvm_correction.core.vehicle.motion import SineSeries, SineTerm, VehicleMotion
from uvm_correction.nodes.nav_gyro_sim import EXACT_VARIANCE, NavGyroSim, exact_reading
from uvm_correction.ros.conversions import NS_PER_S, stamp_to_ns
from uvm_correction.ros.params import ParameterError
from uvm_correction.ros.qos import SENSOR_QOS, STATE_QOS

TOPICS = {"nav/pose": PoseStamped, "gyro/imu": Imu, "truth/vehicle_pose": PoseStamped, "truth/imu": Imu}


def _params(**values: Any) -> list[Parameter]:
    return [Parameter(name, value=value) for name, value in values.items()]


class Probe:
    """Subscribes to the simulator's topics and keeps every message with its receive time."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.received: dict[str, list[tuple[Any, int]]] = {topic: [] for topic in TOPICS}
        self.status: list[DiagnosticArray] = []
        for topic, msg_type in TOPICS.items():
            node.create_subscription(msg_type, topic, self._keeper(topic), SENSOR_QOS)
        node.create_subscription(DiagnosticArray, "status", self.status.append, STATE_QOS)

    def _keeper(self, topic: str) -> Callable[[Any], None]:
        def keep(msg: Any) -> None:
            self.received[topic].append((msg, self.node.get_clock().now().nanoseconds))

        return keep

    def count(self, topic: str) -> int:
        return len(self.received[topic])

    def counts(self) -> dict[str, int]:
        return {topic: self.count(topic) for topic in TOPICS} | {"status": len(self.status)}


def run_with_probe(until: Callable[[Probe], bool], **parameters: Any) -> tuple[NavGyroSim, Probe]:
    """nav_gyro_sim with ``parameters`` spun beside a :class:`Probe` until ``until(probe)`` (10 s at most);
    both nodes destroyed, what the probe received kept."""
    with ros_context() as ctx:
        sim = NavGyroSim(context=ctx, parameter_overrides=_params(**parameters))
        probe = Probe(Node("probe", context=ctx))
        executor = make_executor(ctx, sim, probe.node)
        try:
            # at most ~1 s: the first status (1 Hz) and a few dozen samples at 20-100 Hz
            assert spin_until(executor, lambda: until(probe), timeout=10.0), f"received only {probe.counts()}"
        finally:
            executor.shutdown()
            sim.destroy_node()
            probe.node.destroy_node()
    return sim, probe


def _stamp_spacing(messages: list[tuple[Any, int]]) -> float:
    """The timer period [s] the stamps show (:func:`ros_helpers.timer_period`)."""
    return timer_period([stamp_to_ns(m.header.stamp) for m, _ in messages])


def _expected(motion: VehicleMotion, t: float) -> dict[str, np.ndarray]:
    s = motion.sample([t])
    rotation = rotation_matrix(*s.angles[0])
    return {
        "position": s.position[0],
        "angles": s.angles[0],
        "rates": s.angular_velocity_body()[0],
        "force": rotation.T @ (s.acceleration[0] + np.array([0.0, 0.0, 9.81])),
    }


def test_publishes_the_motion_law_at_its_rates_in_the_configured_frames() -> None:
    start_time = time.time() - 5.0  # the scenario is 5 s old: t ~ 5 s
    sim, probe = run_with_probe(
        lambda probe: probe.count("nav/pose") >= 8 and probe.count("truth/imu") >= 10 and bool(probe.status),
        nav_rate=20.0,
        gyro_rate=100.0,
        truth_rate=50.0,
        start_time=start_time,
        world_frame="test_world",
        body_frame="test_body",
    )

    assert sim.time_origin_ns == round(start_time * NS_PER_S)
    for topic, rate in (("nav/pose", 20.0), ("gyro/imu", 100.0), ("truth/imu", 50.0)):
        assert _stamp_spacing(probe.received[topic]) == pytest.approx(1 / rate, rel=0.1), topic

    motion = VehicleMotion.paper()
    for msg, _ in probe.received["nav/pose"]:
        assert msg.header.frame_id == "test_world"
        e = _expected(motion, sim.scenario_time(stamp_to_ns(msg.header.stamp)))
        p = msg.pose.position
        np.testing.assert_allclose([p.x, p.y, p.z], e["position"], rtol=0, atol=1e-12)
        o = msg.pose.orientation
        assert (o.x, o.y, o.z, o.w) == (0.0, 0.0, 0.0, 1.0)
    for topic in ("gyro/imu", "truth/imu"):
        for msg, _ in probe.received[topic]:
            assert msg.header.frame_id == "test_body"
            e = _expected(motion, sim.scenario_time(stamp_to_ns(msg.header.stamp)))
            o = msg.orientation
            np.testing.assert_allclose(angles_from_quaternion([o.x, o.y, o.z, o.w]), e["angles"], atol=1e-9)
            w, a = msg.angular_velocity, msg.linear_acceleration
            np.testing.assert_allclose([w.x, w.y, w.z], e["rates"], rtol=0, atol=1e-12)
            np.testing.assert_allclose([a.x, a.y, a.z], e["force"], rtol=0, atol=1e-9)
            np.testing.assert_allclose(
                np.diag(np.reshape(msg.orientation_covariance, (3, 3))), EXACT_VARIANCE
            )
    for msg, _ in probe.received["truth/vehicle_pose"]:
        assert msg.header.frame_id == "test_world"
        e = _expected(motion, sim.scenario_time(stamp_to_ns(msg.header.stamp)))
        o = msg.pose.orientation
        np.testing.assert_allclose(angles_from_quaternion([o.x, o.y, o.z, o.w]), e["angles"], atol=1e-9)
    # A vehicle at rest reads +g on body Z: check the sign convention once, independently of the law.
    assert 9.0 < probe.received["truth/imu"][0][0].linear_acceleration.z < 10.5
    status = probe.status[-1].status[0]
    assert status.name == "nav_gyro_sim" and status.level == DiagnosticStatus.OK


def test_custom_motion_noise_and_latency() -> None:
    sim, probe = run_with_probe(
        lambda probe: probe.count("nav/pose") >= 30,
        nav_rate=100.0,
        gyro_rate=100.0,
        truth_rate=20.0,
        start_time=time.time() - 2.0,
        position_noise=0.01,
        rate_noise=0.001,
        latency=0.1,
        seed=7,
        **{
            "motion.x.amplitudes": [0.1, 0.02],
            "motion.x.angular_frequencies": [1.0, 3.0],
            "motion.x.phases": [],
            "motion.z.offset": -0.5,
        },
    )

    paper = VehicleMotion.paper()
    motion = VehicleMotion(
        x=SineSeries(terms=(SineTerm(0.1, 1.0), SineTerm(0.02, 3.0))),
        y=paper.y,
        z=SineSeries(offset=-0.5, terms=paper.z.terms),
        alpha=paper.alpha,
        beta=paper.beta,
        gamma=paper.gamma,
    )
    errors, delays = [], []
    for msg, received_ns in probe.received["nav/pose"]:
        stamp = stamp_to_ns(msg.header.stamp)
        p = msg.pose.position
        errors.append(np.array([p.x, p.y, p.z]) - _expected(motion, sim.scenario_time(stamp))["position"])
        delays.append((received_ns - stamp) / NS_PER_S)
    errors_array = np.array(errors)
    assert 0.005 < float(np.std(errors_array)) < 0.02  # noise of 0.01 m is there ...
    assert abs(float(np.mean(errors_array))) < 0.005  # ... and centred on the motion law
    assert min(delays) >= 0.1 - 1e-3  # published latency after the stamp
    for msg, _ in probe.received["truth/vehicle_pose"]:  # truth is exact
        p = msg.pose.position
        e = _expected(motion, sim.scenario_time(stamp_to_ns(msg.header.stamp)))["position"]
        np.testing.assert_allclose([p.x, p.y, p.z], e, rtol=0, atol=1e-12)
    gyro = probe.received["gyro/imu"][0][0]
    np.testing.assert_allclose(np.diag(np.reshape(gyro.angular_velocity_covariance, (3, 3))), 1e-6)


def test_mismatched_motion_lists_are_a_start_up_error() -> None:
    with ros_context() as ctx, pytest.raises(ParameterError, match=r"motion\.y\.amplitudes"):
        NavGyroSim(
            context=ctx,
            parameter_overrides=_params(
                **{"motion.y.amplitudes": [0.1, 0.2], "motion.y.angular_frequencies": [1.0]}
            ),
        )


def test_remapped_topic_in_a_separate_process() -> None:
    process = start_node_process(
        "uvm_correction.nodes.nav_gyro_sim",
        ["-r", "nav/pose:=/my/nav", "-p", "gyro_rate:=10.0", "-p", "truth_rate:=10.0"],
    )
    try:
        with ros_context() as ctx:
            probe = Node("probe", context=ctx)
            remapped: list[PoseStamped] = []
            default: list[PoseStamped] = []
            probe.create_subscription(PoseStamped, "/my/nav", remapped.append, SENSOR_QOS)
            probe.create_subscription(PoseStamped, "/nav/pose", default.append, SENSOR_QOS)
            executor = make_executor(ctx, probe)
            try:
                # a process start, then 5 fixes at 50 Hz
                assert spin_until(executor, lambda: len(remapped) >= 5, timeout=PROCESS_START), (
                    "5 nav/pose from the process on the remapped /my/nav"
                )
                assert not default  # in the same time the default name would have had as many
                assert remapped[0].header.frame_id == "world"
            finally:
                executor.shutdown()
                probe.destroy_node()
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=10.0) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()


def test_exact_reading_is_the_motion_law() -> None:
    motion = VehicleMotion.paper()
    for t in (-3.0, 0.0, 1.234, 5.0, 1e4):
        reading, e = exact_reading(motion, t, 9.81), _expected(motion, t)
        for name, value in (("position", reading.position), ("angles", reading.angles)):
            np.testing.assert_allclose(value, e[name], rtol=0, atol=1e-15)
        np.testing.assert_allclose(reading.rates, e["rates"], rtol=0, atol=1e-15)
        np.testing.assert_allclose(reading.force, e["force"], rtol=0, atol=1e-13)
        np.testing.assert_allclose(angles_from_quaternion(reading.quaternion), e["angles"], atol=1e-12)
        assert reading.quaternion[3] >= 0.0


def test_timers_of_one_stamp_share_one_reading_and_keep_the_noise_off_the_truth() -> None:
    with ros_context() as ctx:
        sim = NavGyroSim(
            context=ctx,
            parameter_overrides=_params(
                start_time=1.0, position_noise=0.01, attitude_noise=0.01, rate_noise=0.001
            ),
        )
        try:
            published: dict[str, list[Any]] = {topic: [] for topic in TOPICS}
            for publisher in (sim._nav_pub, sim._gyro_pub, sim._truth_pose_pub, sim._truth_imu_pub):
                # Kept instead of sent: the test reads what one tick publishes, with no DDS in between.
                publisher.publish = published[publisher.topic_name.lstrip("/")].append  # type: ignore[method-assign]
            stamp = 3 * NS_PER_S + 1234
            # One tick under sim time: every timer asks for the same stamp.
            sim._stamp = lambda delay_ns: stamp  # type: ignore[method-assign]  # the tick's one stamp
            for _ in range(2):
                sim._on_nav_timer()
                sim._on_gyro_timer()
                sim._on_truth_timer()
            assert sim._reading(stamp) is sim._reading(stamp)
        finally:
            sim.destroy_node()

    e = _expected(VehicleMotion.paper(), 2.0 + 1234e-9)
    assert all(len(messages) == 2 for messages in published.values())
    for pose, imu in zip(published["truth/vehicle_pose"], published["truth/imu"], strict=True):
        p, w, a = pose.pose.position, imu.angular_velocity, imu.linear_acceleration
        np.testing.assert_allclose([p.x, p.y, p.z], e["position"], rtol=0, atol=1e-15)
        o = imu.orientation
        np.testing.assert_allclose(angles_from_quaternion([o.x, o.y, o.z, o.w]), e["angles"], atol=1e-12)
        np.testing.assert_allclose([w.x, w.y, w.z], e["rates"], rtol=0, atol=1e-15)
        np.testing.assert_allclose([a.x, a.y, a.z], e["force"], rtol=0, atol=1e-13)
    navs = [[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in published["nav/pose"]]
    gyro_rates = [
        [m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z] for m in published["gyro/imu"]
    ]
    for noisy, exact in ((navs, e["position"]), (gyro_rates, e["rates"])):  # fresh noise on each message
        assert not np.allclose(noisy[0], exact, rtol=0, atol=1e-6) and not np.allclose(noisy[0], noisy[1])
