"""A node's teardown that hangs says on stderr which step it is in, one that ends in time says nothing,
and one stuck in rclpy or DDS ends the process with the nodes' exit code, never while a node has
files open (``uvm_correction.ros.runtime._Teardown``; module text "A teardown stuck in rclpy or DDS")."""

from __future__ import annotations

import threading
from typing import Any

import pytest

from uvm_correction.ros import runtime


def _finish(teardown: runtime._Teardown) -> None:
    assert teardown._thread is not None
    teardown._thread.join(timeout=10.0)
    assert not teardown._thread.is_alive(), "the report thread did not end"


def test_a_stuck_step_is_named(capsys: pytest.CaptureFixture[str]) -> None:
    ended: list[int] = []
    teardown = runtime._Teardown([], report_after=0.01, exit_after=0.05, end=ended.append)
    teardown.step = "destroy_node of recorder"
    teardown.start()
    _finish(teardown)
    assert "shutdown: still in destroy_node of recorder 0.01 s after the stop" in capsys.readouterr().err


def test_a_teardown_in_time_says_nothing(capsys: pytest.CaptureFixture[str]) -> None:
    teardown = runtime._Teardown([])
    teardown.start()
    teardown.start()  # a second start (the spin loop's and the outer finally) is one thread
    teardown.done()
    _finish(teardown)
    assert capsys.readouterr().err == ""


class _Node:
    def __init__(self, exit_code: int = 0, open_files: bool = False) -> None:
        self.exit_code = exit_code
        self.open_files = open_files


def _watch(nodes: list[Any], exit_after: float = 0.2) -> tuple[Any, list[int], threading.Event]:
    ended: list[int] = []
    called = threading.Event()

    def end(code: int) -> None:
        ended.append(code)
        called.set()

    teardown = runtime._Teardown(nodes, report_after=0.05, exit_after=exit_after, end=end)
    teardown.step = "destroy_node of ipk"
    return teardown, ended, called


def test_a_stuck_teardown_ends_the_process_with_the_nodes_code(capfd: pytest.CaptureFixture[str]) -> None:
    teardown, ended, called = _watch([_Node(), _Node(exit_code=3)])
    teardown.start()
    assert called.wait(10.0), "the watch did not end a teardown stuck for 0.2 s within 10 s"
    assert ended == [3]
    err = capfd.readouterr().err
    assert "still in destroy_node of ipk" in err and "stuck in destroy_node of ipk" in err
    assert "Thread" in err  # the stacks


def test_a_teardown_that_finishes_is_left_alone() -> None:
    teardown, ended, _ = _watch([_Node()])
    teardown.start()
    teardown.done()
    teardown.join(5.0)
    assert ended == []


def test_open_files_hold_the_process_until_they_are_closed() -> None:
    recorder = _Node(open_files=True)
    teardown, ended, called = _watch([recorder, _Node()], exit_after=0.1)
    teardown.start()
    # Why the time: the watch checks every exit_after (0.1 s); ten checks pass with the bag open.
    assert not called.wait(1.0)
    assert ended == []
    recorder.open_files = False
    assert called.wait(10.0), "the watch did not end the teardown within 10 s of the bag's closing"
    assert ended == [0]
