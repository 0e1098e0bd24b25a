"""cmt fed nav_msgs/Odometry (``vehicle_input``): every target answered with R^T (P - Pc), in
z-up frames and from NED/FRD inputs, raw pairing and estimator; the frames checked."""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import Any

import numpy as np
from cmt_harness import (
    BODY_RATE,
    PC_VELOCITY,
    T0,
    TARGET,
    Harness,
    cmt_harness,
    corrected_target,
    raw_pose,
    target_position,
    vehicle_position,
    vehicle_quaternion,
)
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from ros_helpers import spin_until, wait_for_subscribers

from uvm_correction.core.correction.transform import correct
from uvm_correction.core.rotation import (
    matrix_from_quaternion,
    quaternion_from_angles,
    quaternion_product,
    quaternion_rotate_inverse,
)
from uvm_correction.core.vehicle.frame_convention import FRD_TO_FLU_QUATERNION, NED_TO_ENU_QUATERNION
from uvm_correction.core.vehicle.motion import VehicleMotion
from uvm_correction.core.vehicle.sensor_model import SensorParameters, sensor_streams
from uvm_correction.ros.conversions import imu_to_msg, odometry_to_msg, stamp_to_ns
from uvm_correction.ros.qos import COMMAND_QOS

MS = 1_000_000
ODOM_PERIOD = 33 * MS  # ~30 Hz, robot_localization's default


def _q(stamp_ns: int) -> tuple[float, float, float, float]:
    q = vehicle_quaternion(stamp_ns).tolist()
    return (q[0], q[1], q[2], q[3])


def odometry(
    stamp_ns: int, convention: str = "enu_flu", world: str = "odom", body: str = "base_link"
) -> Odometry:
    """The test vehicle (linear motion, constant body rate) as Odometry; in NED/FRD if asked."""
    position = vehicle_position(stamp_ns)
    q = _q(stamp_ns)
    velocity_body = np.array(quaternion_rotate_inverse(q, tuple(PC_VELOCITY.tolist())))
    rates = BODY_RATE.copy()
    if convention == "ned_frd":
        position = np.array([position[1], position[0], -position[2]])
        q = quaternion_product(quaternion_product(NED_TO_ENU_QUATERNION, q), FRD_TO_FLU_QUATERNION)
        velocity_body = velocity_body * [1.0, -1.0, -1.0]
        rates = rates * [1.0, -1.0, -1.0]
    return odometry_to_msg(stamp_ns, world, body, position, q, velocity_body, rates, [1e-12] * 6, [1e-12] * 6)


def harness(**parameters: Any) -> AbstractContextManager[Harness]:
    """cmt with ``parameters`` in the frames robot_localization names (odom, base_link)."""
    return cmt_harness({"world_frame": "odom", "body_frame": "base_link", **parameters})


def _targets_answered(h: Harness, stamps: list[int], atol: float) -> float:
    worst = 0.0
    for stamp in stamps:
        out = h.send_target(stamp)
        assert out is not None, f"no cmt/target for {stamp}"
        assert stamp_to_ns(out.header.stamp) == stamp and out.header.frame_id == "base_link"
        error = float(np.max(np.abs(target_position(out) - corrected_target(stamp))))
        assert error <= atol, (stamp, error)
        worst = max(worst, error)
    return worst


def test_odometry_pairs_position_and_attitude_exactly() -> None:
    with harness(vehicle_input="odometry", vehicle_state="interpolate") as h:
        for k in range(5):
            h.send(h.odom, odometry(T0 + ODOM_PERIOD * k))
        stamps = [T0 + ODOM_PERIOD, T0 + 50 * MS, T0 + 2 * ODOM_PERIOD, T0 + 4 * ODOM_PERIOD + 20 * MS]
        _targets_answered(h, stamps, atol=1e-9)


def test_ned_frd_odometry_gives_the_same_targets() -> None:
    with harness(
        vehicle_input="odometry",
        vehicle_state="interpolate",
        world_convention="ned",
        body_convention="frd",
        world_frame="odom_ned",
        body_frame="base_link_frd",
    ) as h:
        for k in range(5):
            h.send(h.odom, odometry(T0 + ODOM_PERIOD * k, "ned_frd", "odom_ned", "base_link_frd"))
        count = len(h.out)
        h.send(
            h.fps, raw_pose(T0 + 50 * MS, "odom_ned", (float(TARGET[0]), float(TARGET[1]), float(TARGET[2])))
        )
        assert spin_until(h.executor, lambda: len(h.out) > count, timeout=5.0), (
            "cmt/target for the odom_ned target"
        )
        # The target is in the converted (z-up) world frame, the output in the z-up body frame:
        # the same P* as from the ENU / FLU input of the same motion.
        np.testing.assert_allclose(
            target_position(h.out[-1]), corrected_target(T0 + 50 * MS), rtol=0, atol=1e-9
        )


