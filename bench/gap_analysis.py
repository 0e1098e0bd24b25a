"""Where the node graph's error comes from: the offline loop with the graph's conditions added one by one.

The offline simulator gives q* at every 1 ms tick from exact measurements.
The graph differs in three ways, each added here on top of the previous one,
all else (scenario, IK, reference estimator, control law, actuator) the same:

1. program points (and so q*) at the FPS rate (100 Hz) instead of every tick:
   the plant's reference estimator fits the last ``window`` q* samples and
   extrapolates to each 1 ms tick;
2. the vehicle measured at the graph's sensor rates (nav 50 Hz, gyro 100 Hz)
   and paired by CMT as it does when the sample at the target's stamp has
   not arrived yet: Pc extrapolated linearly from the last two fixes, R from
   the last attitude integrated with the last body rate;
3. a transport delay d from a q*'s stamp to the plant (the three hops
   FPS -> CMT -> IPK -> plant): at tick t the estimator knows only samples
   stamped <= t - d.

Then the same rows with the reference estimator's fit of degree 3 instead of
2 (``reference_degree`` of ``arm_plant``): on q* sampled at 100 Hz the
quadratic's lag in q*'' dominates the whole error, and the cubic removes it.

It prints eps_max and eps_rms to P(t) over [0, 10] s for each row. Run:
``.venv/bin/python bench/gap_analysis.py``.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
import pinocchio as pin

from uvm_correction.core.correction.transform import correct, uncorrect
from uvm_correction.core.drives.actuator import ActuatorParameters, DiscreteActuator
from uvm_correction.core.drives.control import ReferenceEstimator
from uvm_correction.core.rotation import rotation_matrix
from uvm_correction.core.runners.metrics import point_deviation
from uvm_correction.core.runners.scenario import Scenario, load_scenario
from uvm_correction.core.runners.simulator import LEAD_IN, load_arm, make_controller, track

FloatArray = np.ndarray


def measured_at(
    scenario: Scenario, stamps: FloatArray, nav_rate: float | None, gyro_rate: float | None
) -> tuple[FloatArray, FloatArray]:
    """(Pc, R) at ``stamps`` from sensors sampled at the given rates (None: exact at each stamp)."""
    motion = scenario.vehicle_motion
    exact = motion.sample(stamps)
    position = exact.position.copy()
    rotation = exact.rotation().copy()
    if nav_rate is not None:
        period = 1.0 / nav_rate
        last = np.floor(stamps / period + 1e-9) * period
        p1, p0 = motion.sample(last).position, motion.sample(last - period).position
        position = p1 + (p1 - p0) * ((stamps - last) / period)[:, None]
    if gyro_rate is not None:
        period = 1.0 / gyro_rate
        last = np.floor(stamps / period + 1e-9) * period
        sampled = motion.sample(last)
        rates = sampled.angular_velocity_body()
        base = rotation_matrix(sampled.angles[:, 0], sampled.angles[:, 1], sampled.angles[:, 2])
        for k, dt in enumerate(stamps - last):
            rotation[k] = base[k] @ pin.exp3(rates[k] * dt)
    return position, rotation


def run(
    scenario: Scenario,
    *,
    command_rate: float | None,
    nav_rate: float | None = None,
    gyro_rate: float | None = None,
    delay: float = 0.0,
    degree: int = 2,
    window: int = 5,
) -> tuple[float, float]:
    """(eps_max, eps_rms) [m] over [0, duration] under the given graph conditions."""
    h = scenario.control_period
    arm = load_arm(scenario)
    ticks = np.arange(-round(LEAD_IN / h), round(scenario.duration / h) + 1) * h
    step = h if command_rate is None else 1.0 / command_rate
    stamps = np.arange(ticks[0], ticks[-1] + step / 2, step)
    program = scenario.trajectory().sample_by_arc_length(stamps)
    pc, rotation = measured_at(scenario, stamps, nav_rate, gyro_rate)
    q_targets = arm.inverse_many_vectorised(correct(program.position, pc, rotation))

    estimator = ReferenceEstimator(joints=3, window=window, degree=degree, max_extrapolation=0.25)
    reference = (np.empty((ticks.size, 3)), np.empty((ticks.size, 3)), np.empty((ticks.size, 3)))
    known = 0
    for k, t in enumerate(ticks):
        while known < stamps.size and stamps[known] <= t - delay + 1e-12:
            estimator.add(float(stamps[known]), q_targets[known])
            known += 1
        r = estimator.reference(float(t)) if known else None
        q0 = q_targets[0]
        reference[0][k], reference[1][k], reference[2][k] = (
            (r.position, r.velocity, r.acceleration) if r is not None else (q0, np.zeros(3), np.zeros(3))
        )
    actuator = ActuatorParameters(voltage_limit=scenario.voltage_limit)
    plant = DiscreteActuator(actuator, h, joints=3)
    loop = track(make_controller(scenario, actuator), plant, reference, q_targets[0], np.zeros(3))

    keep = ticks >= 0.0
    truth = scenario.vehicle_motion.sample(ticks[keep])
    effector = uncorrect(arm.forward_many(loop.positions[keep]), truth.position, truth.rotation())
    desired = scenario.trajectory().sample_by_arc_length(ticks[keep]).position
    eps = point_deviation(effector, desired)
    return float(np.max(eps)), float(np.sqrt(np.mean(eps**2)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fps-rate", type=float, default=100.0, help="[Hz] program point rate of the graph")
    parser.add_argument("--nav-rate", type=float, default=50.0, help="[Hz]")
    parser.add_argument("--gyro-rate", type=float, default=100.0, help="[Hz]")
    args = parser.parse_args()
    scenario = load_scenario()
    rows: list[tuple[str, dict[str, Any]]] = [  # run()'s keyword arguments
        ("offline: q* every 1 ms tick, exact sensors", {"command_rate": None}),
        (f"+ q* at {args.fps_rate:g} Hz", {"command_rate": args.fps_rate}),
        (
            f"+ nav {args.nav_rate:g} Hz, gyro {args.gyro_rate:g} Hz, extrapolated",
            {"command_rate": args.fps_rate, "nav_rate": args.nav_rate, "gyro_rate": args.gyro_rate},
        ),
    ]
    for delay in (0.002, 0.005, 0.010, 0.020):
        rows.append(
            (
                f"+ {delay * 1e3:g} ms from stamp to plant",
                {
                    "command_rate": args.fps_rate,
                    "nav_rate": args.nav_rate,
                    "gyro_rate": args.gyro_rate,
                    "delay": delay,
                },
            )
        )
    graph = {"command_rate": args.fps_rate, "nav_rate": args.nav_rate, "gyro_rate": args.gyro_rate}
    for delay in (0.0, 0.005, 0.010, 0.020, 0.050):
        label = f"degree 3: graph rates, {delay * 1e3:g} ms delay"
        rows.append((label, {**graph, "delay": delay, "degree": 3}))
    print("| condition | eps_max [mm] | eps_rms [mm] |\n|---|---:|---:|")
    for label, conditions in rows:
        eps_max, eps_rms = run(scenario, **conditions)
        print(f"| {label} | {eps_max * 1e3:.4f} | {eps_rms * 1e3:.4f} |", flush=True)


if __name__ == "__main__":
    main()
