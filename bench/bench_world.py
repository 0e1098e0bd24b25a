"""Speed of the physics world: the free BlueROV2-Heavy-class vehicle with the Alpha-5-class arm in the
shipped sea, stepped at 1 ms on one core (joint torques from the firmware servo holding a pose).

Prints the world's own real-time factor (MujocoWorld.step with the servo's torques, best of a few)
by the wall clock and per CPU second of this process (the figure on one core when other jobs share
the machine), against the 5x target, and the whole offline loop's (IK, servo, world) over a short
run. Run from the repository root::

    .venv/bin/python bench/bench_world.py
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from uvm_correction.core.drives.servo import JointServo, ServoLimits, ServoParameters, arm_joint_inertia
from uvm_correction.core.runners.scenario import load_scenario
from uvm_correction.core.runners.simulator import load_arm
from uvm_correction.core.runners.world_run import simulate_on_world, world_config
from uvm_correction.core.world.config import JointDrive
from uvm_correction.core.world.mujoco_world import MujocoWorld

TARGET = 5.0
"""Simulated seconds per wall second wanted of the free world at 1 ms."""
SCENARIO = Path(__file__).resolve().parents[1] / "config" / "bluerov2_heavy_alpha5_sea_scenario.yaml"
STEPS = 3000
REPEATS = 3


def world_rate() -> tuple[float, float]:
    """(simulated s per wall s, per CPU s of this process) of the world stepping, best of REPEATS."""
    scenario = load_scenario(SCENARIO)
    assert scenario.world is not None
    arm = load_arm(scenario)
    world = MujocoWorld(world_config(scenario, scenario.world, JointDrive()))
    q0 = np.array([np.pi, 0.5, -0.5, 0.0])
    best, best_cpu = 0.0, 0.0
    for _ in range(REPEATS):
        world.reset(q0)
        servo = JointServo(
            ServoParameters(), ServoLimits.from_joint_limits(arm.limits), arm_joint_inertia(arm.model, q0)
        )
        started, cpu = time.perf_counter(), time.process_time()
        for _ in range(STEPS):
            tau = servo.torque(world.time, world.joint_positions(), world.joint_velocities(), q0)
            world.step(tau)
        simulated = STEPS * world.config.timestep
        best = max(best, simulated / (time.perf_counter() - started))
        best_cpu = max(best_cpu, simulated / (time.process_time() - cpu))
    return best, best_cpu


def main() -> None:
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    with threadpool_limits(1):
        rate, cpu_rate = world_rate()
        verdict = "met" if cpu_rate >= TARGET else "not met"
        print(
            f"free world, 1 ms, servo torques: {rate:6.1f}x real time by the wall clock, "
            f"{cpu_rate:6.1f}x per CPU second of this process ({verdict}, target {TARGET:.0f}x on one core)"
        )
        scenario = load_scenario(SCENARIO).with_changes(duration=3.0)
        _, figures = simulate_on_world(scenario, corrected=True, arm=load_arm(scenario))
        print(f"whole offline loop (IK, servo, world), 4 s run: {figures.real_time_factor:6.1f}x real time")
        print(f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