def test_odometry_through_the_estimator_predicts_the_pose() -> None:
    """Exact 30 Hz odometry of a constant-velocity, constant-rate motion; targets at and between
    the samples and 20 ms past the newest (measured: 9.5e-11 m at worst)."""
    with harness(vehicle_input="odometry", vehicle_state="estimator", blend_time=0.0) as h:
        for k in range(90):  # 3 s: the estimator settles
            h.send(h.odom, odometry(T0 + ODOM_PERIOD * k))
        last = T0 + ODOM_PERIOD * 89
        worst = _targets_answered(h, [last - ODOM_PERIOD, last - 10 * MS, last, last + 20 * MS], atol=3e-10)
        assert worst > 0.0  # a prediction, not a copy


def test_odometry_imu_takes_the_attitude_from_the_imu() -> None:
    with harness(vehicle_input="odometry_imu", vehicle_state="interpolate") as h:
        for k in range(5):
            stamp = T0 + ODOM_PERIOD * k
            msg = odometry(stamp)
            msg.pose.pose.orientation.x, msg.pose.pose.orientation.w = 0.0, 1.0  # wrong: must not be used
            msg.pose.pose.orientation.y = msg.pose.pose.orientation.z = 0.0
            h.send(h.odom, msg)
        for k in range(30):
            stamp = T0 + 5 * MS * k
            q = _q(stamp)
            imu = imu_to_msg(stamp, "base_link", q, BODY_RATE, [0.0, 0.0, 9.81])
            h.send(h.gyro, imu)
        _targets_answered(h, [T0 + ODOM_PERIOD, T0 + 2 * ODOM_PERIOD + 5 * MS], atol=1e-9)


def test_an_odometry_of_the_wrong_child_frame_is_refused_by_name() -> None:
    with harness(vehicle_input="odometry", vehicle_state="interpolate") as h:
        msg = odometry(T0, body="base_link_frd")
        h.send(h.odom, msg)
        assert h.cmt.counts["rejected input"] == 1

        def rejected() -> bool:
            return bool(h.status) and any(kv.key == "last rejected input" for kv in h.status[-1].values)

        assert spin_until(h.executor, rejected, 5.0), "a status naming the last rejected input"
        assert h.status[-1].level != DiagnosticStatus.OK
        values = {kv.key: kv.value for kv in h.status[-1].values}
        assert "child_frame_id" in values["last rejected input"]
        assert "base_link_frd" in values["last rejected input"]


def _call(h: Harness, probe: Node, service: str) -> Any:
    from std_srvs.srv import Trigger

    client = probe.create_client(Trigger, service)
    assert spin_until(h.executor, client.service_is_ready, 5.0), f"service {service} not available"
    future = client.call_async(Trigger.Request())
    assert spin_until(h.executor, future.done, 5.0), f"no answer from {service}"
    return future.result()


def test_hold_latches_the_effectors_world_pose_and_release_keeps_the_arm_still() -> None:
    with harness(vehicle_input="odometry", vehicle_state="interpolate") as h:
        probe = Node("hold_probe", context=h.cmt.context)
        h.executor.add_node(probe)
        effector = probe.create_publisher(PoseStamped, "ipk/effector_pose", COMMAND_QOS)
        assert wait_for_subscribers(h.executor, [effector])
        answer = _call(h, probe, "cmt/hold")
        assert not answer.success and "ipk/effector_pose" in answer.message  # nothing to hold yet
        for k in range(4):
            h.send(h.odom, odometry(T0 + ODOM_PERIOD * k))
        latch = T0 + ODOM_PERIOD * 2
        lever = np.array([0.3, 0.5, -0.2])  # the effector in the body frame
        before = h.cmt._effector
        effector.publish(raw_pose(latch, "base_link", (0.3, 0.5, -0.2)))
        assert spin_until(h.executor, lambda: h.cmt._effector is not before, 5.0), (
            "cmt to take ipk/effector_pose"
        )
        pc, rotation = vehicle_position(latch), matrix_from_quaternion(vehicle_quaternion(latch))
        world = pc + rotation @ lever
        answer = _call(h, probe, "cmt/hold")
        assert answer.success, answer.message
        for k in range(4, 8):
            h.send(h.odom, odometry(T0 + ODOM_PERIOD * k))
        for stamp in (T0 + ODOM_PERIOD * 5, T0 + ODOM_PERIOD * 7):
            out = h.send_target(stamp)
            assert out is not None
            expected = correct(
                world, vehicle_position(stamp), matrix_from_quaternion(vehicle_quaternion(stamp))
            )
            np.testing.assert_allclose(target_position(out), expected, rtol=0, atol=1e-9)
        held = target_position(out)
        answer = _call(h, probe, "cmt/release")
        assert answer.success and "released" in answer.message
        assert h.cmt.engaged is False
        out = h.send_target(T0 + ODOM_PERIOD * 7 + MS)
        assert out is not None
        np.testing.assert_array_equal(target_position(out), held)  # the arm stays where it is on the vehicle
        probe.destroy_node()


