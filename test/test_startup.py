"""The program starts only when the whole chain is ready, in any start order; a missing node is named.

Every node runs as its own installed process (``graph_run.run_once``), as ``ros2 run`` starts it.
"""

from __future__ import annotations

import random
from pathlib import Path
from subprocess import CompletedProcess

from conftest import run_corrected

from uvm_correction.tools.graph_run import PIPELINE

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ROOT / "config" / "paper_graph.yaml"
DURATION = 4.0  # [s] program window: the start is what is tested


def start_graph(
    install_prefix: Path, tmp_path: Path, plan: str, ready_timeout: float
) -> CompletedProcess[str]:
    """The corrected run with the launch ``plan`` (Python source of a list of LaunchStep)."""
    return run_corrected(
        install_prefix,
        tmp_path,
        PARAMS,
        DURATION,
        plan_source=plan,
        timeout=ready_timeout + 120,
        ready_timeout=ready_timeout,
    )


def test_shuffled_start_with_random_delays_still_tracks_from_t0(install_prefix: Path, tmp_path: Path) -> None:
    rng = random.Random(13)
    order = ["recorder", *PIPELINE]
    rng.shuffle(order)
    steps = [(name, round(rng.uniform(0.0, 5.0), 2)) for name in order]
    plan = "[" + ", ".join(f"LaunchStep({name!r}, {delay})" for name, delay in steps) + "]"
    result = start_graph(install_prefix, tmp_path, plan, ready_timeout=90.0)
    assert result.returncode == 0, (steps, result.stdout + result.stderr)

    from uvm_correction.reporting.report import arm_of_params_file, load_run

    run = load_run(
        tmp_path / "run", "graph, corrected", scenario_path=None, run_arm=arm_of_params_file(PARAMS)
    )
    row = run.row(DURATION)
    # Measured 0.012 mm at t = 0 and 0.22 mm at worst over 4 s (2 cores, another test process beside it);
    # the target is 1 mm. Without the handshake a late chain gave 40 to 400 mm.
    assert row.point.maximum <= 1e-3, (steps, row)
    assert run.start_check(1e-3).startswith("start: "), run.start_check(1e-3)


def test_a_withheld_node_times_out_with_a_message_naming_it(install_prefix: Path, tmp_path: Path) -> None:
    plan = "[" + ", ".join(f"LaunchStep({name!r})" for name in ("recorder", *PIPELINE) if name != "ipk") + "]"
    result = start_graph(install_prefix, tmp_path, plan, ready_timeout=10.0)
    assert result.returncode != 0
    assert "not ready after 10 s" in result.stderr, result.stderr
    assert "ipk (no status received)" in result.stderr, result.stderr
