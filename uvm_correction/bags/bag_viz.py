"""``bag_viz BAG``: add ``/tf``, ``/tf_static`` and a latched ``/robot_description`` to a recorded bag.

So that Foxglove's 3D panel (or RViz) draws the real arm model moving with the vehicle,
without ``tf2_msgs`` installed: the messages are built and serialised with rosbags' ROS 2
Jazzy type store, as every other bag of this project is written. No ROS is needed.

What is added
    ``/tf`` (tf2_msgs/TFMessage), one message per ``joint_states`` sample inside the span
    of ``truth/vehicle_pose``, stamped with the joint state's stamp and logged at its log
    time: ``world -> body`` (the truth interpolated to that stamp: linear position,
    slerp attitude; never extrapolated) and each controlled joint's ``parent -> child``
    link transform at its recorded position.
    ``/tf_static`` (one message at the bag's start, transient local): ``body ->`` the URDF's
    root link (the arm's mount) and every fixed or held joint (see
    :mod:`uvm_correction.core.arm.kinematic_tree`).
    ``/robot_description`` (std_msgs/String, the URDF text, transient local, at the start).
    ``/viz/eps`` (std_msgs/Float64): eps = |arm/deviation| [m] at each of its messages' log
    times, for a plot panel (Foxglove's message paths cannot take a vector's norm).

The arm and the frame names come from a graph parameter file (default
``config/paper_graph.yaml``, section ``arm_plant``: ``urdf``, ``mount_position``, ...,
``world_frame``, ``body_frame``), so the transforms are the arm the bag recorded. Every
other topic is copied byte for byte; ``/tf``, ``/tf_static`` and ``/robot_description``
already in the bag are replaced. Without ``--output`` the bag is rewritten in place (a
new bag is written next to it first, then swapped in).
"""

from __future__ import annotations

import argparse
import heapq
import shutil
import sys
import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from uvm_correction.bags.bag_io import joint_series, pose_series, read_bag, vector3_messages
from uvm_correction.core.arm.kinematic_tree import (
    FrameTransform,
    arm_transforms,
    frame_transform,
    homogeneous,
)
from uvm_correction.core.rotation import matrix_from_quaternion, slerp
from uvm_correction.core.runners.scene import arm_tree
from uvm_correction.params_file import ParamsFileError
from uvm_correction.paths import config_file
from uvm_correction.ros.arm_params import arm_from_parameters, arm_values_in_file
from uvm_correction.ros.params import ParameterError

TF, TF_STATIC, DESCRIPTION, EPS = "/tf", "/tf_static", "/robot_description", "/viz/eps"
ADDED = (TF, TF_STATIC, DESCRIPTION, EPS)
JOINTS, TRUTH, DEVIATION = "/joint_states", "/truth/vehicle_pose", "/arm/deviation"
_NEVER = QosTime(9223372036, 854775807)


class BagVizError(ValueError):
    """A bag or parameter file bag_viz cannot use; the message names it."""


def _qos(latched: bool) -> Qos:
    return Qos(
        QosHistory.KEEP_LAST,
        1 if latched else 100,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        _NEVER,
        _NEVER,
        QosLiveliness.AUTOMATIC,
        _NEVER,
        False,
    )


@dataclass(frozen=True)
class ArmFrames:
    """What the transforms need: the arm (tree, mount, joints) and the frame names."""

    parameters: Mapping[str, object]
    world_frame: str
    body_frame: str


def arm_frames(params_file: Path, node: str = "arm_plant") -> ArmFrames:
    """The arm and frames ``node`` reads from a graph parameter file (its section over ``/**``)."""
    try:
        values, arm_values = arm_values_in_file(params_file, node)
    except ParamsFileError as error:
        raise BagVizError(str(error)) from None
    except ParameterError as error:
        raise BagVizError(f"params file {params_file}, {node}: {error}") from None
    return ArmFrames(
        arm_values, str(values.get("world_frame", "world")), str(values.get("body_frame", "body"))
    )


