"""Speed of the envelope sweep on the paper's scenario: cells per second, serial against every core.

Grids: the paper's motion scaled 0.5 to 1.25 in amplitude and frequency (16 cells that hold),
the command's default 4x3 and a 6x6 over 0.5 to 4 (cells the IK loses go sample by sample and
cost several times more). Per grid: serial in this process (its CPU per cell), then a
:class:`CellPool` and, with ``--dask``, a local Dask cluster: their start (processes up,
runner built in each) and the sweep timed apart, cells/s and the speed-up against serial given
with the start included and without it. Serial and the engines alternate for ``--repeat``
rounds (medians and ranges printed: the machine's load drifts). Prints the load average
before and after (the machine is shared: measure below 1.5). Run from the repository root::

    .venv/bin/python bench/bench_envelope.py [--dask] [--grids holding,default,6x6] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from typing import Any

from uvm_correction.core.runners.envelope import (
    CellPool,
    CellResult,
    CellRunner,
    DaskCells,
    default_workers,
    grid,
    single_threaded_blas,
)
from uvm_correction.core.runners.scenario import load_scenario

SPEED_UP_TARGET = 1.7
CELLS_PER_SECOND_TARGET = 10.0
TOLERANCE = 1e-3
GRIDS = {
    "holding": ([0.5, 0.75, 1.0, 1.25], [0.5, 0.75, 1.0, 1.25]),
    "default": ([0.5, 1.0, 2.0, 4.0], [0.5, 1.0, 2.0]),
    "6x6": ([0.5, 0.75, 1.0, 1.5, 2.0, 4.0], [0.5, 0.75, 1.0, 1.25, 1.5, 2.0]),
}


def _serial(runner: CellRunner, cells: list[tuple[float, float]]) -> tuple[list[CellResult], float, float]:
    """(cells, wall [s], CPU [s]) of the serial sweep in this process."""
    wall, cpu = time.perf_counter(), time.process_time()
    with single_threaded_blas():
        results = [runner.run(a, f) for a, f in cells]
    return results, time.perf_counter() - wall, time.process_time() - cpu


def _parallel(
    start: Callable[[], Any], cells: list[tuple[float, float]]
) -> tuple[list[CellResult], float, float]:
    """(cells, start [s], sweep [s]) on the engine ``start`` makes (closed afterwards)."""
    began = time.perf_counter()
    engine = start()
    try:
        started = time.perf_counter()
        results = engine.run(cells)
        return results, started - began, time.perf_counter() - started
    finally:
        engine.close()


def _median(values: list[float]) -> float:
    ordered = sorted(values)
    middle = len(ordered) // 2
    return ordered[middle] if len(ordered) % 2 else 0.5 * (ordered[middle - 1] + ordered[middle])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dask", action="store_true", help="also time a local Dask cluster")
    parser.add_argument("--grids", default=",".join(GRIDS), help=f"some of {', '.join(GRIDS)}")
    parser.add_argument(
        "--repeat", type=int, default=3, help="rounds per grid (serial then each engine; medians)"
    )
    args = parser.parse_args()
    scenario = load_scenario(None)
    workers = default_workers()
    print(f"{workers} cores; load average before {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    runner = CellRunner(scenario, TOLERANCE)
    runner.run(1.0, 1.0)  # warm: imports and caches, as a worker's first cell is not
    engines: list[tuple[str, Callable[[], Any]]] = [
        (f"pool of {workers}", lambda: CellPool(scenario, TOLERANCE, workers))
    ]
    if args.dask:
        engines.append((f"dask, {workers} workers", lambda: DaskCells(scenario, TOLERANCE, workers)))
    for name in args.grids.split(","):
        amplitudes, frequencies = GRIDS[name]
        cells = grid(amplitudes, frequencies)
        count = len(cells)
        serial_walls, serial_cpus = [], []
        starts: dict[str, list[float]] = {label: [] for label, _ in engines}
        sweeps: dict[str, list[float]] = {label: [] for label, _ in engines}
        ratios: dict[str, list[float]] = {label: [] for label, _ in engines}
        bare: dict[str, list[float]] = {label: [] for label, _ in engines}  # start excluded
        identical = True
        for _ in range(args.repeat):  # serial and the engines alternate: the machine's load drifts
            serial, serial_wall, serial_cpu = _serial(runner, cells)
            serial_walls.append(serial_wall)
            serial_cpus.append(serial_cpu / count)
            for label, start in engines:
                results, start_s, sweep_s = _parallel(start, cells)
                starts[label].append(start_s)
                sweeps[label].append(sweep_s)
                ratios[label].append(serial_wall / (start_s + sweep_s))
                bare[label].append(serial_wall / sweep_s)
                identical = identical and [c.record() for c in results] == [c.record() for c in serial]
        serial_wall = _median(serial_walls)
        print(
            f"{name} ({len(amplitudes)}x{len(frequencies)}), serial: {count} cells in {serial_wall:.2f} s, "
            f"{count / serial_wall:.1f} cells/s, CPU {_median(serial_cpus):.3f} s per cell "
            f"(medians of {args.repeat}; CPU {min(serial_cpus):.3f} to {max(serial_cpus):.3f})"
        )
        for label, _ in engines:
            start_s, sweep_s = _median(starts[label]), _median(sweeps[label])
            total = start_s + sweep_s
            ratio = _median(ratios[label])
            met = "met" if ratio >= SPEED_UP_TARGET else "not met"
            print(
                f"{name}, {label}: start {start_s:.2f} s, sweep {sweep_s:.2f} s; "
                f"with the start {count / total:.1f} cells/s, speed-up {ratio:.2f}x "
                f"({min(ratios[label]):.2f} to {max(ratios[label]):.2f}; target {SPEED_UP_TARGET}x: {met}); "
                f"without it {count / sweep_s:.1f} cells/s, {_median(bare[label]):.2f}x"
            )
        print(f"{name}: cells identical to serial in every round: {identical}")
    print(f"load average after {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"targets: >= {SPEED_UP_TARGET}x on 2 cores, >= {CELLS_PER_SECOND_TARGET:g} cells/s")


if __name__ == "__main__":
    main()
