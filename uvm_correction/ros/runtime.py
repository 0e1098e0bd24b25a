"""Process entry for the nodes: init, build, spin, clean shutdown on SIGINT/SIGTERM.

``run_node`` returns the process exit code:

* 0 after a normal end (the node called :func:`request_shutdown` /
  ``rclpy.shutdown``), SIGINT or SIGTERM;
* 2 if the node factory raised :class:`~uvm_correction.ros.params.ParameterError`
  (message printed to stderr);
* a node may set ``node.exit_code`` (int) to choose another code.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable
from typing import NoReturn

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from uvm_correction.ros.params import ParameterError

EXIT_OK = 0
EXIT_PARAMETER_ERROR = 2
SPIN_PERIOD = 0.05
"""[s] longest wait in the spin loop: how soon a stop request is seen."""


def run_node(
    node_factory: Callable[[], Node],
    args: list[str] | None = None,
    *,
    executor: str = "single",
) -> int:
    """Run one node in its own process until shutdown; return the exit code.

    ``executor`` is ``"single"`` or ``"multi"``. SIGINT and SIGTERM both lead
    to a clean shutdown:
    the executor stops, ``node.destroy_node()`` runs (so nodes close files there),
    then the context is shut down.
    """
    if executor not in ("single", "multi"):
        raise ValueError(f"executor must be 'single' or 'multi', got {executor!r}")
    # SIGINT and SIGTERM only set a flag; the spin loop below sees it within
    # SPIN_PERIOD and leaves between callbacks. rclpy's own handlers would shut
    # the context down asynchronously, possibly in the middle of a callback
    # that is using it (a publish, a graph query), which can crash the process.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    node: Node | None = None
    code = EXIT_OK
    try:
        try:
            node = node_factory()
        except ParameterError as exc:
            print(f"parameter error: {exc}", file=sys.stderr)
            return EXIT_PARAMETER_ERROR
        exe = SingleThreadedExecutor() if executor == "single" else MultiThreadedExecutor()
        exe.add_node(node)
        try:
            while not stop.is_set() and node.context.ok():
                exe.spin_once(timeout_sec=SPIN_PERIOD)
        except ExternalShutdownException:
            pass
        finally:
            exe.shutdown(timeout_sec=1.0)
    except KeyboardInterrupt:
        pass
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if node is not None:
            try:
                node.destroy_node()
            except Exception as exc:
                print(f"error while destroying node: {exc}", file=sys.stderr)
                code = 1
            code = code or int(getattr(node, "exit_code", EXIT_OK))
        rclpy.try_shutdown()
    return code


def request_shutdown(node: Node, exit_code: int = EXIT_OK) -> None:
    """Let a node end its own process (e.g. replay at the end of the bag)."""
    node.exit_code = exit_code  # type: ignore[attr-defined]
    node.context.try_shutdown()


def main_entry(node_factory: Callable[[], Node], args: list[str] | None = None) -> NoReturn:
    """``console_scripts`` helper: ``sys.exit(run_node(node_factory, args))``."""
    sys.exit(run_node(node_factory, args if args is not None else sys.argv))
