"""cmt with the vehicle-state estimator (``vehicle_state: estimator``, the default), in-process.

The sensor model's streams of the paper's motion are sent as nav/pose and gyro/imu messages in
delivery order; targets are stamped at delivery time, so every correction is a prediction past
the newest sample (the latency compensation) through the node's real message path.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from cmt_harness import MS, Harness, harness
from diagnostic_msgs.msg import DiagnosticStatus

from uvm_correction.core.correction.transform import correct
from uvm_correction.core.vehicle.motion import VehicleMotion
from uvm_correction.core.vehicle.sensor_model import (
    ImuSample,
    PositionFix,
    SensorParameters,
    load_sensor_preset,
    sensor_streams,
)
from uvm_correction.ros.conversions import imu_to_msg, pose_to_msg, stamp_to_ns

MOTION = VehicleMotion.paper()
TARGET = np.array([0.1, 0.2, 1.0])


def _diag(variance: tuple[float, float, float]) -> list[float]:
    return [variance[0], 0.0, 0.0, 0.0, variance[1], 0.0, 0.0, 0.0, variance[2]]


def feed(
    h: Harness, sensors: SensorParameters, end: float, *, target_every: int = 0
) -> list[tuple[int, float]]:
    """Send the streams of [0.01, end] s (stamp 0 means unset) in delivery order; with ``target_every``
    send a target stamped at the delivery time after every that many samples; return
    (stamp, |output - exact|) per output."""
    errors: list[tuple[int, float]] = []
    for k, sample in enumerate(sensor_streams(sensors, MOTION, 0.01, end).deliveries()):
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
    s = MOTION.sample([1.005])
    full = correct(TARGET, s.position[0], s.rotation()[0])
    p = np.array([out.pose.position.x, out.pose.position.y, out.pose.position.z])
    # Between no correction and the full one, nearer the target by the weight.
    assert np.linalg.norm(p - TARGET) < np.linalg.norm(full - TARGET)


def test_a_silent_imu_stops_the_corrected_stream() -> None:
    sensors = SensorParameters(nav_rate=50.0, gyro_rate=100.0)
    with harness(vehicle_state="estimator", sensor_timeout=0.2) as h:
        feed(h, sensors, 0.5)
        assert h.send_target(510 * MS, position=TARGET) is not None
        assert h.send_target(800 * MS, position=TARGET) is None  # 0.3 s past the newest sample
        status = h.wait_status(lambda s: s.level == DiagnosticStatus.STALE)
    assert "vehicle state unknown" in status.message
