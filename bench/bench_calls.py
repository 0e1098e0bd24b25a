"""Per-call costs of the kinematics, dynamics and correction, with their targets where one exists.

Each figure is the best of several timed loops, in microseconds per call (or
per sample for the vectorised forms). Run from the repository root::

    .venv/bin/python bench/bench_calls.py
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from uvm_correction.core.arm.dynamics import BaseMotion, WaterProperties, inverse_dynamics
from uvm_correction.core.correction.transform import correct
from uvm_correction.core.rotation import rotation_matrix
from uvm_correction.core.runners.scenario import load_scenario
from uvm_correction.core.runners.simulator import load_arm

ROUNDS = 5
BATCH = 10_000


def per_call(function: Callable[[], object], calls: int, per: int = 1) -> float:
    """Best over ROUNDS of the mean time [us] of one call of ``function`` (divided by ``per``)."""
    function()
    best = float("inf")
    for _ in range(ROUNDS):
        started = time.perf_counter()
        for _ in range(calls):
            function()
        best = min(best, (time.perf_counter() - started) / calls)
    return best * 1e6 / per


def report(label: str, microseconds: float, target: float | None = None) -> None:
    if target is None:
        print(f"{label:66s} {microseconds:9.2f} us")
    else:
        verdict = "met" if microseconds <= target else "not met"
        print(f"{label:66s} {microseconds:9.2f} us   (target <= {target:g} us: {verdict})")


def main() -> None:
    scenario = load_scenario()
    arm = load_arm(scenario)
    q = np.array([0.2, 0.4, -0.9])
    target = arm.forward(q)
    near = q + 0.05
    base = BaseMotion(
        rotation=rotation_matrix(0.05, -0.03, 0.04),
        angular_velocity=np.array([0.1, -0.05, 0.08]),
        angular_acceleration=np.array([0.2, 0.1, -0.1]),
        linear_velocity=np.array([0.1, -0.06, 0.06]),
        linear_acceleration=np.array([-0.2, 0.09, -0.12]),
    )
    qd, qdd = np.array([0.1, -0.2, 0.3]), np.array([0.5, -0.4, 0.2])
    water = WaterProperties()

    rng = np.random.default_rng(0)
    world = rng.uniform(-0.3, 0.3, (BATCH, 3)) + [0.1, 0.3, 1.0]
    offsets = rng.uniform(-0.05, 0.05, (BATCH, 3))
    rotations = rotation_matrix(*rng.uniform(-0.06, 0.06, (3, BATCH)))
    p1, c1, r1 = world[0], offsets[0], rotations[0]
    configurations = rng.uniform(-1.0, 1.0, (BATCH, 3))

    report("closed-form IK, no q_previous", per_call(lambda: arm.inverse(target), 20_000), 20.0)
    report("closed-form IK, with q_previous", per_call(lambda: arm.inverse(target, near), 20_000), 20.0)
    targets = arm.forward_many(configurations * [1.0, 0.5, 0.5] + [0.0, 0.5, -1.0])
    report(
        f"closed-form IK series, vectorised (per sample, N={BATCH})",
        per_call(lambda: arm.inverse_many_vectorised(targets), 3, BATCH),
        20.0,
    )
    report(
        f"closed-form IK series, sample by sample (per sample, N={BATCH})",
        per_call(lambda: arm.inverse_many(targets), 1, BATCH),
        20.0,
    )
    report(
        "numeric IK (damped least squares, from 0.05 rad off)",
        per_call(lambda: arm.solve(target, near), 500),
    )
    report("DK, Pinocchio (forward)", per_call(lambda: arm.forward(q), 20_000))
    report(
        f"DK, closed form vectorised (per sample, N={BATCH})",
        per_call(lambda: arm.forward_many(configurations), 50, BATCH),
    )
    report("jacobian, Pinocchio", per_call(lambda: arm.jacobian(q), 20_000))
    report("inverse dynamics, dry", per_call(lambda: inverse_dynamics(arm, q, qd, qdd, base, None), 3_000))
    report(
        "inverse dynamics, in water", per_call(lambda: inverse_dynamics(arm, q, qd, qdd, base, water), 3_000)
    )
    report("correction P* = R^T (P - Pc), one sample", per_call(lambda: correct(p1, c1, r1), 20_000), 5.0)
    report(
        f"correction, vectorised (per sample, N={BATCH})",
        per_call(lambda: correct(world, offsets, rotations), 50, BATCH),
        5.0,
    )


if __name__ == "__main__":
    main()