def _time(ts: Any, ns: int) -> Any:
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def _tf_message(ts: Any, edges: list[FrameTransform], stamp_ns: int) -> Any:
    types = ts.types
    out = []
    for edge in edges:
        t, q = (float(v) for v in edge.translation), (float(v) for v in edge.quaternion)
        tx, ty, tz = t
        qx, qy, qz, qw = q
        out.append(
            types["geometry_msgs/msg/TransformStamped"](
                header=types["std_msgs/msg/Header"](stamp=_time(ts, stamp_ns), frame_id=edge.parent),
                child_frame_id=edge.child,
                transform=types["geometry_msgs/msg/Transform"](
                    translation=types["geometry_msgs/msg/Vector3"](x=tx, y=ty, z=tz),
                    rotation=types["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
                ),
            )
        )
    return types["tf2_msgs/msg/TFMessage"](transforms=out)


@dataclass(frozen=True)
class Added:
    """The new messages: (log time [ns], topic, CDR bytes), in log-time order."""

    messages: list[tuple[int, str, bytes]]
    samples: int
    skipped: int
    """joint_states samples outside the truth's span (no transform: never extrapolated)."""


def build_messages(bag: Path, frames: ArmFrames) -> Added:
    """The ``/tf``, ``/tf_static`` and ``/robot_description`` messages for ``bag`` (module text)."""
    try:
        series = read_bag(bag, [JOINTS, TRUTH, DEVIATION])
    except (OSError, AnyReaderError) as error:
        raise BagVizError(f"bag {bag}: cannot read it: {error}") from None
    for topic in (JOINTS, TRUTH):
        if topic not in series or not len(series[topic]):
            raise BagVizError(f"bag {bag}: no {topic} messages")
    try:
        arm = arm_from_parameters(frames.parameters)
    except ParameterError as error:
        raise BagVizError(str(error)) from None
    tree, mount = arm_tree(arm)
    stamps, names, positions, _, _ = joint_series(series[JOINTS])
    missing = [j for j in arm.joint_names if j not in names]
    if missing:
        raise BagVizError(f"bag {bag}: {JOINTS} has joints {names}, not the arm's {list(arm.joint_names)}")
    truth_ns, truth_p, truth_q = pose_series(series[TRUTH])
    order = np.argsort(truth_ns, kind="stable")
    truth_ns, truth_p, truth_q = truth_ns[order], truth_p[order], truth_q[order]
    static, moving = arm_transforms(tree, frames.body_frame, mount, set(arm.joint_names))
    ts = get_typestore(Stores.ROS2_JAZZY)
    start = int(min(series[JOINTS].log_times_ns[0], series[TRUTH].log_times_ns[0]))
    messages = [
        (start, TF_STATIC, bytes(ts.serialize_cdr(_tf_message(ts, static, start), "tf2_msgs/msg/TFMessage"))),
        (
            start,
            DESCRIPTION,
            bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data=tree.text), "std_msgs/msg/String")),
        ),
    ]
    column = {name: names.index(name) for name in arm.joint_names}
    skipped = 0
    for stamp, log_ns, q in zip(stamps, series[JOINTS].log_times_ns, positions, strict=True):
        if not truth_ns[0] <= stamp <= truth_ns[-1] or not np.all(np.isfinite(q)):
            skipped += 1
            continue
        j = int(np.searchsorted(truth_ns, stamp, side="left"))
        i = max(0, j - 1) if truth_ns[j] != stamp else j
        f = 0.0 if i == j else float((stamp - truth_ns[i]) / (truth_ns[j] - truth_ns[i]))
        position = truth_p[i] + f * (truth_p[j] - truth_p[i])
        quaternion = truth_q[i] if f == 0.0 else slerp(truth_q[i], truth_q[j], f)
        body = homogeneous(matrix_from_quaternion(quaternion), position)
        edges = [frame_transform(frames.world_frame, frames.body_frame, body)]
        edges += [
            frame_transform(jt.parent, jt.child, jt.transform(float(q[column[jt.name]]))) for jt in moving
        ]
        data = ts.serialize_cdr(_tf_message(ts, edges, int(stamp)), "tf2_msgs/msg/TFMessage")
        messages.append((int(log_ns), TF, bytes(data)))
    if DEVIATION in series:
        float64 = ts.types["std_msgs/msg/Float64"]
        deviations = vector3_messages(series[DEVIATION])
        for log_ns, msg in zip(series[DEVIATION].log_times_ns, deviations, strict=True):
            v = msg.vector
            eps = float(np.sqrt(v.x * v.x + v.y * v.y + v.z * v.z))
            messages.append(
                (int(log_ns), EPS, bytes(ts.serialize_cdr(float64(data=eps), "std_msgs/msg/Float64")))
            )
    messages.sort(key=lambda m: m[0])
    return Added(messages, len(stamps) - skipped, skipped)


