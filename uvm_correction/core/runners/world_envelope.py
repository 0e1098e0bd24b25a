"""The envelope of a free vehicle on the engine: which sea states can this arm absorb, what binds.

One offline run on the world (:func:`~uvm_correction.core.runners.world_run.simulate_on_world`,
corrected) per cell of significant height Hs x peak period Tp, the scenario's sea otherwise kept
(seed, spectrum, depth, current). A cell holds when eps_max <= ``tolerance``. The binding limit
of a cell that does not hold, in this order (the envelope's names where they mean the same):
``thrust`` (a thruster stayed at its limit for longer than the station keeping's
``saturation_warning``), ``workspace`` (the IK left more than ``tolerance`` to a target),
``torque`` (the servo's torque limit clipped) or ``voltage`` (the paper drive's supply clipped),
else ``tracking`` (no limit acted: the drive's lag behind the moving target). Deterministic per
seed: the same cells give the same figures.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from uvm_correction.core.runners.scenario import Scenario
from uvm_correction.core.runners.simulator import load_arm
from uvm_correction.core.runners.world_run import WorldFigures, simulate_on_world


@dataclass(frozen=True)
class SeaCell:
    """One sea state's figures (SI units)."""

    significant_height_m: float
    peak_period_s: float
    eps_max_m: float
    eps_rms_m: float
    holds: bool
    binding_limit: str
    vehicle_excursion_m: float
    vehicle_tilt_rad: float
    thrust_saturated_s: float
    ik_miss_max_m: float

    def record(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def binding_limit(figures: WorldFigures, eps_max: float, tolerance: float, warning: float, drive: str) -> str:
    """The module text's rule."""
    if eps_max <= tolerance:
        return "none"
    if figures.thrust_saturated_max > warning:
        return "thrust"
    if figures.ik_miss_max > tolerance:
        return "workspace"
    if figures.drive_limited_ticks > 0:
        return "torque" if drive == "servo" else "voltage"
    return "tracking"


def run_sea_cell(scenario: Scenario, tolerance: float, height: float, period: float) -> SeaCell:
    """The corrected run of ``scenario`` in the sea state (``height`` [m], ``period`` [s])."""
    world = scenario.world
    if world is None or world.vehicle != "free":
        raise ValueError("a sea-state envelope needs a scenario with a free vehicle (world.vehicle: free)")
    cell = scenario.with_changes(world=world.with_sea(height, period))
    result, figures = simulate_on_world(cell, corrected=True, arm=load_arm(cell))
    summary = result.point_summary()
    warning = world.station_keeping.saturation_warning
    return SeaCell(
        significant_height_m=height,
        peak_period_s=period,
        eps_max_m=summary.maximum,
        eps_rms_m=summary.rms,
        holds=summary.maximum <= tolerance,
        binding_limit=binding_limit(figures, summary.maximum, tolerance, warning, world.drive),
        vehicle_excursion_m=figures.vehicle_excursion_max,
        vehicle_tilt_rad=figures.vehicle_tilt_max,
        thrust_saturated_s=figures.thrust_saturated_max,
        ik_miss_max_m=figures.ik_miss_max,
    )


def _cell(arguments: tuple[Scenario, float, float, float]) -> SeaCell:
    return run_sea_cell(*arguments)


def sea_sweep(
    scenario: Scenario,
    heights: Sequence[float],
    periods: Sequence[float],
    tolerance: float,
    *,
    workers: int = 1,
) -> list[SeaCell]:
    """Every (Hs, Tp) cell, Hs outer, on ``workers`` processes (results in grid order)."""
    for value in (*heights, *periods):
        if not value >= 0.0:
            raise ValueError(f"sea states need heights >= 0 and periods > 0, got {value!r}")
    if any(p <= 0.0 for p in periods):
        raise ValueError(f"peak periods must be > 0, got {list(periods)}")
    cells = [(scenario, tolerance, h, p) for h in heights for p in periods]
    if workers <= 1 or len(cells) == 1:
        return [_cell(c) for c in cells]
    with multiprocessing.get_context("spawn").Pool(min(workers, len(cells))) as pool:
        return pool.map(_cell, cells, chunksize=1)
