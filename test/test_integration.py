"""The integration examples run as a user's stack would run them: each node its own installed
process, the user's controller played by a double (test/doubles), nothing of the plant."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from conftest import eps_of_run, run_corrected

ROOT = Path(__file__).resolve().parents[1]
DOUBLES = ROOT / "test" / "doubles"
DURATION = 6.0
TOPICS = [
    "odom",
    "truth/vehicle_pose",
    "fps/target",
    "fps/program_start",
    "cmt/target",
    "ipk/effector_pose",
    "joint_states",
    "status",
]


@dataclass(frozen=True)
class ControllerCase:
    """A user's stack: the params and scenario files, the controller double and what it is told."""

    params: str
    scenario: str
    double: str
    name: str
    joints: tuple[str, ...]
    jaw: str
    initial: tuple[str, ...]
    """The arm deployed to its working pose before the correction is engaged [rad]."""
    command_topic: str
    max_bound: float
    """[m] bound on eps_max."""
    p99_bound: float
    """[m] bound on the point error's 99th percentile."""
    median_bound: float
    """[m] bound on the point error's median."""
    remaps: dict[str, str] = field(default_factory=dict)
    """Topic remaps of nav_gyro_sim and cmt."""


CASES = {
    # robot_localization-style Odometry (REP 103 frames, 30 Hz, exact) in, the Alpha 5 arm's
    # forward_position_controller out, read back by a double that moves the joints as commanded;
    # eps over the program from the double's joint_states and the truth. Target eps_max 2 mm:
    # measured 0.50-0.98 mm on an otherwise idle machine (p99 0.36-0.77 mm), 1.0-2.4 mm with two or
    # three busy processes beside it (p99 0.76-1.18 mm), 4.8 mm beside a second test run (p99
    # 2.9 mm, median 0.58 mm). A stalled process holds the joints at the last command while the
    # vehicle moves on, so eps_max and p99 measure the machine; the median, which a wrong lead,
    # order or frame moves by millimetres to decimetres, measures the wiring.
    "odometry_in_forward_position_controller_out": ControllerCase(
        params="integration_forward.yaml",
        scenario="alpha5_scenario.yaml",
        double="forward_controller.py",
        name="forward_position_controller",
        joints=("alpha_axis_b", "alpha_axis_c", "alpha_axis_d", "alpha_axis_e"),
        jaw="alpha_axis_a",
        initial=("1.80", "-1.57", "1.60", "3.53"),
        command_topic="forward_position_controller/commands",
        max_bound=10e-3,
        p99_bound=5e-3,
        median_bound=1.5e-3,  # measured 0.19-0.59 mm
    ),
    # mavros-style topics (remapped, best effort) in, the Bravo 7 arm in pose mode, a
    # JointTrajectoryController double moving the joints linearly to each point at time_from_start.
    # The double starts each segment from where the joints are at the command's receipt (100 Hz);
    # command_lead (0.027 s) is the measured delay from the target's stamp to the joints moving.
    # Measured over seven runs, three of them beside three busy processes: eps_max 0.87-1.27 mm,
    # p99 0.70-1.06 mm, median 0.34-0.63 mm.
    "mavros_odometry_and_imu_in_joint_trajectory_out": ControllerCase(
        params="integration_trajectory.yaml",
        scenario="bravo7_scenario.yaml",
        double="trajectory_controller.py",
        name="joint_trajectory_controller",
        joints=(
            "bravo_axis_g",
            "bravo_axis_f",
            "bravo_axis_e",
            "bravo_axis_d",
            "bravo_axis_c",
            "bravo_axis_b",
        ),
        jaw="bravo_axis_a",
        initial=("-0.08", "0.29", "-0.31", "-0.09", "-0.66", "-3.03"),
        command_topic="joint_trajectory_controller/joint_trajectory",
        max_bound=3e-3,
        p99_bound=2.5e-3,
        median_bound=1.5e-3,
        remaps={"odom": "/mavros/local_position/odom", "gyro/imu": "/mavros/imu/data"},
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_user_stack_through_the_graph(install_prefix: Path, tmp_path: Path, case: str) -> None:
    """The user's navigation in, the user's controller (a double) out; eps over the program."""
    stack = CASES[case]
    params = ROOT / "config" / stack.params
    controller = [
        sys.executable,
        str(DOUBLES / stack.double),
        *("--name", stack.name, "--joints", *stack.joints, "--jaw", stack.jaw, "--initial", *stack.initial),
    ]
    result = run_corrected(
        install_prefix,
        tmp_path,
        params,
        DURATION,
        waited_for=("recorder", "nav_gyro_sim", "cmt", "ipk"),
        foreign=[(Path(stack.double).stem, controller)],
        topics=[
            *(topic for topic in TOPICS if topic not in stack.remaps),
            *stack.remaps.values(),
            stack.command_topic,
        ],
        remaps={"nav_gyro_sim": stack.remaps, "cmt": stack.remaps},
        plan_source="[LaunchStep(e) for e in ('recorder', 'nav_gyro_sim', 'fps', 'cmt', 'ipk')]",
    )
    assert result.returncode == 0, result.stdout + result.stderr

    row, errors = eps_of_run(tmp_path, case, params, DURATION, ROOT / "config" / stack.scenario)
    assert row.point.maximum <= stack.max_bound, row
    assert np.percentile(errors, 99) <= stack.p99_bound, row
    assert np.median(errors) <= stack.median_bound, row


def test_hold_keeps_the_gripper_put_in_the_world_and_release_does_not_jump(
    install_prefix: Path, tmp_path: Path
) -> None:
    """The paper's graph (plant included). The gripper rests on the first program point while the
    vehicle drifts; a pilot calls cmt/hold at t = -1 s and cmt/release at t = 3 s. While held,
    the effector (arm/effector_pose: world, from the truth) stays where it was latched though
    the vehicle keeps drifting and the program runs; after release the joints never move faster
    than their limits."""
    params = ROOT / "config" / "paper_graph.yaml"
    pilot = [sys.executable, str(DOUBLES / "pilot.py"), "--hold-at", "-1.0", "--release-at", "3.0"]
    bag = tmp_path / "run"
    result = run_corrected(install_prefix, tmp_path, params, DURATION, foreign=[("pilot", pilot)])
    assert result.returncode == 0, result.stdout + result.stderr
    answers = {}
    for line in (tmp_path / "logs" / "pilot.log").read_text().splitlines():
        parts = line.split(" ", 3)
        if len(parts) == 4 and parts[0].startswith("cmt/"):
            answers[parts[0]] = (int(parts[1]), parts[2] == "True", parts[3])
    assert set(answers) == {"cmt/hold", "cmt/release"}, answers
    assert answers["cmt/hold"][1] and answers["cmt/release"][1], answers

    from uvm_correction.bags.bag_io import joint_series, pose_series, read_bag
    from uvm_correction.reporting.report import arm_of_params_file

    series = read_bag(bag, ["/arm/effector_pose", "/joint_states"])
    stamps, effector, _ = pose_series(series["/arm/effector_pose"])
    hold_ns, release_ns = answers["cmt/hold"][0], answers["cmt/release"][0]
    latched = np.array([float(v) for v in answers["cmt/hold"][2].split("(")[1].split(")")[0].split(",")])
    held = (stamps >= hold_ns) & (stamps <= release_ns)
    drift = np.linalg.norm(effector[held] - latched, axis=1)  # latched: printed to 0.1 mm
    print(
        f"hold: effector within {drift.max() * 1e3:.3f} mm of where it was latched over {held.sum()} samples"
    )
    assert held.sum() > 100
    assert drift.max() <= 2e-3  # the target; measured 0.69 and 1.47 mm (load average 2-4)
    joint_ns, _, _, velocity, _ = joint_series(series["/joint_states"])
    after = joint_ns >= release_ns
    limits = arm_of_params_file(params).arm.limits.velocity
    fastest = np.max(np.abs(velocity[after]), axis=0)
    print(
        f"release: fastest joint velocities {np.round(fastest, 3).tolist()} rad/s, limits {limits.tolist()}"
    )
    assert np.all(fastest <= limits * 1.01)  # measured 0.38-0.41 rad/s at most against 3 rad/s
