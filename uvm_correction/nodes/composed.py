"""``composed``: several of the pipeline's nodes in one process, spun by one executor.

Each node of the graph normally runs as its own process. That costs one
Python interpreter per node, and every message between two nodes is
serialised, handed to the DDS transport and woken up in another process.
Composing nodes that talk to each other at the input rate (``cmt`` -> ``ipk``
-> ``arm_plant``) saves those wake-ups and the CPU they take on a small
machine. The price: the nodes share one thread, so one node's long callback
delays the others, and a crash takes them all down.

Usage::

    composed [NODE ...] [--no-intra-process] --ros-args --params-file config/paper_graph.yaml

``NODE`` is one of :data:`NODE_CLASSES` (default: ``cmt ipk arm_plant``);
``all`` stands for the whole pipeline ``nav_gyro_sim fps cmt ipk arm_plant``.
Topics that one of the nodes publishes to another are delivered in-process,
without DDS (:mod:`uvm_correction.ros.intra_process`), and written to DDS
only while a subscriber outside the process listens; ``--no-intra-process``
sends them through DDS as between processes.

Every node keeps its own class and name, so a params file keyed by node
name gives each node its own parameters, as with separate processes. A plain
``-p name:=value`` reaches every node in the process that declares ``name``.
The executor is the one of :func:`~uvm_correction.ros.runtime.executor_kind`
(``UVM_EXECUTOR=events|single|multi``, default events).

Exit codes as :func:`~uvm_correction.ros.runtime.run_node`: 0 after SIGINT,
SIGTERM or a node's own shutdown request; 2 for an unknown node name or a
parameter error (message on stderr); otherwise the first non-zero
``node.exit_code``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable

from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from uvm_correction.ros.runtime import EXIT_PARAMETER_ERROR, run_nodes

NODE_CLASSES: dict[str, str] = {
    "nav_gyro_sim": "uvm_correction.nodes.nav_gyro_sim:NavGyroSim",
    "fps": "uvm_correction.nodes.fps:Fps",
    "cmt": "uvm_correction.nodes.cmt:Cmt",
    "ipk": "uvm_correction.nodes.ipk:Ipk",
    "arm_plant": "uvm_correction.nodes.arm_plant:ArmPlantNode",
    "recorder": "uvm_correction.nodes.recorder:Recorder",
}
"""Composable nodes: executable name -> ``module:class``."""
DEFAULT_NODES = ("cmt", "ipk", "arm_plant")
PIPELINE = ("nav_gyro_sim", "fps", "cmt", "ipk", "arm_plant")


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="composed", description=__doc__.splitlines()[0])
    parser.add_argument("nodes", nargs="*", help=f"{', '.join(NODE_CLASSES)} or all")
    parser.add_argument(
        "--no-intra-process",
        action="store_true",
        help="topics between the nodes go through DDS, as between processes",
    )
    return parser.parse_args(remove_ros_args(argv)[1:])


def node_names(argv: list[str]) -> list[str]:
    """The node names asked for on the command line (ROS arguments removed); ValueError if unknown."""
    return _expand(_parse(argv).nodes)


def _expand(requested: list[str]) -> list[str]:
    """The node names (default, ``all`` expanded); ValueError for an unknown or repeated one."""
    names = requested or list(DEFAULT_NODES)
    expanded: list[str] = []
    for name in names:
        expanded += list(PIPELINE) if name == "all" else [name]
    unknown = [name for name in expanded if name not in NODE_CLASSES]
    if unknown:
        raise ValueError(f"unknown node(s) {unknown}; choose from {', '.join(NODE_CLASSES)} or all")
    duplicated = sorted({name for name in expanded if expanded.count(name) > 1})
    if duplicated:
        raise ValueError(f"node(s) {duplicated} given twice: two nodes of one name cannot share a process")
    return expanded


def node_class(name: str) -> Callable[[], Node]:
    """The class of node ``name`` (imported only when asked for); it takes no positional argument."""
    module, _, cls = NODE_CLASSES[name].partition(":")
    result: Callable[[], Node] = getattr(importlib.import_module(module), cls)
    return result


def run_composed(argv: list[str]) -> int:
    """Build the named nodes in one context and spin them with one executor until shutdown."""
    args = _parse(argv)
    try:
        names = _expand(args.nodes)
    except ValueError as exc:
        print(f"composed: {exc}", file=sys.stderr)
        return EXIT_PARAMETER_ERROR
    return run_nodes([node_class(name) for name in names], argv, intra_process=not args.no_intra_process)


def main(args: list[str] | None = None) -> None:
    """Console entry point ``composed``."""
    sys.exit(run_composed(args if args is not None else sys.argv))


if __name__ == "__main__":
    main()
