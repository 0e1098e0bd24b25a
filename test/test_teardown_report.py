"""A node's teardown that hangs says on stderr which step it is in, and one that ends in time says
nothing (``uvm_correction.ros.runtime._Teardown``)."""

from __future__ import annotations

import pytest

from uvm_correction.ros import runtime


def _finish(teardown: runtime._Teardown) -> None:
    assert teardown._thread is not None
    teardown._thread.join(timeout=10.0)
    assert not teardown._thread.is_alive(), "the report thread did not end"


def test_a_stuck_step_is_named(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(runtime, "TEARDOWN_REPORT_AFTER", 0.01)
    teardown = runtime._Teardown()
    teardown.step = "destroy_node of recorder"
    teardown.start()
    _finish(teardown)
    assert "shutdown: still in destroy_node of recorder 0.01 s after the stop" in capsys.readouterr().err


def test_a_teardown_in_time_says_nothing(capsys: pytest.CaptureFixture[str]) -> None:
    teardown = runtime._Teardown()
    teardown.start()
    teardown.start()  # a second start (the spin loop's and the outer finally) is one thread
    teardown.done()
    _finish(teardown)
    assert capsys.readouterr().err == ""
