"""A recorded dive through the node graph: ``graph_run --vehicle-bag`` (what ``scripts/demo.sh`` runs) plays
a sqlite3 bag of the paper's motion (50 Hz Odometry, NED / FRD, written by rosbags) into live cmt, ipk
and arm_plant on sim time, with and without correction, records both runs and reports them."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from conftest import installed_env
from dive_bags import DiveBag, write_dive_bag

MM = 1e-3
PLAYBACK_RATE = 0.5
"""Half the wall clock's speed: the suite runs beside this test on 2 cores (at rate 1 on a machine with
a load of 8, the plant fell up to 0.3 s behind the sim clock and held the arm: 3.8 mm)."""


def table_row(out: str, label: str) -> tuple[float, float]:
    """(eps_max, eps_rms) [m] to P(t) of the report's row ``label``."""
    row = re.search(rf"^\| {re.escape(label)} \| (\S+) \| (\S+) \|", out, re.MULTILINE)
    assert row is not None, f"no row {label!r} in:\n{out}"
    return float(row.group(1)) * MM, float(row.group(2)) * MM


def test_a_recorded_dive_through_the_graph(install_prefix: Path, tmp_path: Path) -> None:
    bag = write_dive_bag(tmp_path / "dive_db3", "sqlite3", DiveBag())
    command = [sys.executable, "-m", "uvm_correction.tools.graph_run", "--vehicle-bag", str(bag)]
    command += ["--pose-topic", "/odom", "--world-convention", "ned", "--body-convention", "frd"]
    command += ["--playback-rate", f"{PLAYBACK_RATE:g}", "--output", str(tmp_path / "graph")]
    done = subprocess.run(
        command, env=installed_env(install_prefix), cwd=tmp_path, capture_output=True, text=True, timeout=420
    )
    print(done.stdout, done.stderr)
    assert done.returncode == 0
    out = done.stdout
    assert "cmt vehicle_input odometry, frames map_ned / base_link_frd" in out
    corrected_max, corrected_rms = table_row(out, "graph, corrected")
    uncorrected_max, _ = table_row(out, "graph, uncorrected")
    # Measured at rate 0.5 (load 13 on 2 cores): 0.0128 mm max, 0.0074 RMS; 0.009 - 0.31 mm is the
    # spread of the paper's own graph runs (README), whose top this bound allows.
    assert corrected_max <= 0.5 * MM
    assert corrected_rms <= 0.03 * MM
    assert uncorrected_max / corrected_max >= 100.0  # 115.2 mm when the plant keeps up: 9000x
    assert "recorded vehicle: " in out and "/odom 50.0 Hz; skipped: none; gaps: none" in out
    assert "arm limits (envelope): the correction keeps up, none binds" in out
    assert "nan" not in out.lower()
    spectrum = next((tmp_path / "graph").glob("*/plots/vehicle_spectrum.png"))
    assert spectrum.stat().st_size > 0
