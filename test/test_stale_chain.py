"""Stale odometry with a forward controller, through cmt and ipk in one process: one hold command,
status STALE, nothing more until the odometry is fresh again; then the commands resume."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from doubles.forward_controller import ForwardControllerDouble
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import make_executor, ros_context, spin_until, wait_for_subscribers

from uvm_correction.nodes.cmt import Cmt
from uvm_correction.nodes.ipk import Ipk
from uvm_correction.params_file import load_params_file, node_values
from uvm_correction.reporting.report import arm_of_params_file
from uvm_correction.ros.conversions import odometry_to_msg, pose_to_msg
from uvm_correction.ros.qos import SENSOR_QOS, STATE_QOS

ROOT = Path(__file__).resolve().parents[1]
JOINTS = ["alpha_axis_e", "alpha_axis_d", "alpha_axis_c", "alpha_axis_b"]
Q0 = [3.0, 1.2, -1.0, 0.5]  # [rad] a working pose of the Alpha 5 (its own order)
PERIOD = 0.01  # [s] targets and odometry at 100 Hz


def ipk_parameters() -> dict[str, Any]:
    values: dict[str, Any] = node_values(load_params_file(ROOT / "config" / "alpha5_graph.yaml"), "ipk")
    values.update(outputs=["forward_command"], joint_prefix="alpha_", target_timeout=0.25)
    return values


def test_stale_odometry_gives_one_forward_hold_and_nothing_until_it_is_fresh() -> None:
    arm = arm_of_params_file(ROOT / "config" / "alpha5_graph.yaml").arm
    target_body = arm.forward(np.array(Q0))  # reachable: the arm's own pose
    with ros_context() as ctx:
        cmt = Cmt(
            context=ctx,
            parameter_overrides=[
                Parameter("vehicle_input", value="odometry"),
                Parameter("vehicle_state", value="interpolate"),
                Parameter("sensor_timeout", value=0.2),
            ],
        )
        ipk = Ipk(
            context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in ipk_parameters().items()]
        )
        double = ForwardControllerDouble("forward_position_controller", JOINTS, initial=Q0, context=ctx)
        probe = Node("probe", context=ctx)
        odom = probe.create_publisher(Odometry, "odom", SENSOR_QOS)
        fps = probe.create_publisher(PoseStamped, "fps/target", SENSOR_QOS)
        statuses: list[DiagnosticStatus] = []

        def on_status(msg: DiagnosticArray) -> None:
            statuses.extend(s for s in msg.status if s.name == "ipk")

        probe.create_subscription(DiagnosticArray, "status", on_status, STATE_QOS)
        executor = make_executor(ctx, cmt, ipk, double, probe)
        try:
            assert wait_for_subscribers(executor, [odom, fps])
            clock = probe.get_clock()
            state = {"odometry": True}

            def tick() -> None:
                now = clock.now().nanoseconds
                if state["odometry"]:  # a vehicle at rest at the origin, level
                    odom.publish(
                        odometry_to_msg(
                            now,
                            "world",
                            "body",
                            [0, 0, 0],
                            [0, 0, 0, 1],
                            [0, 0, 0],
                            [0, 0, 0],
                            [1e-12] * 6,
                            [1e-12] * 6,
                        )
                    )
                fps.publish(pose_to_msg(now, "world", target_body, [0, 0, 0, 1]))

            probe.create_timer(PERIOD, tick)
            commands = double.commands
            assert spin_until(executor, lambda: len(commands) >= 50, 10.0), "50 forward commands"
            state["odometry"] = False
            assert spin_until(
                executor,
                lambda: bool(statuses) and statuses[-1].level == DiagnosticStatus.STALE,
                5.0,
            ), "ipk STALE after the odometry stopped"
            assert "forward_command: one hold command sent" in statuses[-1].message, statuses[-1].message
            held = len(commands)
            published = double.published
            # Nothing more while the odometry is stale: watched over 50 joint_states of the double (0.5 s).
            assert spin_until(executor, lambda: double.published >= published + 50, 5.0), (
                "50 more joint_states of the double"
            )
            assert len(commands) == held, "a command while the odometry was stale"
            assert ipk.counts["hold commands"] == 1
            state["odometry"] = True
            assert spin_until(executor, lambda: len(commands) >= held + 20, 5.0), (
                "commands after fresh odometry"
            )
            assert ipk.counts["hold commands"] == 1
            assert double.rejected == []
        finally:
            executor.shutdown()
            for node in (cmt, ipk, double, probe):
                node.destroy_node()
