"""Realistic navigation through the node graph: each node its own installed process, corrected runs.

One bound per sensor set, near what ``bench/graph_sensors.py`` measures on this project's 2-core
machine (10 s runs there, 6 s here); the uncorrected run is 115 mm at worst, 74 mm RMS.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from conftest import eps_row, run_corrected

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ROOT / "config" / "paper_graph.yaml"
DURATION = 6.0

# (preset, nav_gyro_sim changes, eps_max bound [m], eps_rms bound [m]); measured in the comments.
CASES = {
    # 6 s runs, the machine loaded (load average 4 on 2 cores): 0.81 and 0.52 mm at worst,
    # 0.16 and 0.087 mm RMS (offline 0.095 / 0.062 mm).
    "latency_0.05": ("", {"latency": 0.05}, 1.5e-3, 0.3e-3),
    # 0.54 and 0.57 mm at worst, 0.28 mm RMS twice (load average 3; offline 0.41 / 0.27 mm).
    "latency_0.1": ("", {"latency": 0.1}, 1.5e-3, 0.8e-3),
    # 4.0 and 3.4 mm at worst, 2.2 and 1.9 mm RMS (offline 3.1 / 1.7 mm over 3 seeds).
    "dvl_ins": ("dvl_ins", {}, 10e-3, 4e-3),
    # 57 and 62 mm at worst, 42 and 35 mm RMS: worse than dvl_ins by the physics of 4 Hz, 5 cm
    # fixes (the estimate's own error is as large), below the 115 / 76 mm without correction.
    # 9.0 mm at worst twice, 5.6 and 5.8 mm RMS (offline 8.1-13.3 / 4.7-7.6 mm over 10 seeds;
    # the filter's own std 6.3 mm: the sensor set's limit, docs/estimator.md).
    "paper_accuracy": ("paper_accuracy", {}, 20e-3, 12e-3),
    "usbl": ("usbl", {}, 115e-3, 60e-3),
}


@pytest.mark.parametrize("case", list(CASES))
def test_realistic_navigation_through_the_graph(install_prefix: Path, tmp_path: Path, case: str) -> None:
    preset, nav, max_bound, rms_bound = CASES[case]
    data = yaml.safe_load(PARAMS.read_text())
    data["nav_gyro_sim"]["ros__parameters"].update(nav)
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(data))
    result = run_corrected(install_prefix, tmp_path, params, DURATION, sensors=preset, seed=1)
    assert result.returncode == 0, result.stdout + result.stderr

    row = eps_row(tmp_path, case, params, DURATION)
    assert row.point.maximum <= max_bound, row
    assert row.point.rms <= rms_bound, row
