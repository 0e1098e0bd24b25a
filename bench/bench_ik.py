"""Cost of one warm-started IK solve per arm, on the corrected target stream of its scenario.

For each scenario the body-frame targets (and, in pose mode, the tool rotations
``R* = R^T R_target``) of the corrected run are solved in order, each near the
previous solution and started from the last two extrapolated, as ``ipk`` does:
at every control tick (1 kHz) and at every tenth (100 Hz). Per arm: the mean,
median and 99th percentile time of one :meth:`SerialArm.solve` [us], the mean
number of Jacobians per solve, and the largest error left [m, rad]. The paper's arm also gets its closed form
(:meth:`ArmModel.inverse`) and the numeric IK on the same URDF.

If ``pink`` (pin-pink, with the daqp QP solver) can be imported, its
differential IK (one FrameTask, the configuration limits as QP constraints) is
timed too (6-joint arm): the cost of one step, and the steps it needs to bring the error below
1e-6 m on the same stream. It is not a dependency of the package: to try it,
install ``pin-pink qpsolvers daqp`` into a separate folder and put it on
PYTHONPATH. Run from the repository root::

    .venv/bin/python bench/bench_ik.py [--quick]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from uvm_correction.core.arm.closed_form import ArmModel
from uvm_correction.core.arm.serial_arm import SerialArm, extrapolated_guess
from uvm_correction.core.runners.scenario import Scenario, load_scenario
from uvm_correction.core.runners.simulator import _inputs, load_arm

SCENARIOS = ("paper_scenario.yaml", "alpha5_scenario.yaml", "eca5e_scenario.yaml", "bravo7_scenario.yaml")
TARGET_US = 100.0
"""The target for one warm-started solve of a 6-joint arm [us]."""


def stream(scenario: Scenario, arm: SerialArm) -> tuple[np.ndarray, np.ndarray | None]:
    """The corrected run's body-frame targets (M, 3) and tool rotations (M, 3, 3) or None."""
    inputs = _inputs(scenario, True, arm, fast=True)
    if inputs.target_rotation is None or inputs.vehicle is None:
        return inputs.target_body, None
    rotations = np.einsum("nji,jk->nik", inputs.vehicle.rotation, inputs.target_rotation)
    return inputs.target_body, rotations


def timed(solve: Callable[[int], None], count: int) -> np.ndarray:
    """Per-call times [us] of ``solve(i)`` for i in range(count)."""
    times = np.empty(count)
    clock = time.perf_counter_ns
    for i in range(count):
        start = clock()
        solve(i)
        times[i] = (clock() - start) * 1e-3
    return times


def describe(label: str, times: np.ndarray, extra: str = "") -> str:
    return (
        f"  {label:<34} mean {np.mean(times):6.1f} us, median {np.median(times):6.1f}, "
        f"p99 {np.percentile(times, 99):6.1f}{extra}"
    )


def bench_numeric(arm: SerialArm, targets: np.ndarray, rotations: np.ndarray | None) -> str:
    first = arm.solve(targets[0], None, None if rotations is None else rotations[0]).q
    previous: list[np.ndarray | None] = [first, None]
    iterations, worst = [], [0.0, 0.0]

    def solve(i: int) -> None:
        guess = extrapolated_guess(previous[0], previous[1])
        result = arm.solve(targets[i], previous[0], None if rotations is None else rotations[i], guess=guess)
        previous[1], previous[0] = previous[0], result.q
        iterations.append(result.iterations)
        worst[0] = max(worst[0], result.miss_distance)
        worst[1] = max(worst[1], result.rotation_miss)

    times = timed(solve, len(targets))
    extra = f"; {np.mean(iterations):.2f} Jacobians/solve, error left <= {worst[0]:.1e} m"
    if rotations is not None:
        extra += f", {worst[1]:.1e} rad"
    return describe(f"numeric IK, {arm.dof} joints ({arm.target_mode})", times, extra)


def bench_closed_form(arm: ArmModel, targets: np.ndarray) -> str:
    previous = [arm.inverse(targets[0])]

    def solve(i: int) -> None:
        previous[0] = arm.inverse(targets[i], previous[0])

    return describe("closed form, 3 joints", timed(solve, len(targets)))


def bench_pink(arm: SerialArm, targets: np.ndarray, rotations: np.ndarray | None, period: float) -> str:
    try:
        import pink
        from pink.limits import ConfigurationLimit
        from pink.tasks import FrameTask
    except ImportError:
        return "  pink: not importable (not installed)"
    root = arm.root_in_body
    first = arm.solve(targets[0], None, None if rotations is None else rotations[0]).q
    configuration = pink.Configuration(arm.model, arm.model.createData(), first)
    task = FrameTask(
        arm.effector_frame, position_cost=1.0, orientation_cost=1.0 if rotations is not None else 0.0
    )
    limits = [ConfigurationLimit(arm.model)]
    steps, step_times = [], []
    for i in range(len(targets)):
        rotation = np.eye(3) if rotations is None else root.rotation.T @ rotations[i]
        task.set_target(pin.SE3(rotation, root.rotation.T @ (targets[i] - root.translation)))
        count = 0
        while count < 50:
            count += 1
            start = time.perf_counter_ns()
            velocity = pink.solve_ik(configuration, [task], period, solver="daqp", limits=limits)
            configuration.integrate_inplace(velocity, period)
            step_times.append((time.perf_counter_ns() - start) * 1e-3)
            error = task.compute_error(configuration)
            if np.linalg.norm(error[:3]) < 1e-6 and (rotations is None or np.linalg.norm(error[3:]) < 1e-6):
                break
        steps.append(count)
    times = np.array(step_times)
    return describe(
        "pink + daqp, one differential step",
        times,
        f"; {np.mean(steps):.2f} steps/target to 1e-6 (so ~{np.mean(steps) * np.mean(times):.0f} us/solve)",
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 s of each scenario instead of the whole run")
    args = parser.parse_args()
    for name in SCENARIOS:
        scenario = load_scenario(name)
        if args.quick:
            scenario = scenario.with_changes(duration=2.0)
        arm = load_arm(scenario)
        targets, rotations = stream(scenario, arm)
        for label, stride in (("1 kHz", 1), ("100 Hz", 10)):
            sub_targets = targets[::stride]
            sub_rotations = None if rotations is None else rotations[::stride]
            print(f"{scenario.name} ({label} stream, {len(sub_targets)} targets)")
            if isinstance(arm, ArmModel):
                print(bench_closed_form(arm, sub_targets))
                numeric = SerialArm.from_description(scenario.arm_description())
                print(bench_numeric(numeric, sub_targets, None))
            else:
                print(bench_numeric(arm, sub_targets, sub_rotations))
                if arm.dof >= 6:
                    print(bench_pink(arm, sub_targets, sub_rotations, scenario.control_period * stride))
    print(f"target: <= {TARGET_US:.0f} us per warm-started solve for 6 joints")


if __name__ == "__main__":
    main()
