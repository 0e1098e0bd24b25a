"""arm_plant on the MuJoCo world (``engine: mujoco``) in-process: the paper drive on a prescribed vehicle,
the servo on a free vehicle publishing its truth, and the world's bad input at start-up."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from ros_helpers import make_executor, ros_context, wait_for_subscribers
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from test_node_arm_plant import (
    NAMESPACE,
    NS,
    Q_COMMAND,
    ROTATION,
    SIM_START_NS,
    TIMEOUT,
    Graph,
    plant_graph,
    stamp,
)

from uvm_correction.core.arm.closed_form import default_urdf_path
from uvm_correction.core.correction.transform import uncorrect
from uvm_correction.core.rotation import matrix_from_quaternion
from uvm_correction.nodes.arm_plant import COMMAND, TARGET, ArmPlantNode
from uvm_correction.ros.conversions import pose_from_msg
from uvm_correction.ros.params import ParameterError
from uvm_correction.ros.qos import COMMAND_QOS, SENSOR_QOS, STATE_QOS


def _params(**values: object) -> list[Parameter]:
    return [Parameter(name, value=value) for name, value in values.items()]


@contextmanager
def free_vehicle_graph(overrides: list[Parameter]) -> Iterator[Graph]:
    """The node on sim time beside a probe that publishes commands and targets only (the node
    publishes the truth itself), keeping the node's outputs and truth."""
    with ros_context() as ctx:
        params = [Parameter("publish_rate", value=100.0), Parameter("use_sim_time", value=True), *overrides]
        node = ArmPlantNode(context=ctx, namespace=NAMESPACE, parameter_overrides=params)
        probe = Node("probe", context=ctx, namespace=NAMESPACE)
        publishers: dict[str, Publisher] = {
            COMMAND: probe.create_publisher(JointState, COMMAND, COMMAND_QOS),
            TARGET: probe.create_publisher(PoseStamped, TARGET, SENSOR_QOS),
            "clock": probe.create_publisher(Clock, "/clock", 10),
        }
        g = Graph(make_executor(ctx, node, probe, kind="single"), node, probe, publishers)
        for topic, kind, qos in (
            ("joint_states", JointState, STATE_QOS),
            ("arm/effector_pose", PoseStamped, STATE_QOS),
            ("arm/deviation", Vector3Stamped, STATE_QOS),
            ("status", DiagnosticArray, STATE_QOS),
            ("truth/vehicle_pose", PoseStamped, SENSOR_QOS),
            ("truth/imu", Imu, SENSOR_QOS),
        ):
            box: list[object] = []
            g.received[topic] = box
            probe.create_subscription(kind, topic, box.append, qos)
        try:
            assert wait_for_subscribers(
                g.executor, [publishers[COMMAND], publishers[TARGET]], timeout=TIMEOUT
            )
            g.t0_ns = SIM_START_NS
            g.set_clock(SIM_START_NS)
            yield g
        finally:
            g.close()


def test_paper_drive_on_a_prescribed_vehicle_tracks_and_the_engine_is_the_fk() -> None:
    with plant_graph(_params(engine="mujoco")) as g:
        g.advance(1.0)
        node = g.node
        world = node.world
        assert world is not None and node.drive == "paper"
        states = g.states()
        assert len(states) >= 90
        q = np.array(states[-1].position)
        # At rest on the command it started on: the engine's joints stay there (the paper's CS
        # holding the arm's own weight and the base's acceleration through the motor).
        assert np.abs(q - Q_COMMAND).max() < 1e-4  # measured 2e-7 rad
        assert np.all(np.isfinite(states[-1].effort)) and len(states[-1].effort) == 3
        # The vehicle body sits on the truth (brought to the step's time).
        position, rotation = world.vehicle_pose()
        last = stamp(states[-1])
        expected = g.vehicle_position(last)
        assert np.abs(position - expected).max() < 1e-6  # measured 2e-7 m (one step's drift)
        assert np.abs(rotation - ROTATION).max() < 1e-9
        # arm/effector_pose: the engine's effector placed by the truth, = this package's FK.
        pose = pose_from_msg(g.received["arm/effector_pose"][-1])
        own = uncorrect(
            node.arm.forward(np.array(states[-1].position)), g.vehicle_position(pose.stamp_ns), ROTATION
        )
        assert np.abs(pose.position - own).max() < 1e-9
        assert node.fk_gap <= 1e-9  # measured 2.2e-16 m
        values = {v.key: v.value for v in g.last_status().values}
        assert values["engine"] == "mujoco" and values["drive"] == "paper"
        assert float(values["engine FK gap [m]"]) <= 1e-9


