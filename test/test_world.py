"""The MuJoCo world (core/world): kinematics against the package's FK, bad input, the prescribed vehicle."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from uvm_correction.core.arm.description import ArmDescription
from uvm_correction.core.arm.serial_arm import SerialArm
from uvm_correction.core.rotation import rotation_matrix
from uvm_correction.core.world.config import WorldConfig
from uvm_correction.core.world.mujoco_world import MujocoWorld

CONFIG = Path(__file__).resolve().parents[1] / "config"
PUMA = ArmDescription(CONFIG / "puma3.urdf", mount_position=(0.1, -0.2, 0.6))
ALPHA = ArmDescription(
    CONFIG / "arms" / "reach_alpha5.urdf",
    mount_position=(0.0, 0.25, -0.25),
    mount_rpy=(0.0, 0.0, -math.pi / 2),
    base_link="alpha_base_link",
    tip_link="alpha_tool",
    joints=("axis_e", "axis_d", "axis_c", "axis_b"),
    velocity_limits=(2.0,),
)
BRAVO = ArmDescription(
    CONFIG / "arms" / "reach_bravo7.urdf",
    mount_position=(0.0, 0.3, -0.3),
    mount_rpy=(0.1, -0.2, 0.3),
    tip_link="bravo_tool",
)


def _random_joints(arm: SerialArm, rng: np.random.Generator) -> np.ndarray:
    lower = np.where(np.isfinite(arm.limits.lower), arm.limits.lower, -math.pi)
    upper = np.where(np.isfinite(arm.limits.upper), arm.limits.upper, math.pi)
    return rng.uniform(lower, upper)


@pytest.mark.parametrize("description", [PUMA, ALPHA, BRAVO], ids=["puma3", "alpha5", "bravo7"])
def test_the_engines_effector_is_the_packages_fk(description: ArmDescription) -> None:
    """MuJoCo's parser and kinematics against Pinocchio's, 200 random joint vectors, on a turned vehicle."""
    world = MujocoWorld(WorldConfig(arm=description))
    arm = SerialArm.from_description(description)
    assert world.joint_names == arm.joint_names
    rng = np.random.default_rng(7)
    vehicle_p = np.array([0.3, -0.2, 0.1])
    vehicle_r = rotation_matrix(0.2, -0.5, 0.3)
    worst_body, worst_world, worst_rotation = 0.0, 0.0, 0.0
    for _ in range(200):
        q = _random_joints(arm, rng)
        world.reset(q)
        world.set_vehicle_state(vehicle_p, vehicle_r, np.zeros(3), np.zeros(3))
        p_body, r_body = world.effector_pose_body()
        own_p, own_r = arm.forward_pose(q)
        worst_body = max(worst_body, float(np.linalg.norm(p_body - own_p)))
        worst_rotation = max(worst_rotation, float(np.abs(r_body - own_r).max()))
        p_world, _ = world.effector_pose_world()
        worst_world = max(worst_world, float(np.linalg.norm(p_world - (vehicle_p + vehicle_r @ own_p))))
    # measured 2e-16 to 5e-16 m (puma3, alpha5, bravo7); the target is 1e-9 m
    assert worst_body <= 1e-9
    assert worst_world <= 1e-9
    assert worst_rotation <= 1e-9


def test_joint_state_in_the_descriptions_order_and_torques_move_the_joints() -> None:
    world = MujocoWorld(WorldConfig(arm=PUMA))
    world.reset([0.0, 0.5, -1.0])
    for _ in range(100):
        world.step([0.0, 0.0, 1.0])
    velocity = world.joint_velocities()
    # measured 0.59 rad/s at the elbow; the waist 2.9e-6 rad/s (the links' fluid forces couple them)
    assert velocity[2] > 0.3 and abs(velocity[0]) < 1e-5
    assert world.time == pytest.approx(0.1)
    assert np.all(np.isfinite(world.joint_positions()))


def test_a_neutral_arm_at_rest_on_a_still_vehicle_stays_at_rest() -> None:
    world = MujocoWorld(WorldConfig(arm=ALPHA))
    q0 = np.array([math.pi, 0.5, -0.5, 0.0])
    world.reset(q0)
    for _ in range(500):
        world.step(np.zeros(4))
    # measured 0 (1e-16 rad): weight and buoyancy cancel per link
    assert np.abs(world.joint_positions() - q0).max() < 1e-12


def test_the_prescribed_vehicle_follows_the_given_motion_and_the_arm_feels_it() -> None:
    """A vehicle spun up in yaw at 1 rad/s^2: it follows exactly; a limp waist stays behind in the world."""
    world = MujocoWorld(WorldConfig(arm=PUMA, water_density=0.0, gravity=0.0))
    world.reset([0.0, 0.0, 0.0])
    spin = 1.0
    for _ in range(1000):
        t = world.time
        world.set_vehicle_state(
            np.zeros(3),
            rotation_matrix(0.0, 0.5 * spin * t**2, 0.0),
            np.zeros(3),
            [0.0, 0.0, spin * t],
            acceleration=np.zeros(3),
            angular_acceleration=[0.0, 0.0, spin],
        )
        world.step(np.zeros(3))
    position, _ = world.vehicle_pose()
    _, w = world.vehicle_twist()
    assert np.abs(position).max() < 1e-12
    # the state is set before each step and the engine moves it one step on: w = spin * (t + h)
    assert w[2] == pytest.approx(spin * world.time, abs=1e-9)
    # the vehicle turned 0.5 rad; the waist, free, turned back by nearly as much (measured -0.37 rad:
    # the mount's offset from the yaw axis drags the arm round a little)
    assert -0.5 < world.joint_positions()[0] < -0.3


@pytest.mark.parametrize(
    "changes, words",
    [
        ({"joints": ("joint_1", "joint_9")}, "joint_9"),
        ({"mount_position": (0.0, 0.1, 0.0)}, "inside the vehicle's hull"),
    ],
)
def test_bad_arm_input_is_refused_naming_it(changes: dict[str, object], words: str) -> None:
    description = ArmDescription(**{**PUMA.__dict__, **changes})
    with pytest.raises(ValueError, match=words.replace("'", ".")):
        MujocoWorld(WorldConfig(arm=description))


def test_a_link_without_inertia_is_named(tmp_path: Path) -> None:
    text = (CONFIG / "puma3.urdf").read_text()
    start = text.index("<inertial>", text.index('<link name="link_2">'))
    end = text.index("</inertial>", start) + len("</inertial>")
    bare = tmp_path / "bare.urdf"
    bare.write_text(text[:start] + text[end:])
    with pytest.raises(ValueError, match=r"link 'link_2'.*no inertia"):
        MujocoWorld(WorldConfig(arm=ArmDescription(bare, mount_position=(0.1, -0.2, 0.6))))


def test_a_urdf_mujoco_cannot_load_is_refused(tmp_path: Path) -> None:
    text = (CONFIG / "puma3.urdf").read_text()
    # a collision mesh that is not there: Pinocchio reads the kinematics, MuJoCo needs the file
    broken = text.replace(
        '<geometry><cylinder radius="0.05" length="0.05"/></geometry>\n    </collision>',
        '<geometry><mesh filename="missing_part.stl"/></geometry>\n    </collision>',
        1,
    )
    assert broken != text
    path = tmp_path / "broken.urdf"
    path.write_text(broken)
    with pytest.raises(ValueError, match="MuJoCo cannot load it"):
        MujocoWorld(WorldConfig(arm=ArmDescription(path, mount_position=(0.1, -0.2, 0.6))))


def test_bad_step_and_state_input_is_a_clear_error() -> None:
    world = MujocoWorld(WorldConfig(arm=PUMA))
    with pytest.raises(ValueError, match="joint_torque"):
        world.step([0.0, float("nan"), 0.0])
    with pytest.raises(ValueError, match="joint_torque"):
        world.step([0.0, 0.0])
    with pytest.raises(ValueError, match="vehicle rotation"):
        world.set_vehicle_state(np.zeros(3), 2.0 * np.eye(3), np.zeros(3), np.zeros(3))


def test_momentum_is_kept_while_the_arm_swings_the_free_vehicle() -> None:
    """Thrusters and fluid forces off, neutral buoyancy: the combined centre of mass stays put
    while the arm swings, and the vehicle's attitude answers the arm (the coupling is the engine's)."""
    from uvm_correction.core.world.config import StationKeeping

    world = MujocoWorld(
        WorldConfig(
            arm=ALPHA,
            vehicle="free",
            fluid_forces=False,
            neutral_vehicle=True,
            station_keeping=StationKeeping(enabled=False),
        )
    )
    world.reset([math.pi, 0.5, -0.5, 0.0])

    def centre_of_mass() -> np.ndarray:
        import mujoco

        mujoco.mj_kinematics(world.model, world.data)
        mujoco.mj_comPos(world.model, world.data)
        return np.array(world.data.subtree_com[world.built.vehicle_body])

    start = centre_of_mass()
    while world.time < 1.0:
        t = world.time
        world.step([0.05 * math.sin(3 * t), 0.08 * math.sin(2 * t), 0.03, 0.0])
    drift = float(np.abs(centre_of_mass() - start).max())
    _, rotation = world.vehicle_pose()
    tilt = math.acos((float(np.trace(rotation)) - 1.0) / 2.0)
    swing = float(np.abs(world.joint_positions() - [math.pi, 0.5, -0.5, 0.0]).max())
    # measured 7.4e-10 m with rk4 at 1 ms (first-order integrators: 1e-5 m); target 1e-6 m
    assert drift < 1e-6
    assert swing > 0.4  # measured 1.14 rad
    assert tilt > 0.045  # measured 0.136 rad: the arm turns the vehicle


def test_the_free_vehicle_holds_station_in_calm_water() -> None:
    """Station keeping on, calm water, the arm still: the vehicle stays where it starts."""
    world = MujocoWorld(WorldConfig(arm=ALPHA, vehicle="free"))
    world.reset([math.pi, 0.5, -0.5, 0.0])
    while world.time < 1.0:
        world.step(np.zeros(4))
    position, _ = world.vehicle_pose()
    # the thrusters' trim is preset to the weight and buoyancy at rest: measured 1.7e-17 m
    assert np.abs(position).max() < 1e-12
    assert world.thrust_saturated_for() == 0.0


def test_thrust_held_at_its_limit_is_timed() -> None:
    """Thrusters too weak for the current: saturation_for grows past the warning's second."""
    import dataclasses

    from uvm_correction.core.world.config import SeaState, VehicleModel

    weak = VehicleModel()
    weak = dataclasses.replace(
        weak,
        thrusters=tuple(dataclasses.replace(t, forward_limit=0.2, reverse_limit=0.2) for t in weak.thrusters),
    )
    world = MujocoWorld(
        WorldConfig(arm=ALPHA, vehicle="free", vehicle_model=weak, sea=SeaState(current=(0.5, 0.0, 0.0)))
    )
    world.reset([math.pi, 0.5, -0.5, 0.0])
    while world.time < 1.5:
        world.step(np.zeros(4))
    # 0.2 N per thruster against the trim of the 0.5 m/s current's drag: clipped from the start
    assert world.thrust_saturated_for() > 1.0
    assert np.abs(world.thrust()).max() == pytest.approx(0.2)
    assert np.all(np.isfinite(world.vehicle_pose()[0]))
