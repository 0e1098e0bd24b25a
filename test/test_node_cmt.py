"""cmt in-process: hand-made nav/gyro/fps messages in, cmt/target = correct(...) at the paired stamp out."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from cmt_harness import MS, T0, TARGET, corrected_target, harness, raw_pose, target_position
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import make_executor, ros_context, spin_for, spin_until

from uvm_correction.core.correction.transform import correct
from uvm_correction.core.vehicle.motion import VehicleMotion
from uvm_correction.nodes.cmt import Cmt
from uvm_correction.nodes.fps import Fps
from uvm_correction.nodes.nav_gyro_sim import NavGyroSim
from uvm_correction.ros.conversions import stamp_to_ns
from uvm_correction.ros.qos import COMMAND_QOS, SENSOR_QOS


def test_target_is_corrected_with_the_measurements_at_its_stamp() -> None:
    with harness() as h:
        for k in range(4):
            h.send_nav(T0 + 20 * MS * k)  # 50 Hz: 1.00 ... 1.06 s
        for k in range(13):
            h.send_gyro(T0 + 5 * MS * k)  # 200 Hz: 1.000 ... 1.060 s
        for stamp in (  # targets in stamp order: an older one than the last is refused
            T0 + 13 * MS,  # bracketed: interpolation
            T0 + 37_500_000,
            T0 + 40 * MS,  # exactly on both streams
            T0 + 100 * MS,  # 40 ms past both newest samples: extrapolation
        ):
            out = h.send_target(stamp)
            assert out is not None, f"no output for {stamp}"
            assert stamp_to_ns(out.header.stamp) == stamp
            assert out.header.frame_id == "body"
            np.testing.assert_allclose(target_position(out), corrected_target(stamp), rtol=0, atol=1e-9)
            # Not the uncorrected point: the correction matters at this scale.
            assert np.linalg.norm(target_position(out) - TARGET) > 0.05
        # The periodic (1 Hz) status catches up with the count.
        status = h.wait_status(lambda s: {kv.key: kv.value for kv in s.values}["published"] == "4")
        assert status.level == DiagnosticStatus.OK


def test_correction_disabled_publishes_the_program_point() -> None:
    with harness(correction_enabled=False) as h:
        out = h.send_target(T0, position=TARGET)  # no vehicle data at all
        assert out is not None and out.header.frame_id == "body"
        np.testing.assert_array_equal(target_position(out), TARGET)


def test_correction_can_be_switched_off_at_run_time() -> None:
    with harness() as h:
        assert h.send_target(T0) is None  # no measurements yet
        result = h.cmt.set_parameters([Parameter("correction_enabled", value=False)])[0]
        assert result.successful
        out = h.send_target(T0 + MS)
        assert out is not None
        np.testing.assert_array_equal(target_position(out), TARGET)
        refused = h.cmt.set_parameters([Parameter("max_extrapolation", value=-1.0)])[0]
        assert not refused.successful


def test_stale_nav_gives_no_output_and_a_stale_status() -> None:
    with harness(sensor_timeout=0.2) as h:
        h.send_nav(T0)
        h.send_nav(T0 + 20 * MS)
        for k in range(6):
            h.send_gyro(T0 + 100 * MS * k)  # gyro up to 1.5 s, nav stopped at 1.02 s
        assert h.send_target(T0 + 500 * MS) is None
        status = h.wait_status(lambda s: s.level == DiagnosticStatus.STALE)
        assert "nav/pose" in status.message and "gyro/imu" not in status.message
        values = {kv.key: kv.value for kv in status.values}
        assert values["/nav/pose age at last target"] == "0.4800 s"
        assert h.cmt.counts["not corrected"] == 1


def test_beyond_the_extrapolation_bound_gives_no_output_and_a_warning() -> None:
    with harness(sensor_timeout=0.2, max_extrapolation=0.05) as h:
        for k in range(4):
            h.send_nav(T0 + 50 * MS * k)
            h.send_gyro(T0 + 50 * MS * k)
        assert h.send_target(T0 + 150 * MS + 40 * MS) is not None  # within the bound
        assert h.send_target(T0 + 150 * MS + 60 * MS) is None  # 60 ms past: over the bound, under the timeout
        status = h.wait_status(lambda s: s.level == DiagnosticStatus.WARN)
        assert "nav/pose" in status.message and "gyro/imu" in status.message
        assert "not usable at the target stamp" in status.message


@pytest.mark.parametrize(
    ("position", "frame"),
    [((math.nan, 0.2, 1.0), "world"), ((0.1, math.inf, 1.0), "world"), ((0.1, 0.2, 1.0), "body")],
)
def test_bad_target_is_dropped(position: tuple[float, float, float], frame: str) -> None:
    with harness() as h:
        for k in range(3):
            h.send_nav(T0 + 20 * MS * k)
            h.send_gyro(T0 + 20 * MS * k)
        assert h.send_target(T0 + 10 * MS, position=position, frame=frame) is None
        assert h.cmt.counts["rejected input"] == 1
        good = h.send_target(T0 + 30 * MS)  # the node keeps working
        assert good is not None and np.all(np.isfinite(target_position(good)))
        assert len(h.out) == 1
        # Correcting again, but degraded while the refusal is recent.
        status = h.wait_status(lambda s: s.level == DiagnosticStatus.WARN)
        assert status.message.startswith("correcting") and "fps/target" in status.message


def test_bad_measurements_are_rejected() -> None:
    with harness() as h:
        h.send(h.nav, raw_pose(T0, "world", (math.nan, 0.0, 0.0)))
        h.send_nav(T0, frame="map")
        h.send_gyro(T0, quaternion=[0.0, 0.0, 0.0, 0.0])
        h.send_gyro(T0, quaternion=[0.0, math.nan, 0.0, 1.0])
        h.send_gyro(T0, frame="world")
        assert h.cmt.counts["rejected input"] == 5
        assert h.cmt.sync.position_count == 0 and h.cmt.sync.attitude_count == 0
        h.send_nav(T0 + 20 * MS)
        h.send_nav(T0 + 10 * MS)  # out of order
        assert h.cmt.counts["rejected input"] == 6
        assert h.cmt.sync.position_count == 1
        # No fps/target was sent: 50 ms (tens of in-process deliveries) in which none may appear.
        spin_for(h.executor, 0.05)
        assert not h.out


def test_pipeline_nav_gyro_sim_fps_cmt_with_a_shared_start_time() -> None:
    with ros_context() as ctx:
        start = [Parameter("start_time", value=time.time() - 3.0)]
        sim = NavGyroSim(context=ctx, parameter_overrides=start)
        fps = Fps(context=ctx, parameter_overrides=[*start, Parameter("rate", value=100.0)])
        cmt = Cmt(context=ctx)
        probe = Node("probe", context=ctx)
        out: list[PoseStamped] = []
        targets: dict[int, np.ndarray] = {}
        probe.create_subscription(PoseStamped, "cmt/target", out.append, COMMAND_QOS)

        def on_target(msg: PoseStamped) -> None:
            targets[stamp_to_ns(msg.header.stamp)] = target_position(msg)

        probe.create_subscription(PoseStamped, "fps/target", on_target, SENSOR_QOS)
        executor = make_executor(ctx, sim, fps, cmt, probe)
        try:
            # 300 targets at 100 Hz: 3 s expected
            assert spin_until(executor, lambda: len(out) >= 300, timeout=30.0), (
                f"300 cmt/target, got {len(out)}"
            )
        finally:
            executor.shutdown()
            for node in (sim, fps, cmt, probe):
                node.destroy_node()
    motion = VehicleMotion.paper()
    errors: list[float] = []
    since_first: list[float] = []  # [s] from the first corrected target
    for msg in out:
        stamp = stamp_to_ns(msg.header.stamp)
        if stamp not in targets:
            continue
        s = motion.sample([sim.scenario_time(stamp)])
        expected = correct(targets[stamp], s.position[0], s.rotation()[0])
        errors.append(float(np.linalg.norm(target_position(msg) - expected)))
        since_first.append((stamp - stamp_to_ns(out[0].header.stamp)) / 1e9)
    late = np.array([e for e, t in zip(errors, since_first, strict=True) if t >= 1.0])
    # The estimator starts from a velocity it does not know, and the correction weight rises from its
    # first value at most 2 per second: 1.9 to 3.6 mm at worst in the first 0.5 s; with the noise
    # learned (cmt told nothing) 12-16 mm in the first 50 targets, 3 runs: the fixes count as 1 cm
    # until 5 difference samples are in (0.14 s at 50 Hz), and after 1 s median 1.7-2.1 um, worst
    # 3.1-4.0 um, the last 50 targets 3.1-4.0 um (idle machine; a loaded one gave 224 um once). From 1 s on
    # (counted in time: a loaded machine delivers fewer targets in the first second), 12 runs: median
    # 3 to 34 um, worst 5 to 104 um, the last 50 targets 4 to 34 um; the slow runs settle an
    # accelerometer-bias estimate that took up the start. All four nodes share one thread here, so
    # a stall of it is a prediction: with a CPU-bound process beside it the worst was 350 um.
    assert len(errors) >= 250
    assert float(np.median(late)) < 100e-6, errors
    assert float(np.max(late)) < 1e-3, errors
    assert max(errors[-50:]) < 100e-6, errors


def test_disengaged_holds_the_last_target_and_engaging_resumes_the_correction() -> None:
    with harness() as h:
        for k in range(30):
            h.send_nav(T0 + 20 * MS * k)
            h.send_gyro(T0 + 20 * MS * k)
        first = h.send_target(T0 + 100 * MS)
        assert first is not None
        assert h.cmt.set_parameters([Parameter("engaged", value=False)])[0].successful
        held = [h.send_target(T0 + (200 + 100 * k) * MS) for k in range(3)]
        for out in held:  # the vehicle moved, the arm's target did not
            assert out is not None
            np.testing.assert_array_equal(target_position(out), target_position(first))
        status = h.wait_status(lambda s: "disengaged" in s.message)
        assert {kv.key: kv.value for kv in status.values}["ready"] == "no: disengaged"
        assert h.cmt.set_parameters([Parameter("engaged", value=True)])[0].successful
        stamp = T0 + 550 * MS
        resumed = h.send_target(stamp)
        assert resumed is not None
        np.testing.assert_allclose(target_position(resumed), corrected_target(stamp), rtol=0, atol=1e-9)
