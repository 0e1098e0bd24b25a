"""The compensability envelope (core/runners/envelope.py, the envelope command): eps per cell, the limit
that binds, and the same bits on one process, a pool and a Dask cluster."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from uvm_correction.core.rotation import matrix_from_quaternion
from uvm_correction.core.runners import simulator
from uvm_correction.core.runners.envelope import (
    CellRunner,
    chunks,
    costly_first,
    grid,
    jonswap_motion,
    scaled_motion,
    sweep,
)
from uvm_correction.core.runners.scenario import MeasurementModel, Scenario, load_scenario
from uvm_correction.core.vehicle.estimator import EstimatorConfig, VehicleEstimator
from uvm_correction.core.vehicle.motion import VehicleMotion
from uvm_correction.core.vehicle.sensor_model import NS_PER_S, load_sensor_preset, sensor_streams
from uvm_correction.tools import envelope as envelope_cli

TOLERANCE = 1e-3


@pytest.fixture(scope="module")
def paper() -> Scenario:
    return load_scenario(None)


def _motion(**axes: tuple[float, float]) -> VehicleMotion:
    """One sine per named axis: (amplitude, angular frequency)."""
    return VehicleMotion.from_config(
        {axis: {"terms": [{"amplitude": a, "angular_frequency": w}]} for axis, (a, w) in axes.items()}
    )


def test_paper_cell_at_scale_one_is_offline_sims_run(paper: Scenario) -> None:
    reference = simulator.simulate(paper).point_summary()
    cell = CellRunner(paper, TOLERANCE).run(1.0, 1.0)
    # Measured: equal to the bit (difference 0.0); 15.0 um, nothing binds.
    assert abs(cell.eps_max_m - reference.maximum) <= 1e-9
    assert abs(cell.eps_rms_m - reference.rms) <= 1e-9
    assert cell.holds and cell.binding_limit == "none" and cell.limits == {}


# eps_max, eps_rms [m] of paper cells as the sweep computed them (CellRunner(load_scenario(None),
# 1e-3).run(a, f), printed with repr), re-pinned when the envelope took CMT's weighted correction law
# (core/correction/law.py): it moved them by 7e-10 m at most (the weight is within 1e-8 of 1 with
# these sensors). The speed-ups (BLAS on one thread, chunks on the pool) must leave every bit.
PINNED_CELLS = [
    (0.5, 2.0, 4.675004474595179e-05, 2.784105281487968e-05, "none"),
    (1.25, 0.75, 8.852743603137891e-06, 3.3185749525580635e-06, "none"),
    (2.0, 1.0, 0.06486364713600193, 0.0041704991501428194, "acceleration:joint_1"),
]


def test_cells_keep_the_values_computed_before_the_speed_ups(paper: Scenario) -> None:
    cells = sweep(paper, [0.5], [2.0], TOLERANCE, workers=1) + sweep(
        paper, [1.25, 2.0], [0.75, 1.0], TOLERANCE, workers=2
    )
    found = {(c.amplitude_scale, c.frequency_scale): c for c in cells}
    for a, f, eps_max, eps_rms, binding in PINNED_CELLS:
        cell = found[(a, f)]
        assert abs(cell.eps_max_m - eps_max) <= 1e-12 and abs(cell.eps_rms_m - eps_rms) <= 1e-12, (a, f)
        assert cell.binding_limit == binding, (a, f)


def test_chunks_keep_the_order_and_every_cell() -> None:
    cells = grid([0.5, 1.0, 2.0, 4.0, 8.0], [0.5, 1.0, 2.0])
    for workers in (1, 2, 3, 16):
        parts = chunks(cells, workers)
        assert [cell for part in parts for cell in part] == cells
        assert all(parts) and len(parts) <= max(len(cells), 8 * workers)
    assert [len(p) for p in chunks(grid([1.0] * 6, [1.0] * 6), 2)] == [3] * 12  # 36 cells, 2 workers


@pytest.mark.parametrize("preset", ["paper", "dvl_ins"])
def test_estimator_pose_series_is_the_tick_loop(paper: Scenario, preset: str) -> None:
    scenario = paper.with_changes(
        measurement=MeasurementModel.from_sensors(load_sensor_preset(preset), preset=preset, estimator=True)
    )
    times = np.arange(-1000, 3001) * scenario.control_period
    position, rotation, position_std, attitude_std, *_ = simulator._estimate(scenario, times, 9.81)
    assert isinstance(scenario.vehicle_motion, VehicleMotion)  # the paper's law, not a recorded dive
    params = scenario.measurement.sensor_parameters()
    streams = sensor_streams(params, scenario.vehicle_motion, times[0] - simulator.WARM_UP, times[-1], 9.81)
    estimator = VehicleEstimator(EstimatorConfig.for_sensors(params, gravity=9.81))
    series_position, quaternion, series_pstd, series_astd = estimator.state_series(
        streams.deliveries(), np.round(times * NS_PER_S).astype(np.int64)
    )
    # Measured: identical (0.0) for both presets, the std too.
    assert np.max(np.abs(series_position - position)) <= 1e-12
    assert np.max(np.abs(matrix_from_quaternion(quaternion) - rotation)) <= 1e-12
    assert np.max(np.abs(series_pstd - position_std)) <= 1e-15
    assert np.max(np.abs(series_astd - attitude_std)) <= 1e-15


@pytest.mark.parametrize(
    ("name", "motion", "expected"),
    [
        # x drifts 2 m slowly: the target leaves the reach at 5.4 s (the elbow's rate blows up 85 ms
        # before, put down to the reach); eps about 1 m.
        ("beyond the reach", _motion(x=(2.0, 0.1)), "workspace"),
        # the vehicle carries the path point onto the waist axis at 9.1 s
        ("onto the waist axis", _motion(y=(0.25, 0.5)), "singularity"),
        # yaw 1 rad at 4 rad/s: the waist needs 4 rad/s (limit 3) at 16 rad/s^2 (limit 20); 141 mm
        ("fast yaw", _motion(beta=(1.0, 4.0)), "velocity:joint_1"),
        # yaw 0.1 rad at 20 rad/s: 2 rad/s (within 3) at 40 rad/s^2 (limit 20); 26 mm
        ("jerky yaw", _motion(beta=(0.1, 20.0)), "acceleration:joint_1"),
    ],
)
def test_binding_limit_of_hand_made_cases(
    paper: Scenario, name: str, motion: VehicleMotion, expected: str
) -> None:
    cell = CellRunner(paper.with_changes(vehicle_motion=motion), TOLERANCE).run(1.0, 1.0)
    assert not cell.holds, name
    assert cell.binding_limit == expected, (name, cell.limits)


def test_a_low_supply_binds_voltage(paper: Scenario) -> None:
    cell = CellRunner(paper.with_changes(voltage_limit=1.5), TOLERANCE).run(1.0, 1.0)
    # Measured: 31.8 mm, voltage:joint_1 from t = 0 on.
    assert not cell.holds and cell.binding_limit == "voltage:joint_1"


def test_paper_sweep_finds_where_the_correction_stops_holding(paper: Scenario) -> None:
    cells = sweep(paper, [1.0, 2.0], [1.0], TOLERANCE, workers=1)
    assert [c.holds for c in cells] == [True, False]
    # Measured: 64.9 mm at twice the amplitude, the waist's acceleration limit from t = 0.008 s.
    assert cells[1].binding_limit == "acceleration:joint_1"
    assert cells[1].eps_max_m > 20.0 * TOLERANCE


def test_serial_pool_and_dask_give_the_same_bits(paper: Scenario) -> None:
    amplitudes, frequencies = [0.5, 2.0], [1.0, 2.0]
    serial = sweep(paper, amplitudes, frequencies, TOLERANCE, workers=1)
    pool = sweep(paper, amplitudes, frequencies, TOLERANCE, workers=2)
    dask = sweep(paper, amplitudes, frequencies, TOLERANCE, workers=2, engine="dask")
    assert [c.record() for c in pool] == [c.record() for c in serial]
    assert [c.record() for c in dask] == [c.record() for c in serial]
    assert [(c.amplitude_scale, c.frequency_scale) for c in serial] == [(0.5, 1), (0.5, 2), (2, 1), (2, 2)]


def test_command_writes_cells_and_heat_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cells.json"
    code = envelope_cli.main(
        [
            "--amplitude-scales", "1",
            "--frequency-scales", "0.5,1",
            "--tolerance", "0.001",
            "--workers", "1",
            "--json", str(out),
            "--output", str(tmp_path),
            "--quiet",
        ]
    )  # fmt: skip
    assert code == 0
    cells = json.loads(out.read_text())
    assert len(cells) == 2
    for key in ("amplitude_scale", "frequency_scale", "eps_max_m", "eps_rms_m", "holds", "binding_limit"):
        assert key in cells[0]
    assert (tmp_path / "envelope_paper.png").stat().st_size > 0
    assert "cells/s" in capsys.readouterr().out


def test_command_refuses_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as raised:
        envelope_cli.main(["--amplitude-scales", "0,1"])
    assert raised.value.code == 2
    assert envelope_cli.main(["--tolerance", "-1"]) == 2
    assert "--tolerance" in capsys.readouterr().err
    with pytest.raises(ValueError, match="frequency_scale"):
        scaled_motion(VehicleMotion.paper(), 1.0, math.nan)


def test_jonswap_motion_has_the_stated_significant_motion() -> None:
    motion = jonswap_motion(0.2, 0.1, 3.0, seed=4)
    for axis, significant in (("x", 0.2), ("z", 0.2), ("beta", 0.1)):
        amplitudes = np.array([t.amplitude for t in getattr(motion, axis).terms])
        assert 4.0 * math.sqrt(float(np.sum(amplitudes**2)) / 2.0) == pytest.approx(significant, rel=1e-12)
    peak = max(motion.x.terms, key=lambda t: t.amplitude).angular_frequency
    assert peak == pytest.approx(2.0 * math.pi / 3.0, rel=0.1)
    assert jonswap_motion(0.2, 0.1, 3.0, seed=4) == motion != jonswap_motion(0.2, 0.1, 3.0, seed=5)


def test_the_likely_costliest_cells_go_first() -> None:
    cells = grid([0.5, 1.0, 4.0], [0.5, 2.0])
    order = costly_first(cells)
    assert sorted(order) == list(range(len(cells)))
    assert cells[order[0]] == (4.0, 2.0) and cells[order[-1]] == (0.5, 0.5)
