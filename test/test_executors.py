"""Node suites under the executors the nodes do not ship with.

Every in-process node and fault suite spins :func:`ros_helpers.make_executor`, which
gives the nodes' default, the events executor (``uvm_correction.ros.runtime``).
``UVM_EXECUTOR=single`` and ``multi`` are the supported fallbacks, so four node suites
run once more under each, in a pytest of their own with that environment.

Under ``multi`` only the suites that check outputs, not rates, run: that executor's
``spin_once`` returns once it has handed a callback to a thread of its pool, which may not
have run it yet, so a test's spin loop steps the graph slower and out of order. The plant's
suite and fault table (3 of 13 and 21 of 47 tests, measured) and the fps and nav_gyro_sim
rate checks (a 100 Hz timer measured at 25 Hz on a loaded machine) fail there for that
reason; under ``single`` they pass.
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from ros_helpers import REPO_ROOT, subprocess_env

SUITES = {
    "single": (
        "test_node_fps.py",
        "test_node_nav_gyro_sim.py",
        "test_node_ipk.py",
        "test_node_cmt_odometry.py",
    ),
    "multi": ("test_node_ipk.py", "test_node_cmt_odometry.py"),
}


@pytest.mark.parametrize("kind", list(SUITES))
def test_node_suites_pass_under_the_other_executors(kind: str) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *(f"test/{s}" for s in SUITES[kind])],
        env=subprocess_env(UVM_EXECUTOR=kind),
        cwd=str(REPO_ROOT),
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert result.returncode == 0, f"UVM_EXECUTOR={kind}:\n{result.stdout[-6000:]}{result.stderr[-2000:]}"
    assert " passed" in result.stdout and " failed" not in result.stdout, result.stdout[-2000:]
