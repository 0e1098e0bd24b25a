"""Process entry for the nodes: init, build, spin, clean shutdown on SIGINT/SIGTERM.

``run_node`` returns the process exit code:

* 0 after a normal end (the node called :func:`request_shutdown` /
  ``rclpy.shutdown``), SIGINT or SIGTERM;
* 2 if the node factory raised :class:`~uvm_correction.ros.params.ParameterError`
  or ``UVM_EXECUTOR`` names no executor (message printed to stderr);
* a node may set ``node.exit_code`` (int) to choose another code.

Executor: ``events`` (``rclpy.experimental.EventsExecutor``: timers and
subscriptions are dispatched from C++) unless the caller asks for another or
the environment variable ``UVM_EXECUTOR`` names one: ``events``, ``single``
(rclpy's SingleThreadedExecutor) or ``multi`` (MultiThreadedExecutor). The
events executor is the default because it costs about half the CPU per
callback: with it the paper graph's seven processes leave the two cores some
headroom, with ``single`` they saturate them and scheduling stalls of tens of
milliseconds put millimetre spikes into eps (README, "Through the node
graph"). It is experimental in Jazzy; ``UVM_EXECUTOR=single`` is the fallback.
Every kind is spun by the same ``spin_once`` loop below, so SIGINT/SIGTERM end
it the same way (the events executor's own ``spin()`` is never used).

SIGUSR1 writes every thread's Python stack to stderr (:mod:`faulthandler`) and the process
goes on: ``graph_run`` sends it to a node that has not exited some seconds after SIGINT, before
killing it, so that the node's log says where its shutdown hangs.

A teardown stuck in rclpy or DDS (``destroy_node`` waiting on its handle, seen once in the demo
beside a CPU-bound process; a known class of rclpy teardown hangs) ends the process after
:data:`TEARDOWN_EXIT_AFTER` s with its stacks and a line naming the step on stderr, and the exit
code it would have had: the node's work is done by then. Not while a node still has files open
(``open_files`` true: the recorder until its bag is closed), which only ever waits.
"""

from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from typing import NoReturn, Protocol

