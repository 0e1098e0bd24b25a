"""graph_run.stop_nodes: a process that exits on SIGINT gives its code; one that does not is
killed after the time-out, and its log then holds its threads' stacks (SIGUSR1 first)."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

from uvm_correction.tools.graph_run import exit_failures, start_process, stop_nodes

# Installs the handlers, says so on stdout (to the log), then waits in a named function.
_CHILD = """
import faulthandler, signal, sys, time
faulthandler.register(signal.SIGUSR1, all_threads=True)
# Explicit either way: a test worker may have left SIGINT ignored for its children.
signal.signal(signal.SIGINT, signal.SIG_IGN if sys.argv[1] == "stubborn" else signal.default_int_handler)
def waiting_in_a_stubborn_teardown():
    print("ready", flush=True)
    while True:
        time.sleep(0.05)
try:
    waiting_in_a_stubborn_teardown()
except KeyboardInterrupt:
    sys.exit(0)
"""


def _wait_until_ready(log: Path, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while "ready" not in (log.read_text() if log.exists() else ""):
        assert time.monotonic() < deadline, f"child did not write 'ready' to {log} within {timeout} s"
        time.sleep(0.02)


def test_a_polite_process_gives_its_code_and_a_stubborn_one_is_killed_with_its_stacks_logged(
    tmp_path: Path,
) -> None:
    polite = start_process("polite", [sys.executable, "-c", _CHILD, "polite"], tmp_path)
    stubborn = start_process("stubborn", [sys.executable, "-c", _CHILD, "stubborn"], tmp_path)
    for node in (polite, stubborn):
        _wait_until_ready(node.log_path)
    # The polite one is given a time-out it cannot miss on a busy machine; the stubborn one
    # never exits, so its short one only shortens the test.
    codes = stop_nodes([polite], timeout=60.0)
    codes.update(stop_nodes([stubborn], timeout=3.0))
    assert codes == {"polite": 0, "stubborn": -signal.SIGKILL}
    assert "waiting_in_a_stubborn_teardown" in stubborn.log_path.read_text()
    failed = exit_failures(codes, timeout=3.0)
    assert list(failed) == ["stubborn"]
    assert "killed" in failed["stubborn"] and "3 s after SIGINT" in failed["stubborn"]
    assert exit_failures({"a": 0, "b": 1}) == {"b": "exit code 1"}
