"""cmt with the vehicle-state estimator (``vehicle_state: estimator``, the default), in-process.

The sensor model's streams of the paper's motion are sent as nav/pose and gyro/imu messages in
delivery order; targets are stamped at delivery time, so every correction is a prediction past
the newest sample (the latency compensation) through the node's real message path.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from cmt_harness import MS, Harness, harness
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from ros_helpers import spin_until, wait_for_subscribers
from test_node_cmt_odometry import _call

from uvm_correction.core.correction.transform import correct
from uvm_correction.core.rotation import matrix_from_quaternion
from uvm_correction.core.vehicle.motion import VehicleMotion
from uvm_correction.core.vehicle.sensor_model import (
    ImuSample,
    PositionFix,
    SensorParameters,
    load_sensor_preset,
    sensor_streams,
)
from uvm_correction.nodes import cmt as cmt_module
from uvm_correction.ros.conversions import imu_to_msg, pose_to_msg, stamp_to_ns
from uvm_correction.ros.qos import COMMAND_QOS

MOTION = VehicleMotion.paper()
TARGET = np.array([0.1, 0.2, 1.0])


def _diag(variance: tuple[float, float, float]) -> list[float]:
    return [variance[0], 0.0, 0.0, 0.0, variance[1], 0.0, 0.0, 0.0, variance[2]]


def feed(
    h: Harness, sensors: SensorParameters, end: float, *, target_every: int = 0, start: float = 0.01
) -> list[tuple[int, float]]:
    """Send the streams of [start, end] s (stamp 0 means unset) in delivery order; with ``target_every``
    send a target stamped at the delivery time after every that many samples; return
    (stamp, |output - exact|) per output."""
    errors: list[tuple[int, float]] = []
    for k, sample in enumerate(sensor_streams(sensors, MOTION, start, end).deliveries()):
        if isinstance(sample, PositionFix):
            h.send(h.nav, pose_to_msg(sample.stamp_ns, "world", sample.position, [0, 0, 0, 1]))
        else:
            assert isinstance(sample, ImuSample)
            msg = imu_to_msg(
                sample.stamp_ns,
                "body",
                sample.quaternion,
                sample.angular_velocity,
                sample.specific_force,
                _diag(sample.orientation_variance),
                _diag(sample.rate_variance),
                _diag(sample.force_variance),
            )
            h.send(h.gyro, msg)
        if target_every and k % target_every == 0 and k > 0:
            out = h.send_target(sample.delivery_ns, position=TARGET)
            if out is not None:
                stamp = stamp_to_ns(out.header.stamp)
                s = MOTION.sample([stamp / 1e9])
                exact = correct(TARGET, s.position[0], s.rotation()[0])
                p = out.pose.position
                errors.append((stamp, float(np.linalg.norm(np.array([p.x, p.y, p.z]) - exact))))
    return errors


def test_late_samples_are_predicted_to_the_target_stamp() -> None:
    sensors = SensorParameters(nav_rate=50.0, gyro_rate=100.0, latency=0.05)
    with harness(vehicle_state="estimator") as h:
        errors = feed(h, sensors, 1.5, target_every=3)
    settled = [e for stamp, e in errors if stamp > 0.5e9]
    assert len(settled) >= 50
    # Each target is 50 ms past the newest sample. Measured 0.11 mm at worst after 0.5 s; the same
    # targets corrected with 50 ms old poses (no prediction) are 3.8-11.5 mm off.
    assert max(settled) < 0.3e-3, max(settled)


def test_an_outlier_fix_is_gated_and_does_not_move_the_correction() -> None:
    sensors = dataclasses.replace(load_sensor_preset("dvl_ins"), latency=0.0, latency_jitter=0.0)
    with harness(vehicle_state="estimator", sensor_preset="dvl_ins") as h:
        feed(h, sensors, 1.0)
        stamp = 1_000 * MS
        before = h.send_target(stamp + 1 * MS, position=TARGET)
        s = MOTION.sample([stamp / 1e9])
        outlier = s.position[0] + np.array([1.0, 0.0, 0.0])
        h.send(h.nav, pose_to_msg(stamp + 2 * MS, "world", outlier, [0, 0, 0, 1]))
        after = h.send_target(stamp + 3 * MS, position=TARGET)
        assert h.cmt.counts["gated samples"] == 1
        assert h.cmt.counts["rejected input"] == 0
    assert before is not None and after is not None
    moved = np.linalg.norm(
        np.array(
            [after.pose.position.x - before.pose.position.x, after.pose.position.y - before.pose.position.y]
        )
    )
    assert moved < 1e-3  # 2 ms of drift, not the 1 m of the outlier


def test_an_uncertain_vehicle_state_weights_the_correction_down_and_warns() -> None:
    # Fixes 0.5 m accurate (and said to be: the estimator learns the fixes' noise, so a figure the
    # data contradict would not do): the estimate's std (~0.1 m) is as large as the drift it would
    # remove (~0.1 m), so the correction is shrunk towards none.
    sensors = SensorParameters(nav_rate=10.0, gyro_rate=100.0, position_noise=0.5)
    with harness(vehicle_state="estimator", position_noise=0.5) as h:
        feed(h, sensors, 1.0)
        out = h.send_target(1_005 * MS, position=TARGET)
        status = h.wait_status(lambda s: "uncertain vehicle state" in s.message)
    assert out is not None
    assert status.level == DiagnosticStatus.WARN
    weight = float({kv.key: kv.value for kv in status.values}["correction weight"])
    assert 0.0 < weight < 0.9
    values = {kv.key: kv.value for kv in status.values}
    s = MOTION.sample([1.005])
    full = correct(TARGET, s.position[0], s.rotation()[0])
    p = np.array([out.pose.position.x, out.pose.position.y, out.pose.position.z])
    # The published target is P plus the weight times the estimated correction, and that is the
    # true one within what the estimate's std explains (3 sigma at the 1 m lever).
    estimated = (p - TARGET) / weight
    sigma = float(values["estimate position std [m]"]) + float(values["estimate attitude std [rad]"])
    assert np.linalg.norm(estimated - (full - TARGET)) < 3.0 * sigma


def test_a_silent_imu_stops_the_corrected_stream() -> None:
    sensors = SensorParameters(nav_rate=50.0, gyro_rate=100.0)
    with harness(vehicle_state="estimator", sensor_timeout=0.2) as h:
        feed(h, sensors, 0.5)
        assert h.send_target(510 * MS, position=TARGET) is not None
        assert h.send_target(800 * MS, position=TARGET) is None  # 0.3 s past the newest sample
        status = h.wait_status(lambda s: s.level == DiagnosticStatus.STALE)
    assert "vehicle state unknown" in status.message


DVL_INS_CLASS = SensorParameters(
    nav_rate=10.0, gyro_rate=100.0, position_noise=0.002, attitude_noise=0.0002, acceleration_noise=0.02
)
"""docs/estimator.md's DVL-aided-INS class stream (no delay: the test feeds in delivery order)."""