def _copied(reader: AnyReader) -> Iterator[tuple[int, str, bytes]]:
    conns = [c for c in reader.connections if c.topic not in ADDED]
    for conn, timestamp, raw in reader.messages(connections=conns):
        yield int(timestamp), conn.topic, bytes(raw)


def write_bag(source: Path, output: Path, added: Added) -> None:
    """``source``'s messages with ``added`` merged in by log time, as a new MCAP bag at ``output``."""
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    writer = Writer(output, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        with AnyReader([source], default_typestore=jazzy) as reader:
            connections = {}
            for conn in reader.connections:
                if conn.topic in ADDED or conn.topic in connections:
                    continue
                qos = list(getattr(conn.ext, "offered_qos_profiles", []) or [])
                connections[conn.topic] = writer.add_connection(
                    conn.topic, conn.msgtype, msgdef=conn.msgdef.data, rihs01=conn.digest,
                    offered_qos_profiles=qos,
                )  # fmt: skip
            for topic, msgtype, latched in (
                (TF, "tf2_msgs/msg/TFMessage", False),
                (TF_STATIC, "tf2_msgs/msg/TFMessage", True),
                (DESCRIPTION, "std_msgs/msg/String", True),
                (EPS, "std_msgs/msg/Float64", False),
            ):
                connections[topic] = writer.add_connection(
                    topic, msgtype, typestore=jazzy, offered_qos_profiles=[_qos(latched)]
                )
            merged = heapq.merge(_copied(reader), iter(added.messages), key=lambda m: m[0])
            for timestamp, topic, data in merged:
                writer.write(connections[topic], timestamp, data)
    finally:
        writer.close()


def add_visualisation(bag: Path, frames: ArmFrames, output: Path | None = None) -> Added:
    """Write ``bag`` with the added topics to ``output``, or in place when None; return what was added."""
    added = build_messages(bag, frames)
    if output is not None:
        if output.exists():
            raise BagVizError(f"output {output} exists already; choose another folder")
        write_bag(bag, output, added)
        return added
    scratch = Path(tempfile.mkdtemp(prefix=".bag_viz_", dir=bag.parent))
    try:
        fresh = scratch / bag.name
        write_bag(bag, fresh, added)
        old = scratch / f"{bag.name}.old"
        bag.rename(old)
        fresh.rename(bag)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return added


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="bag_viz", description=__doc__.splitlines()[0])
    parser.add_argument("bags", type=Path, nargs="+", help="bag folders (rosbag2, MCAP)")
    parser.add_argument("--output", type=Path, default=None, help="write here instead of in place (one bag)")
    parser.add_argument(
        "--params-file",
        type=Path,
        default=None,
        help="graph parameter file naming the arm (default: config/paper_graph.yaml)",
    )
    parser.add_argument("--node", default="arm_plant", help="its section holding the arm parameters")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.output is not None and len(args.bags) != 1:
        print("bag_viz: --output takes one bag", file=sys.stderr)
        return 2
    try:
        frames = arm_frames(args.params_file or config_file("paper_graph.yaml"), args.node)
        for bag in args.bags:
            added = add_visualisation(bag, frames, args.output)
            where = args.output or bag
            print(
                f"bag_viz: {where}: {TF} at {added.samples} joint states ({added.skipped} outside the truth"
                f"'s span skipped), {TF_STATIC}, {DESCRIPTION}"
            )
    except (BagVizError, OSError, ValueError) as error:
        print(f"bag_viz: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
