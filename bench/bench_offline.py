"""Speed of the offline simulator on the paper's scenario: simulated seconds per wall second.

Prints one run (best of a few) and a batch of scenario variants run in parallel
on every core, each with its ratio to the 50x real-time target. Run from the
repository root::

    .venv/bin/python bench/bench_offline.py
"""

from __future__ import annotations

import multiprocessing
import os
import time

from uvm_correction.core.runners.scenario import MeasurementModel, Scenario, load_scenario
from uvm_correction.core.runners.simulator import LEAD_IN, load_arm, simulate

TARGET = 50.0
"""Simulated seconds per wall second wanted."""
REPEATS = 5


def simulated_seconds(scenario: Scenario) -> float:
    """The run's simulated span, lead-in included."""
    return LEAD_IN + scenario.duration


def variants(scenario: Scenario) -> list[Scenario]:
    """The paper's scenario with other latencies, speeds and control laws."""
    return [
        scenario,
        scenario.with_changes(measurement=MeasurementModel(latency=0.005)),
        scenario.with_changes(measurement=MeasurementModel(latency=0.02)),
        scenario.with_changes(speed=0.05),
        scenario.with_changes(speed=0.08),
        scenario.with_changes(control_law="proportional"),
    ]


def _run(scenario: Scenario) -> float:
    simulate(scenario, arm=load_arm(scenario))
    return simulated_seconds(scenario)


def report(label: str, simulated: float, wall: float) -> None:
    rate = simulated / wall
    verdict = "met" if rate >= TARGET else "not met"
    print(
        f"{label:44s} {simulated:6.1f} s in {wall:7.3f} s wall: {rate:7.1f}x real time "
        f"({rate / TARGET:5.2f} of the {TARGET:.0f}x target, {verdict})"
    )


def main() -> None:
    scenario = load_scenario()
    arm = load_arm(scenario)
    simulate(scenario, arm=arm)  # warm caches (floating model, imports)
    walls = []
    for _ in range(REPEATS):
        started = time.perf_counter()
        simulate(scenario, arm=arm)
        walls.append(time.perf_counter() - started)
    report("single run (best of 5)", simulated_seconds(scenario), min(walls))
    report("single run (mean of 5)", simulated_seconds(scenario), sum(walls) / len(walls))

    batch = variants(scenario)
    workers = os.cpu_count() or 1
    with multiprocessing.get_context("fork").Pool(workers) as pool:
        pool.map(_run, batch[:workers])  # start-up and warm-up outside the timing
        started = time.perf_counter()
        simulated = sum(pool.map(_run, batch))
        wall = time.perf_counter() - started
    report(f"batch of {len(batch)} scenarios on {workers} processes", simulated, wall)


if __name__ == "__main__":
    main()