def test_a_stated_fix_noise_the_data_contradict_is_warned_about_once_and_does_not_hold_the_start() -> None:
    warnings: list[str] = []
    with harness(vehicle_state="estimator", position_noise=0.0004) as h:  # 5x too low
        logger = h.cmt.get_logger()
        original = logger.warning

        def kept(text: str, *args: Any, **kwargs: Any) -> bool:
            warnings.append(str(text))
            return bool(original(text, *args, **kwargs))

        logger.warning = kept  # the warnings this test reads
        feed(h, DVL_INS_CLASS, 4.0)
        # the watch sees the disagreement at each status (1 Hz and on change) and warns after 3 s of it
        assert spin_until(h.executor, lambda: "fix" in h.cmt.noise_watch.warned, timeout=15.0), (
            "no warning about position_noise"
        )
        feed(h, DVL_INS_CLASS, 4.25, start=4.005)  # fixes 3 s after the first ones: the std settled
        out = h.send_target(4_251 * MS, position=TARGET)
        assert out is not None
        assert h.cmt._not_ready() is None, h.cmt._not_ready()
        values = {kv.key: kv.value for kv in h.wait_status(lambda s: True).values}
    said = [w for w in warnings if "position_noise" in w]
    assert len(said) == 1, warnings  # once
    assert "parameter position_noise states a fix noise of 0.0004 m" in said[0]
    assert values["fix noise stated [m]"] == "0.0004 (parameter position_noise)"
    learned = [float(v) for v in values["fix noise learned [m]"].split(" +- ")[0].split()]
    # Measured 1.40, 1.87, 2.23 mm per axis (38 samples: a 16 % std of the std each), 1.87 mm pooled.
    assert all(0.001 < v < 0.003 for v in learned), values["fix noise learned [m]"]
    pooled = float(np.sqrt(np.mean(np.square(learned))))
    assert abs(pooled / 0.002 - 1.0) < 0.2, pooled