import rclpy
from rclpy.context import Context
from rclpy.executors import (
    Executor,
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from uvm_correction.ros.intra_process import connect as intra_process_connect
from uvm_correction.ros.params import ParameterError

EXIT_OK = 0
EXIT_PARAMETER_ERROR = 2
SPIN_PERIOD = 0.05
"""[s] longest wait in the spin loop: how soon a stop request is seen."""
TEARDOWN_REPORT_AFTER = 5.0
"""[s] a teardown still running this long after the stop says on stderr which step it is in
(launchers kill a node that has not exited some seconds after SIGINT; the log then says where)."""
TEARDOWN_EXIT_AFTER = 7.0
"""[s] a teardown stuck this long ends the process (module text): below ``graph_run``'s 10 s before it
asks for stacks and kills."""
EXECUTOR_ENV = "UVM_EXECUTOR"
"""Environment variable choosing the executor when the caller does not."""
EXECUTORS = ("single", "multi", "events")
DEFAULT_EXECUTOR = "events"


def executor_kind(requested: str | None = None) -> str:
    """``requested``, else ``$UVM_EXECUTOR``, else ``DEFAULT_EXECUTOR``; ValueError for an unknown kind."""
    if requested is not None:
        kind = requested
    else:
        kind = os.environ.get(EXECUTOR_ENV, "").strip() or DEFAULT_EXECUTOR
    if kind not in EXECUTORS:
        source = "executor" if requested is not None else EXECUTOR_ENV
        raise ValueError(f"{source} must be one of {', '.join(EXECUTORS)}; got {kind!r}")
    return kind


def create_executor(kind: str, context: Context | None = None) -> Executor:
    """A new executor of ``kind`` (see :data:`EXECUTORS`), bound to ``context`` (default context if None)."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == "multi":
        return MultiThreadedExecutor(context=context)
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor must be one of {', '.join(EXECUTORS)}; got {kind!r}")


def run_node(
    node_factory: Callable[[], Node],
    args: list[str] | None = None,
    *,
    executor: str | None = None,
) -> int:
    """Run one node in its own process until shutdown; return the exit code (see :func:`run_nodes`)."""
    return run_nodes([node_factory], args, executor=executor)


def run_nodes(
    node_factories: Sequence[Callable[[], Node]],
    args: list[str] | None = None,
    *,
    executor: str | None = None,
    intra_process: bool = False,
) -> int:
    """Build the nodes in one context, spin them with one executor until shutdown; return the exit code.

    ``intra_process``: serve the topics one of these nodes publishes to
    another in-process (:mod:`uvm_correction.ros.intra_process`), except
    with the ``multi`` executor.

    ``executor`` is ``"single"``, ``"multi"`` or ``"events"``; None takes
    :func:`executor_kind` (``$UVM_EXECUTOR``, default events). SIGINT and
    SIGTERM both lead to a clean shutdown: the executor stops, every node's
    ``destroy_node()`` runs (last built first; nodes close files there), then
    the context is shut down. The code is that of the first node that set a
    non-zero ``exit_code``.
    """
    if executor is not None:
        kind = executor_kind(executor)  # a wrong argument is the caller's error: ValueError
    else:
        try:
            kind = executor_kind()
        except ValueError as exc:  # a wrong environment is the user's: like a parameter error
            print(f"{exc}", file=sys.stderr)
            return EXIT_PARAMETER_ERROR
    # SIGINT and SIGTERM only set a flag; the spin loop below sees it within
    # SPIN_PERIOD and leaves between callbacks. rclpy's own handlers would shut
    # the context down asynchronously, possibly in the middle of a callback
    # that is using it (a publish, a graph query), which can crash the process.
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as exc:  # rcl's RCLError: a malformed params file or --ros-args, the user's input
        print(f"command line error: {exc}", file=sys.stderr)
        return EXIT_PARAMETER_ERROR
    if hasattr(signal, "SIGUSR1"):
        faulthandler.register(signal.SIGUSR1, all_threads=True)
    stop = threading.Event()
    nodes: list[Node] = []
    teardown = _Teardown(nodes)
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    code = EXIT_OK
    try:
        try:
            for factory in node_factories:
                nodes.append(factory())
        except ParameterError as exc:
            print(f"parameter error: {exc}", file=sys.stderr)
            return EXIT_PARAMETER_ERROR
        if intra_process and len(nodes) > 1:
            if kind == "multi":
                nodes[0].get_logger().info(
                    "multi-threaded executor: topics between these nodes go through DDS"
                )
            else:
                intra_process_connect(nodes)
        # Everything built so far lives as long as the process: out of the collector's sight, so
        # that its full collections (each a pause in the spin loop) scan only what callbacks make.
        gc.freeze()
        exe = create_executor(kind)
        for node in nodes:
            exe.add_node(node)
        try:
            while not stop.is_set() and nodes[0].context.ok():
                exe.spin_once(timeout_sec=SPIN_PERIOD)
        except ExternalShutdownException:
            pass
        finally:
            teardown.start()
            teardown.step = "the executor's shutdown"
            exe.shutdown(timeout_sec=1.0)
    except KeyboardInterrupt:
        pass
    finally:
        teardown.start()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for node in reversed(nodes):
            teardown.step = f"destroy_node of {node.get_name()}"
            try:
                node.destroy_node()
            except Exception as exc:
                print(f"error while destroying node {node.get_name()}: {exc}", file=sys.stderr)
                code = code or 1
            code = code or int(getattr(node, "exit_code", EXIT_OK))
        teardown.step = "the context's shutdown"
        rclpy.try_shutdown()
        teardown.done()
    return code


class _Teardown:
    """Says on stderr which step a teardown is in when it has run :data:`TEARDOWN_REPORT_AFTER` s, and
    ends a process whose teardown is stuck for :data:`TEARDOWN_EXIT_AFTER` s unless one of ``nodes``
    still has files open (module text)."""

    def __init__(
        self,
        nodes: Sequence[Node],
        *,
        report_after: float = TEARDOWN_REPORT_AFTER,
        exit_after: float = TEARDOWN_EXIT_AFTER,
        end: Callable[[int], object] = os._exit,
    ) -> None:
        self.step = "the start of the teardown"
        self._nodes = nodes
        self._report_after = report_after
        self._exit_after = exit_after
        self._end = end
        self._finished = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._watch, name="teardown report", daemon=True)
            self._thread.start()

    def done(self) -> None:
        self._finished.set()

    def join(self, timeout: float) -> None:
        if self._thread is not None:
            self._thread.join(timeout)

    def _watch(self) -> None:
        if self._finished.wait(self._report_after):
            return
        print(
            f"shutdown: still in {self.step} {self._report_after:g} s after the stop",
            file=sys.stderr,
            flush=True,
        )
        while not self._finished.wait(max(0.0, self._exit_after - self._report_after)):
            if any(getattr(node, "open_files", False) for node in self._nodes):
                continue  # a bag being closed: wait for it, however long
            code = max((int(getattr(node, "exit_code", EXIT_OK)) for node in self._nodes), default=EXIT_OK)
            print(
                f"shutdown: stuck in {self.step} for {self._exit_after:g} s (an rclpy/DDS teardown hang; "
                f"the node's work is done): exiting with code {code}, stacks below",
                file=sys.stderr,
                flush=True,
            )
            for ident, frame in sys._current_frames().items():
                print(
                    f"Thread {ident:#x}:\n{''.join(traceback.format_stack(frame))}",
                    file=sys.stderr,
                    flush=True,
                )
            self._end(code)
            return


class EndingNode(Protocol):
    """A node that may end its own process: it has ``exit_code`` (read by :func:`run_node`)."""

    exit_code: int

    @property
    def context(self) -> Context: ...


def request_shutdown(node: EndingNode, exit_code: int = EXIT_OK) -> None:
    """Let a node end its own process (e.g. replay at the end of the bag)."""
    node.exit_code = exit_code
    node.context.try_shutdown()


def main_entry(node_factory: Callable[[], Node], args: list[str] | None = None) -> NoReturn:
    """``console_scripts`` helper: ``sys.exit(run_node(node_factory, args))``."""
    sys.exit(run_node(node_factory, args if args is not None else sys.argv))


class NodeMain(Protocol):
    """A node module's ``main``: its console entry point."""

    def __call__(self, args: list[str] | None = None) -> None: ...


def node_main(node_factory: Callable[[], Node], executable: str) -> NodeMain:
    """The ``main`` of the node module whose console script is ``executable``: :func:`main_entry`."""

    def main(args: list[str] | None = None) -> None:
        main_entry(node_factory, args)

    main.__doc__ = f"Console entry point ``{executable}``."
    return main