def _placeholder_run(pose_variance: float | None, seed: int) -> float:
    """RMS [m] of cmt/target against the exact correction, odometry at 10 Hz of the paper's motion
    with 2 mm fixes, its pose covariance ``pose_variance`` on the whole diagonal (None: the truth,
    4e-6 m^2 for the position and exact orientation)."""
    motion = VehicleMotion.paper()
    fixes = sensor_streams(
        SensorParameters(nav_rate=10.0, gyro_rate=10.0, position_noise=0.002, seed=seed), motion, 0.1, 6.0
    ).nav
    errors = []
    with harness(vehicle_input="odometry", vehicle_state="estimator") as h:
        for fix in fixes:
            s = motion.sample([fix.stamp_ns / 1e9])
            qx, qy, qz, qw = quaternion_from_angles(*s.angles[0]).tolist()
            q = (qx, qy, qz, qw)
            velocity_body = quaternion_rotate_inverse(q, tuple(s.velocity[0].tolist()))
            variance = [4e-6] * 3 + [1e-12] * 3 if pose_variance is None else [pose_variance] * 6
            h.send(
                h.odom,
                odometry_to_msg(
                    fix.stamp_ns,
                    "odom",
                    "base_link",
                    fix.position,
                    q,
                    velocity_body,
                    s.angular_velocity_body()[0],
                    variance,
                    [1e-12] * 6,
                ),
            )
            if fix.stamp_ns >= 3_000 * MS:  # after the start (cmt is ready by then: 2.2 s of fixes)
                stamp = fix.stamp_ns + 5 * MS
                out = h.send_target(stamp, position=TARGET)
                assert out is not None
                t = motion.sample([stamp / 1e9])
                exact = correct(TARGET, t.position[0], t.rotation()[0])
                errors.append(float(np.linalg.norm(target_position(out) - exact)))
    return float(np.sqrt(np.mean(np.square(errors))))


def test_placeholder_odometry_covariances_give_the_told_the_truth_correction() -> None:
    # robot_localization-style streams often carry 1e-9 or 1.0 on the pose covariance's diagonal
    for seed in (1, 2):
        truth = _placeholder_run(None, seed)
        for placeholder in (1e-9, 1.0):
            rms = _placeholder_run(placeholder, seed)
            # Measured, seeds 1 / 2: told the truth 8.37 / 10.00 mm (the 10 Hz odometry's own limit: its
            # acceleration is differenced from the twist), 1e-9: 8.29 / 9.88, 1.0: 8.50 / 10.36 (<= 1.037x)
            assert rms <= 1.25 * truth, (seed, placeholder, rms, truth)


def test_resume_ends_the_hold_and_corrects_the_target_again_while_engaged() -> None:
    """cmt/resume (teleoperation's way out of a hold, docs/teleop.md): the next fps/target is
    corrected again at once; a target at the held point gives the held P* (no jump)."""
    with harness(vehicle_input="odometry", vehicle_state="interpolate") as h:
        probe = Node("resume_probe", context=h.cmt.context)
        h.executor.add_node(probe)
        effector = probe.create_publisher(PoseStamped, "ipk/effector_pose", COMMAND_QOS)
        assert wait_for_subscribers(h.executor, [effector])
        for k in range(4):
            h.send(h.odom, odometry(T0 + ODOM_PERIOD * k))
        latch = T0 + ODOM_PERIOD * 2
        lever = np.array([0.3, 0.5, -0.2])
        before = h.cmt._effector
        effector.publish(raw_pose(latch, "base_link", (0.3, 0.5, -0.2)))
        assert spin_until(h.executor, lambda: h.cmt._effector is not before, 5.0), (
            "cmt to take ipk/effector_pose"
        )
        world = vehicle_position(latch) + matrix_from_quaternion(vehicle_quaternion(latch)) @ lever
        assert _call(h, probe, "cmt/hold").success
        for k in range(4, 8):
            h.send(h.odom, odometry(T0 + ODOM_PERIOD * k))

        def held_at(stamp: int) -> np.ndarray:  # P* of the latched world point at a stamp
            return correct(world, vehicle_position(stamp), matrix_from_quaternion(vehicle_quaternion(stamp)))

        stamp = T0 + ODOM_PERIOD * 6
        held = h.send_target(stamp, position=(9.0, 9.0, 9.0))  # ignored while holding
        assert held is not None
        np.testing.assert_allclose(target_position(held), held_at(stamp), rtol=0, atol=1e-9)
        answer = _call(h, probe, "cmt/resume")
        assert answer.success and "hold ended" in answer.message, answer.message
        assert h.cmt.engaged is True and h.cmt._hold is None
        # the pilot's target re-based at the effector (the held point): P* goes on as the hold's
        resumed = h.send_target(stamp + MS, position=tuple(world))
        assert resumed is not None
        np.testing.assert_allclose(target_position(resumed), held_at(stamp + MS), rtol=0, atol=1e-9)
        moved = h.send_target(stamp + 2 * MS, position=tuple(world + [0.01, 0.0, 0.0]))
        assert moved is not None  # followed again: a 10 mm world step is a 10 mm step of P*
        step = np.linalg.norm(target_position(moved) - held_at(stamp + 2 * MS))
        assert abs(step - 0.01) < 1e-9
        probe.destroy_node()
