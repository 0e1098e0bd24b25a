"""The pilot's target (core): twist frames, limits, time-out, workspace bound, hand-over blend."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from uvm_correction.core.program.teleop import (
    Blend,
    Limit,
    TeleopLimits,
    TeleopTarget,
    Twist,
    TwistFrame,
    Vector3,
    effector_in_world,
)
from uvm_correction.core.rotation import Quaternion4, quaternion_exp, quaternion_rotate

DT = 0.01
IDENTITY = (0.0, 0.0, 0.0, 1.0)
START = (0.1, 0.0, 1.0)


def _target(**limits: Any) -> TeleopTarget:
    return TeleopTarget(TeleopLimits(**limits), START, IDENTITY, 0.0)


def _run(
    target: TeleopTarget, until: float, twist: Twist | None = None, rate: float = 50.0, yaw_rate: float = 0.0
) -> list[tuple[float, Vector3, Vector3, Quaternion4]]:
    """Step at DT to ``until``, re-sending ``twist`` (stamped with the time) at ``rate`` until
    ``twist.time``; the vehicle at the origin, yawing at ``yaw_rate`` [rad/s]. Returns the path."""
    path: list[tuple[float, Vector3, Vector3, Quaternion4]] = []
    next_send = target.time
    while target.time < until - 1e-9:
        t = target.time + DT
        if twist is not None and t <= twist.time + 1e-9 and t >= next_send - 1e-9:
            target.command(Twist(twist.frame, twist.linear, twist.angular, t))
            next_send = t + 1.0 / rate
        attitude = quaternion_exp(0.0, 0.0, yaw_rate * t)
        target.advance(t, (0.0, 0.0, 0.0), attitude)
        path.append((t, target.position, target.velocity, attitude))
    return path


def test_no_twist_keeps_the_target_exactly_where_it_was() -> None:
    target = _target()
    _run(target, 5.0)
    assert target.position == START and target.at_rest()


def test_a_world_jog_ends_its_distance_plus_what_the_timeout_adds() -> None:
    target = _target()
    _run(target, 6.0, Twist(TwistFrame.WORLD, (0.02, 0.0, 0.0), ZERO3, 3.0))
    moved = np.subtract(target.position, START)
    # 2 cm/s from t = 0 to the last twist (2.99 s) plus 0.1 s of time-out; the ramps up and down
    # cancel (same acceleration)
    assert moved[0] == pytest.approx(0.02 * 3.09, abs=1e-9)
    assert abs(moved[1]) < 1e-12 and abs(moved[2]) < 1e-12
    assert target.at_rest()


ZERO3 = (0.0, 0.0, 0.0)


def test_the_target_decelerates_within_the_limit_after_the_timeout() -> None:
    target = _target(max_linear_acceleration=0.2, timeout=0.1)
    path = _run(target, 4.0, Twist(TwistFrame.WORLD, (0.1, 0.0, 0.0), ZERO3, 2.0))
    speeds = np.array([p[2][0] for p in path])
    accelerations = np.abs(np.diff(speeds)) / DT
    assert accelerations.max() <= 0.2 + 1e-9
    rest = next(t for t, _, v, _ in path if t > 2.0 and v == ZERO3)
    # the last twist at 1.99 s: 0.1 s of timeout, then 0.1 / 0.2 = 0.5 s of braking
    assert 2.59 - 1e-9 <= rest <= 2.59 + 2 * DT


def test_speed_is_limited_and_the_limit_named() -> None:
    target = _target(max_linear_speed=0.05)
    _run(target, 1.0, Twist(TwistFrame.WORLD, (0.3, 0.4, 0.0), ZERO3, 1.0))
    assert math.hypot(*target.velocity) == pytest.approx(0.05)
    assert target.limit is Limit.SPEED


def test_a_body_twist_follows_the_vehicle_x_axis_while_it_yaws() -> None:
    target = _target()
    path = _run(target, 3.0, Twist(TwistFrame.BODY, (0.02, 0.0, 0.0), ZERO3, 3.0), yaw_rate=0.3)
    for _, _, velocity, attitude in path[20:]:  # past the 0.1 s ramp
        axis = quaternion_rotate(attitude, (1.0, 0.0, 0.0))
        assert np.allclose(velocity, np.multiply(axis, 0.02), atol=1e-12)


def test_a_tool_twist_uses_the_tool_orientation() -> None:
    target = TeleopTarget(TeleopLimits(), START, quaternion_exp(0.0, 0.0, math.pi / 2), 0.0)
    _run(target, 1.0, Twist(TwistFrame.TOOL, (0.02, 0.0, 0.0), ZERO3, 1.0))
    assert np.allclose(target.velocity, (0.0, 0.02, 0.0), atol=1e-12)


def test_the_workspace_stops_the_target_on_its_surface_within_the_acceleration_limit() -> None:
    center: Vector3 = (0.1, -0.2, 0.65)
    limits: dict[str, Any] = {"workspace_center": center, "workspace_radius": 0.85}
    target = _target(**limits)
    path = _run(target, 10.0, Twist(TwistFrame.WORLD, (0.0, 0.0, 0.1), ZERO3, 10.0))
    distance = np.linalg.norm(np.subtract(target.position, center))
    assert distance == pytest.approx(0.85, abs=1e-9)
    assert target.limit is Limit.WORKSPACE and target.at_boundary and target.workspace_stops > 0
    normal = np.subtract(target.position, center) / distance
    # what is left slides along; the normal turns within a step: measured 2.2e-6 m/s outwards
    assert abs(np.dot(target.velocity, normal)) <= 5e-6
    velocities = np.array([p[2] for p in path])
    # measured 0.2014 m/s^2 at most: the radial braking is exact, the normal turns a little per step
    assert np.linalg.norm(np.diff(velocities, axis=0), axis=1).max() / DT <= 0.2 * 1.02
    assert all(math.isfinite(v) for v in target.position)


def test_a_target_carried_outside_by_drift_stays_put_and_may_come_back() -> None:
    target = TeleopTarget(
        TeleopLimits(workspace_radius=0.1, workspace_center=(0.0, 0.0, 0.0)), START, IDENTITY, 0.0
    )
    target.advance(0.01, (0.0, 0.0, 0.0), IDENTITY)
    assert target.position == START  # outside the sphere already: no twist, no move
    target.command(Twist(TwistFrame.WORLD, START, ZERO3, 0.02))  # straight outwards
    target.advance(0.02, (0.0, 0.0, 0.0), IDENTITY)
    assert target.position == START  # refused
    target.command(Twist(TwistFrame.WORLD, (0.05, 0.0, 0.0), ZERO3, 0.025))  # outwards and along
    target.advance(0.025, (0.0, 0.0, 0.0), IDENTITY)
    assert target.position == START and target.limit is Limit.WORKSPACE
    target.command(Twist(TwistFrame.WORLD, (0.0, 0.0, -0.05), ZERO3, 0.03))
    target.advance(0.03, (0.0, 0.0, 0.0), IDENTITY)
    assert target.position[2] < START[2]  # inwards: followed


def test_angular_twists_turn_the_tool_within_its_limits() -> None:
    target = _target(max_angular_speed=0.5, max_angular_acceleration=1.0)
    _run(target, 3.0, Twist(TwistFrame.WORLD, ZERO3, (0.0, 0.0, 1.0), 2.0))
    yaw = 2.0 * math.atan2(target.orientation[2], target.orientation[3])
    # 0.5 rad/s from the first step (t = 0) to the last twist (1.99 s) plus the 0.1 s time-out; the
    # ramps up and down (same acceleration) cancel
    assert yaw == pytest.approx(0.5 * 2.09, abs=1e-9)
    assert target.angular_velocity == ZERO3


def test_refused_twists_and_limits() -> None:
    with pytest.raises(ValueError, match="not finite"):
        Twist(TwistFrame.WORLD, (math.nan, 0.0, 0.0), ZERO3, 1.0)
    with pytest.raises(ValueError, match="max_linear_speed"):
        TeleopLimits(max_linear_speed=0.0)


def test_the_blend_hands_over_without_a_jump() -> None:
    blend = Blend.for_distance((0.0, 0.0, 0.0), 0.1, 1.0, 0.1, 0.2)
    assert blend.duration == pytest.approx(math.sqrt(3.0))  # the acceleration bound: sqrt(6 d / a)
    times = np.arange(1.0, 2.8, DT)
    xs = np.array([blend.at(t, (0.1, 0.0, 0.0))[0] for t in times])
    assert xs[0] == 0.0 and xs[-1] == pytest.approx(0.1)
    assert np.abs(np.diff(xs)).max() / DT <= 0.1 + 1e-3


def test_effector_in_world() -> None:
    yaw = quaternion_exp(0.0, 0.0, math.pi / 2)
    position, orientation = effector_in_world((1.0, 0.0, 0.0), yaw, (0.5, 0.0, 0.0), IDENTITY)
    assert np.allclose(position, (1.0, 0.5, 0.0)) and np.allclose(orientation, yaw)
