"""CPU of each node's own code per input sample: its callbacks called directly, nothing published.

The nodes are built in one process from ``config/paper_graph.yaml``; every
publisher's ``publish`` is replaced by a list's ``append``, so the figures
leave out the middleware (publish, take, executor) and are the Python each
node runs per sample. The inputs are the paper's: ``nav/pose``, ``gyro/imu``
and ``fps/target`` built from the scenario's vehicle motion and path at
1 ms spacing, ending now; ``cmt``'s outputs feed ``ipk``, ``ipk``'s feed
``arm_plant``. The producers' timer callbacks (``nav_gyro_sim``, ``fps``)
are called as their timers would call them. ``arm_plant``'s 1 ms grid step
is timed on its core (``ArmPlant.advance_to`` over the commands' span).
Figures are the best of three passes, in microseconds per call::

    .venv/bin/python bench/bench_callbacks.py [--samples 3000]

rclpy runs in a child process with DDS confined to this machine (see
:mod:`common`).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from common import PYTHON, REPO, domain_id, ros_env

PARAMS = REPO / "config" / "paper_graph.yaml"
PERIOD_NS = 1_000_000
PASSES = 3


def per_call_us(function: Callable[[Any], object], inputs: Sequence[Any]) -> float:
    """Mean wall time [us] of ``function(x)`` over ``inputs``."""
    start = time.perf_counter()
    for x in inputs:
        function(x)
    return (time.perf_counter() - start) / len(inputs) * 1e6


def child(samples: int) -> None:
    import numpy as np
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from uvm_correction.core.rotation import quaternion_from_angles
    from uvm_correction.nodes.arm_plant import ArmPlantNode
    from uvm_correction.nodes.cmt import Cmt
    from uvm_correction.nodes.fps import Fps
    from uvm_correction.nodes.ipk import Ipk
    from uvm_correction.nodes.nav_gyro_sim import NavGyroSim
    from uvm_correction.ros.conversions import IDENTITY_QUATERNION, imu_to_msg, pose_to_msg

    rclpy.init(
        args=["bench", "--ros-args", "--params-file", str(PARAMS)],
        signal_handler_options=SignalHandlerOptions.NO,
    )
    nav, fps, cmt, ipk, plant = NavGyroSim(), Fps(), Cmt(), Ipk(), ArmPlantNode()
    outputs: dict[str, list[Any]] = {"cmt": [], "ipk": [], "other": []}
    kept = {cmt: ("cmt", "cmt/target"), ipk: ("ipk", "joint_command")}
    for node in (nav, fps, cmt, ipk, plant):
        key, topic = kept.get(node, ("other", ""))
        for publisher in node.publishers:
            sink = outputs[key if topic and publisher.topic_name.endswith(topic) else "other"]
            # Kept in a list instead of sent: the benchmark times the callbacks alone.
            publisher.publish = sink.append  # type: ignore[method-assign,assignment]

    end_ns = time.time_ns()
    stamps = [end_ns - (samples - k) * PERIOD_NS for k in range(samples)]
    t = (np.array(stamps) - stamps[0]) / 1e9
    motion = nav.motion.sample(t)
    y = fps.trajectory.y0 + 0.1 * t  # along the paper's path at its 0.1 m/s
    points = np.stack([fps.trajectory.gx(y), y, fps.trajectory.gz(y)], -1)
    rates = motion.angular_velocity_body()
    navs = [
        pose_to_msg(s, "world", p, IDENTITY_QUATERNION) for s, p in zip(stamps, motion.position, strict=True)
    ]
    gyros = [
        imu_to_msg(s, "body", quaternion_from_angles(*a), w, np.array([0.0, 0.0, 9.81]))
        for s, a, w in zip(stamps, motion.angles, rates, strict=True)
    ]
    targets = [pose_to_msg(s, "world", p, IDENTITY_QUATERNION) for s, p in zip(stamps, points, strict=True)]

    figures: dict[str, list[float]] = {}

    def record(name: str, value: float) -> None:
        figures.setdefault(name, []).append(value)

    ticks = [None] * samples
    for _ in range(PASSES):
        record("nav_gyro_sim nav timer", per_call_us(lambda _: nav._on_nav_timer(), ticks))
        record("nav_gyro_sim gyro timer", per_call_us(lambda _: nav._on_gyro_timer(), ticks))
        record("nav_gyro_sim truth timer", per_call_us(lambda _: nav._on_truth_timer(), ticks))
        record("fps timer", per_call_us(lambda _: fps._on_timer(), ticks))
    for _ in range(PASSES):  # cmt's inputs interleaved, as they arrive
        outputs["cmt"].clear()
        cmt.sync.clear()
        for check in cmt.stamp_checks.values():
            check.reset()
        nav_us = gyro_us = target_us = 0.0
        for n, g, p in zip(navs, gyros, targets, strict=True):
            a = time.perf_counter()
            cmt._on_nav(n)
            b = time.perf_counter()
            cmt._on_gyro(g)
            c = time.perf_counter()
            cmt._on_target(p)
            nav_us, gyro_us, target_us = nav_us + b - a, gyro_us + c - b, target_us + time.perf_counter() - c
        record("cmt nav/pose", nav_us / samples * 1e6)
        record("cmt gyro/imu", gyro_us / samples * 1e6)
        record("cmt fps/target", target_us / samples * 1e6)
    corrected = list(outputs["cmt"])
    for _ in range(PASSES):
        ipk.stage.reset()
        ipk.stamp_check.reset()
        outputs["ipk"].clear()
        record("ipk cmt/target", per_call_us(ipk._on_target, corrected))
    commands = list(outputs["ipk"])
    plant.plant.advance_to(plant._seconds(stamps[0]))  # fixes the plant's grid at the first stamp
    command_s = step_s = 0.0
    steps = 0
    for command, stamp_ns in zip(commands, stamps, strict=True):  # a command, then the grid up to it
        a = time.perf_counter()
        plant._on_command(command)
        b = time.perf_counter()
        steps += plant.plant.advance_to(plant._seconds(stamp_ns))
        command_s, step_s = command_s + b - a, step_s + time.perf_counter() - b
    record("arm_plant ipk/joint_command", command_s / len(commands) * 1e6)
    record("arm_plant grid step (1 ms)", step_s / max(1, steps) * 1e6)
    rejected = sum(stream.rejected for stream in plant.inputs.values())

    print(f"own code per call [us], best of {PASSES} passes over {samples} samples at 1 ms spacing")
    print(f"cmt published {len(corrected)} of {samples}, ipk {len(commands)} of {len(corrected)}")
    print(f"plant grid steps timed {steps}; commands and inputs the plant refused {rejected}")
    for name, values in figures.items():
        print(f"{name:32s} {min(values):8.1f} us")
    per_sample = sum(
        min(figures[k])
        for k in figures
        if not k.startswith("nav_gyro_sim truth") and k != "arm_plant grid step (1 ms)"
    )
    print(f"{'sum per input sample (no truth)':32s} {per_sample:8.1f} us")
    rclpy.shutdown()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=3000)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.samples)
        return
    command = [PYTHON, __file__, "--child", "--samples", str(args.samples)]
    sys.exit(subprocess.run(command, env=ros_env(domain_id()), cwd=REPO).returncode)


if __name__ == "__main__":
    main()