def test_readiness_names_the_noise_learning_and_stops_waiting_for_it_at_the_deadline(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    with harness(vehicle_state="estimator") as h:  # told nothing about the fixes
        feed(h, DVL_INS_CLASS, 0.8)  # 8 fixes: 6 difference samples of the 20 that settle it
        assert h.send_target(801 * MS, position=TARGET) is not None
        reason = h.cmt._not_ready()
        assert reason is not None and "learning the noise of the /nav/pose fixes" in reason, reason
        first = h.cmt._first_fix_ns
        assert first is not None
        monkeypatch.setattr(cmt_module, "READY_DEADLINE", 1.0)  # 10 s in the node: 1 s here
        clock = h.cmt.get_clock()
        assert spin_until(h.executor, lambda: clock.now().nanoseconds - first > 1.2e9, timeout=10.0), (
            "node clock did not pass the deadline"
        )
        assert h.send_target(802 * MS, position=TARGET) is not None
        late = h.cmt._not_ready()
        assert late is None or "learning" not in late, late


def test_hold_takes_the_vehicle_as_a_target_would_and_refuses_a_stale_estimate() -> None:
    """cmt/hold and the targets share one choice of vehicle state: the estimator's here, refused
    past sensor_timeout for both."""
    sensors = SensorParameters(nav_rate=50.0, gyro_rate=100.0)
    with harness(vehicle_state="estimator", sensor_timeout=0.2) as h:
        probe = Node("hold_probe", context=h.cmt.context)
        h.executor.add_node(probe)
        effector = probe.create_publisher(PoseStamped, "ipk/effector_pose", COMMAND_QOS)
        assert wait_for_subscribers(h.executor, [effector])
        feed(h, sensors, 0.5)
        lever = (0.3, 0.5, -0.2)  # the effector in the body frame

        def latch_at(stamp_ns: int) -> None:
            before = h.cmt._effector
            effector.publish(pose_to_msg(stamp_ns, h.cmt.body_frame, lever, [0, 0, 0, 1]))
            assert spin_until(h.executor, lambda: h.cmt._effector is not before, 5.0), (
                "cmt to take ipk/effector_pose"
            )

        latch_at(800 * MS)  # 0.3 s past the newest sample: a target stamped there is not corrected
        answer = _call(h, probe, "cmt/hold")
        assert not answer.success and "vehicle state unknown" in answer.message, answer.message
        assert h.send_target(800 * MS, position=TARGET) is None
        latch_at(490 * MS)
        answer = _call(h, probe, "cmt/hold")
        assert answer.success, answer.message
        state = h.cmt.estimator.estimate(490 * MS)
        assert state is not None and h.cmt._hold is not None
        world = np.asarray(state.position) + matrix_from_quaternion(state.quaternion) @ np.asarray(lever)
        np.testing.assert_allclose(h.cmt._hold[0], world, rtol=0, atol=1e-12)
        probe.destroy_node()


def test_the_loop_safe_rate_tracker_keeps_the_trackers_bandwidth_within_the_imus_latency() -> None:
    # dvl_ins: a 50 ms IMU at 200 Hz with 0.5 mrad/s per sample: R dt / tau^4 = 2e-4 rad^2/s^5, the
    # offline runner's bound on a free vehicle; off (the default) the tracker keeps its 1 rad^2/s^5.
    values = {spec.name: spec.default for spec in cmt_module.PARAMETERS}
    values["sensor_preset"] = "dvl_ins"
    default, _ = cmt_module.estimator_from_parameters(cmt_module.ParameterValues(values))
    values["loop_safe_rate_tracker"] = True
    bounded, _ = cmt_module.estimator_from_parameters(cmt_module.ParameterValues(values))
    assert default.config.angular_jerk_psd == 1.0
    assert bounded.config.angular_jerk_psd == pytest.approx(2.0e-4)
    values["sensor_preset"] = "paper"  # no latency: nothing to bound
    unbounded, _ = cmt_module.estimator_from_parameters(cmt_module.ParameterValues(values))
    assert unbounded.config.angular_jerk_psd == 1.0
