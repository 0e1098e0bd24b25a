"""arm_plant's grid step in process: CPU per 1 ms step, optionally profiled (issue 21).

Builds the ``arm_plant`` node from a graph params file (its ``arm_plant`` section, with ``--set``
overrides), feeds it a 100 Hz command stream and, for a prescribed vehicle, a moving truth directly
(no other process, no DDS traffic in), and advances its plant 2 s in 10 ms slices, publishing each
state as the node does. Prints the CPU time per grid step; ``--profile`` adds cProfile's table
(what the per-step Python costs, term by term). The machine is shared: the load average is printed.

    .venv/bin/python bench/bench_plant_step.py config/paper_engine_graph.yaml --profile
    .venv/bin/python bench/bench_plant_step.py config/paper_engine_graph.yaml \
        --set world.load_feedforward=none --set world.cs_integral=false
"""

from __future__ import annotations

import argparse
import cProfile
import math
import os
import pstats
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
import yaml
from rclpy.context import Context
from rclpy.parameter import Parameter

from uvm_correction.core.rotation import quaternion_from_angles
from uvm_correction.nodes.arm_plant import ArmPlantNode

DURATION = 2.0
"""[s] of the plant's grid measured."""
SLICE = 0.01
"""[s] advanced per call, as the node's 100 Hz timer does."""


def _flat(values: dict[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    for key, value in values.items():
        if isinstance(value, dict):
            yield from _flat(value, f"{prefix}{key}.")
        else:
            yield prefix + key, value


def _value(text: str) -> object:
    loaded: object = yaml.safe_load(text)
    return loaded


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("params", type=Path, help="a graph params file with an arm_plant section")
    parser.add_argument("--set", action="append", default=[], help="NAME=VALUE, an arm_plant parameter")
    parser.add_argument("--profile", action="store_true", help="print cProfile's table (slower)")
    args = parser.parse_args(argv)
    values = yaml.safe_load(args.params.read_text())["arm_plant"]["ros__parameters"]
    overrides = [Parameter(name, value=value) for name, value in _flat(values)]
    for item in args.set:
        name, _, text = item.partition("=")
        overrides.append(Parameter(name, value=_value(text)))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.pop("ROS_STATIC_PEERS", None)
    context = Context()
    rclpy.init(context=context)
    try:
        node = ArmPlantNode(context=context, parameter_overrides=overrides)
        plant = node.plant
        start = np.array(values.get("initial_positions") or [0.1, 1.9, -2.2], dtype=float)
        for k in range(round(DURATION / SLICE) + 2):
            t = k * SLICE
            plant.command(t, start + 0.05 * math.sin(t))
            if node.vehicle != "free":
                node.truth.add(
                    t,
                    np.array([0.1 * math.sin(t), 0.0, 0.05 * t]),
                    quaternion_from_angles(0.05 * math.sin(t), 0.03 * math.sin(2.0 * t), 0.0),
                )
                node.body_rates.add(t, np.array([0.05 * math.cos(t), 0.06 * math.cos(2.0 * t), 0.0]))
                node.specific_force.add(t, np.array([0.0, 0.0, 9.81]))
        node._epoch_ns = 10**18  # the node's clock epoch, as its first tick sets it: stamps for publishing
        plant.advance_to(0.0)
        steps_before = plant.steps
        profile = cProfile.Profile()
        cpu_before = time.process_time()
        if args.profile:
            profile.enable()
        t = 0.0
        while t < DURATION:
            t += SLICE
            plant.advance_to(t)
            node._publish_new_state()
        if args.profile:
            profile.disable()
        steps = plant.steps - steps_before
        cpu = time.process_time() - cpu_before
        print(
            f"{args.params.name} {' '.join(args.set)}: {steps} steps, "
            f"{cpu / steps * 1e6:.0f} us of CPU a step "
            f"(with the {1 / SLICE:.0f} Hz publication{', profiled' if args.profile else ''}); "
            f"load average {os.getloadavg()[0]:.1f}"
        )
        if args.profile:
            pstats.Stats(profile).sort_stats("tottime").print_stats(30)
        node.destroy_node()
    finally:
        context.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
