"""fps in-process: points on the program path, speed along it, start point held, bad expressions refused."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import make_executor, ros_context, spin_until, timer_period

from uvm_correction.nodes.fps import Fps
from uvm_correction.ros.conversions import NS_PER_S, stamp_to_ns
from uvm_correction.ros.params import ParameterError
from uvm_correction.ros.qos import SENSOR_QOS, STATE_QOS


def _run(count: int, **parameters: Any) -> tuple[Fps, list[PoseStamped], list[DiagnosticArray]]:
    with ros_context() as ctx:
        fps = Fps(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()])
        probe = Node("probe", context=ctx)
        targets: list[PoseStamped] = []
        status: list[DiagnosticArray] = []
        probe.create_subscription(PoseStamped, "fps/target", targets.append, SENSOR_QOS)
        probe.create_subscription(DiagnosticArray, "status", status.append, STATE_QOS)
        executor = make_executor(ctx, fps, probe)
        try:
            # the first status within 1 s, the targets at 100-200 Hz: 10 s
            assert spin_until(executor, lambda: len(targets) >= count and bool(status), timeout=10.0), (
                f"{count} fps/target and a status; got {len(targets)} and {len(status)}"
            )
        finally:
            executor.shutdown()
            fps.destroy_node()
            probe.destroy_node()
    return fps, targets, status


def _positions(targets: list[PoseStamped]) -> np.ndarray:
    return np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in targets])


def test_points_lie_on_the_path_and_move_at_the_programmed_speed() -> None:
    start_time = time.time() - 2.0  # past the 1 s ramp: v = speed
    fps, targets, status = _run(40, rate=100.0, speed=0.1, ramp_time=1.0, start_time=start_time)
    assert all(m.header.frame_id == "world" for m in targets)
    p = _positions(targets)
    np.testing.assert_allclose(p[:, 0], 0.3 * np.sin(7.0 * p[:, 1]) + 0.1, atol=1e-12)
    np.testing.assert_allclose(p[:, 2], 1.0, atol=0)
    stamps = np.array([stamp_to_ns(m.header.stamp) for m in targets]) / NS_PER_S
    t = stamps - start_time
    assert np.all(t > 1.9)
    period = timer_period([stamp_to_ns(m.header.stamp) for m in targets])
    assert period == pytest.approx(0.01, rel=0.1)
    chord_speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(stamps)
    np.testing.assert_allclose(chord_speed, 0.1, rtol=2e-3)  # chords of a 1 mm step: arc within 1e-4
    # The path parameter matches the offline integration at the same t.
    sampled = fps.trajectory.sample([0.0, fps.scenario_time(stamp_to_ns(targets[-1].header.stamp))])
    np.testing.assert_allclose(p[-1], sampled.position[-1], atol=1e-9)
    assert status[-1].status[0].level == DiagnosticStatus.OK
    assert status[-1].status[0].name == "fps"


def test_holds_the_first_point_before_t0_and_uses_its_parameters() -> None:
    _, targets, status = _run(
        5, gx="0.2*y + 0.5", gz="2 - y", y0=0.25, world_frame="map", start_time=time.time() + 100.0
    )
    np.testing.assert_array_equal(_positions(targets), [[0.55, 0.25, 1.75]] * len(targets))
    assert all(m.header.frame_id == "map" for m in targets)
    assert "holding" in status[-1].status[0].message


def test_ramp_starts_from_rest() -> None:
    fps, targets, _ = _run(10, rate=200.0, speed=0.1, ramp_time=1.0)
    start = np.array([0.1, 0.0, 1.0])
    for msg, point in zip(targets, _positions(targets), strict=True):
        u = fps.scenario_time(stamp_to_ns(msg.header.stamp)) / 1.0
        assert 0.0 <= u < 1.0
        arc = 0.1 * 1.0 * (2.5 * u**4 - 3.0 * u**5 + u**6)  # integral of the quintic ramp
        assert np.linalg.norm(point - start) <= arc * (1.0 + 1e-6) + 1e-15


@pytest.mark.parametrize(
    ("name", "text"),
    [("gx", "__import__('os').system('true')"), ("gz", "log(y)"), ("gx", "0.3*sin(7*")],
)
def test_bad_expression_is_a_start_up_failure_naming_the_parameter(name: str, text: str) -> None:
    with ros_context() as ctx, pytest.raises(ParameterError, match=f"parameter '{name}'"):
        Fps(context=ctx, parameter_overrides=[Parameter(name, value=text)])
