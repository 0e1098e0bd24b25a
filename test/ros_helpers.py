"""Shared helpers for in-process ROS tests.

Every test gets a private rclpy ``Context`` (so tests never share a global
state) and spins with deadline loops instead of sleeps::

    with ros_context() as ctx:
        node = rclpy.node.Node("probe", context=ctx)
        executor = make_executor(ctx, node)
        assert spin_until(executor, lambda: len(received) >= 10, timeout=5.0)

Waits: :func:`spin_until` waits for something that should happen and refuses a time-out under
:data:`MIN_WAIT` (a loaded machine or the multi-threaded executor delays a delivery by far more
than its usual milliseconds); its caller asserts the result with a message naming what it waited
for. A check that something does *not* happen spins for a stated time with :func:`spin_for`,
with a comment saying why that time.

Executors: :func:`make_executor` gives the kind the nodes ship with
(``uvm_correction.ros.runtime``: the events executor), or the one named by
``UVM_EXECUTOR`` (``single``, ``multi``, ``events``), as the nodes' processes do;
``test_executors.py`` runs a node suite under the other kinds.

DDS stays on this machine: ``test/conftest.py`` applies
:func:`uvm_correction.ros.local_dds.use_local_dds` (localhost discovery, no static
peers, a ROS_DOMAIN_ID of the session) before rclpy is imported.
:func:`subprocess_env` returns the same settings for child processes.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.node import Node

from uvm_correction.ros.local_dds import local_dds_env
from uvm_correction.ros.runtime import create_executor, executor_kind

REPO_ROOT = Path(__file__).resolve().parent.parent
MIN_WAIT = 5.0
"""[s] the shortest time-out of a wait on something that should happen."""
PROCESS_START = 60.0
"""[s] time-out of a wait for a node process started by a test to be up (matched, publishing):
about 2 s on an idle 2-core machine, over 20 s measured there beside a CPU-bound process."""


@contextmanager
def ros_context(args: list[str] | None = None) -> Iterator[Context]:
    """A private, initialised rclpy context, shut down on exit (also on failure).

    No signal handlers are installed (pytest keeps its own SIGINT handling).
    """
    ctx = Context()
    rclpy.init(args=args, context=ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    try:
        yield ctx
    finally:
        ctx.try_shutdown()


def make_executor(ctx: Context, *nodes: Node, kind: str | None = None) -> Executor:
    """An executor bound to ``ctx`` with ``nodes`` added: ``kind``, else ``$UVM_EXECUTOR``, else the
    nodes' default (:data:`uvm_correction.ros.runtime.DEFAULT_EXECUTOR`, the events executor)."""
    executor = create_executor(executor_kind(kind), ctx)
    for node in nodes:
        executor.add_node(node)
    return executor


def spin_until(
    executor: Executor,
    predicate: Callable[[], bool],
    timeout: float,
    step: float = 0.02,
) -> bool:
    """Spin ``executor`` until ``predicate()`` is true or ``timeout`` [s] passed; return predicate().

    ``timeout`` is at least :data:`MIN_WAIT` (a ValueError otherwise): it bounds a wait for
    something that should happen, so its length costs nothing when all is well."""
    if not timeout >= MIN_WAIT:
        raise ValueError(
            f"spin_until timeout {timeout} s is under MIN_WAIT ({MIN_WAIT} s): a wait for something that "
            "should happen flakes on a loaded machine; to check that something does not happen, spin_for "
            "a stated time"
        )
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=step)
    return bool(predicate())


def timer_period(stamps_ns: Sequence[int]) -> float:
    """The period [s] of a timer-driven stream from its stamps [ns] after the first three (the
    timer's start-up catch-up): the least-squares slope of stamp against message number. Each stamp
    is the clock at its callback, late by that callback's latency (up to ~40 ms at 100 Hz measured
    on a loaded machine); the slope of all of them feels each latency far less than the mean
    spacing, which is the first and last latencies' difference over the count."""
    stamps = list(stamps_ns)[3:]
    n = len(stamps)
    assert n >= 3, f"too few stamps for a period: {n} after the first three"
    k_mean, s_mean = (n - 1) / 2, sum(stamps) / n
    covariance = sum((k - k_mean) * (s - s_mean) for k, s in enumerate(stamps))
    variance = sum((k - k_mean) ** 2 for k in range(n))
    return covariance / variance / 1e9


def spin_for(executor: Executor, duration: float, step: float = 0.02) -> None:
    """Spin ``executor`` for ``duration`` [s]: for a check that something does not happen within that
    time, or for a fault that lasts that long (the caller says why that time)."""
    deadline = time.monotonic() + duration
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=min(step, max(0.0, deadline - time.monotonic())))


def wait_for_subscribers(
    executor: Executor, publishers: Sequence[object], count: int = 1, timeout: float = 5.0
) -> bool:
    """Spin until every publisher has >= ``count`` matched subscriptions; an AssertionError naming the
    topics still short of them after ``timeout`` [s]."""
    return _wait_for_matches(executor, publishers, "get_subscription_count", count, timeout)


def wait_for_publishers(
    executor: Executor, subscriptions: Sequence[object], count: int = 1, timeout: float = 5.0
) -> bool:
    """Spin until every subscription has >= ``count`` matched publishers; an AssertionError naming the
    topics still short of them after ``timeout`` [s]."""
    return _wait_for_matches(executor, subscriptions, "get_publisher_count", count, timeout)


def _wait_for_matches(
    executor: Executor, endpoints: Sequence[object], counter: str, count: int, timeout: float
) -> bool:
    if spin_until(executor, lambda: all(getattr(e, counter)() >= count for e in endpoints), timeout):
        return True
    short = {getattr(e, "topic_name", repr(e)): getattr(e, counter)() for e in endpoints}
    short = {topic: matched for topic, matched in short.items() if matched < count}
    what = counter.removeprefix("get_").removesuffix("_count")
    raise AssertionError(f"after {timeout} s, fewer than {count} matched {what}(s) on {short}")


def subprocess_env(**extra: str) -> dict[str, str]:
    """Environment for a child ROS process: localhost-only DDS, same domain, repo on PYTHONPATH."""
    env = local_dds_env(fallback_domain=0)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


def start_node_process(module: str, ros_args: Sequence[str] = (), **popen: Any) -> subprocess.Popen[str]:
    """Start ``python -m <module> --ros-args <ros_args>`` with :func:`subprocess_env`."""
    cmd = [sys.executable, "-m", module]
    if ros_args:
        cmd += ["--ros-args", *ros_args]
    return subprocess.Popen(
        cmd,
        env=subprocess_env(),
        cwd=str(REPO_ROOT),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **popen,
    )