def test_servo_drive_on_a_free_vehicle_publishes_the_vehicles_truth() -> None:
    start = [0.3, 0.4, -0.9]
    overrides = _params(engine="mujoco", vehicle="free", drive="servo", initial_positions=start)
    with free_vehicle_graph(overrides) as g:
        g.advance(0.5, skip=("truth/vehicle_pose", "truth/imu"))
        truth, imu = g.received["truth/vehicle_pose"], g.received["truth/imu"]
        g.wait(lambda: len(truth) >= g.node.counts["truth published"], "the truth")
        node = g.node
        assert node.drive == "servo" and node.vehicle == "free"
        assert len(truth) >= 45 and len(imu) >= 45
        assert truth[-1].header.frame_id == "world" and imu[-1].header.frame_id == "body"
        assert stamp(truth[-1]) == stamp(g.states()[-1])  # one grid time for the state and its truth
        # The truth is the engine's vehicle at the newest state (how far it strays is the world's
        # business: test_world.py and the graph's figures).
        p = pose_from_msg(truth[-1]).position
        assert np.abs(p - node.world.vehicle_pose()[0]).max() < 1e-12
        assert np.linalg.norm(p) > 0.0
        # The accelerometer of a vehicle nearly at rest reads about +g on body z.
        assert 9.0 < imu[-1].linear_acceleration.z < 10.6
        q = np.array(g.states()[-1].position)
        assert np.abs(q - Q_COMMAND).max() < 2e-3  # measured 9e-6 rad: the servo holds the command
        assert node.fk_gap <= 1e-9
        values = {v.key: v.value for v in g.last_status().values}
        assert values["vehicle"] == "free" and float(values["thrust saturated for [s]"]) == 0.0
        # The node does not subscribe to the truth it publishes.
        assert node.count_subscribers("truth/vehicle_pose") == 1  # the probe only
        assert NS > 0


def test_free_vehicle_without_initial_positions_is_a_start_up_error() -> None:
    with ros_context() as ctx, pytest.raises(ParameterError, match="initial_positions"):
        ArmPlantNode(context=ctx, parameter_overrides=_params(engine="mujoco", vehicle="free"))


def test_a_world_the_engine_cannot_build_names_the_input(tmp_path: Path) -> None:
    with ros_context() as ctx:
        with pytest.raises(ParameterError, match=r"mount_position .* inside the vehicle's hull"):
            ArmPlantNode(
                context=ctx, parameter_overrides=_params(engine="mujoco", mount_position=[0.0, 0.0, 0.0])
            )
        massless = tmp_path / "massless.urdf"
        text = default_urdf_path().read_text()
        start = text.index("<inertial>", text.index('<link name="link_2"'))
        end = text.index("</inertial>", start) + len("</inertial>")
        massless.write_text(text[:start] + text[end:])
        with pytest.raises(ParameterError, match="has no inertia"):
            ArmPlantNode(context=ctx, parameter_overrides=_params(engine="mujoco", urdf=str(massless)))


def test_the_nodes_fast_vehicle_placement_is_set_vehicle_state() -> None:
    from uvm_correction.core.arm.description import ArmDescription
    from uvm_correction.core.rotation import quaternion_from_angles
    from uvm_correction.core.world.config import WorldConfig
    from uvm_correction.core.world.mujoco_world import MujocoWorld
    from uvm_correction.nodes.arm_plant import place_prescribed_vehicle

    description = ArmDescription(default_urdf_path(), mount_position=(0.1, -0.2, 0.6))
    checked, fast = MujocoWorld(WorldConfig(arm=description)), MujocoWorld(WorldConfig(arm=description))
    q0 = np.array([0.1, 1.9, -2.2])
    for world in (checked, fast):
        world.reset(q0)
    for k in range(50):
        t = k * 1e-3
        quaternion = quaternion_from_angles(0.05 * t, 0.1 + 0.2 * t, -0.03)
        rotation = matrix_from_quaternion(quaternion)
        p, v = np.array([0.01 * t, -0.02 * t, 0.3 * t * t]), np.array([0.01, -0.02, 0.6 * t])
        w, a, dw = np.array([0.05, 0.2, 0.0]), np.array([0.0, 0.0, 0.6]), np.array([0.01, 0.0, 0.02])
        checked.set_vehicle_state(p, rotation, rotation.T @ v, w, acceleration=a, angular_acceleration=dw)
        place_prescribed_vehicle(fast, p, quaternion, v, w, a, dw)
        for world in (checked, fast):
            world.step([1.0, -2.0, 0.5])
    assert np.abs(checked.joint_positions() - fast.joint_positions()).max() < 1e-12  # measured 0
    assert np.abs(checked.vehicle_pose()[0] - fast.vehicle_pose()[0]).max() < 1e-12


def test_thrust_saturated_longer_than_the_warning_is_a_warn_status() -> None:
    # A 2 m/s current: the BlueROV2 Heavy's thrusters (51.5 N forward each) cannot hold station.
    overrides = _params(
        engine="mujoco",
        vehicle="free",
        drive="servo",
        initial_positions=[0.3, 0.4, -0.9],
        **{"world.sea.current": [2.0, 0.0, 0.0], "world.station_keeping.saturation_warning": 0.1},
    )
    with free_vehicle_graph(overrides) as g:
        g.advance(0.5, skip=("truth/vehicle_pose", "truth/imu"))
        status = g.last_status()  # the one sent when the saturation passed 0.1 s, or a later one
        values = {v.key: v.value for v in status.values}
        assert float(values["thrust saturated for [s]"]) >= 0.1
        assert g.node.world.thrust_saturated_for() > 0.3  # measured 0.5 s: from the start
        assert "thrust saturated for more than 0.1 s" in status.message
        assert np.isfinite(g.node.world.vehicle_pose()[0]).all()
