"""Speed of the envelope sweep on the paper's scenario: cells per second, serial against every core.

Each sweep includes starting its worker processes (and each worker building its arm); the
serial sweep runs in this process. The grid is the paper's motion scaled 0.5 to 1.25 in
amplitude and frequency (the cells that hold; a cell the IK loses goes sample by sample and
costs several times more), then the command's default grid. Prints cells/s, the speed-up
against serial and the targets (1.7x on 2 cores, 10 cells/s). Run from the repository root::

    .venv/bin/python bench/bench_envelope.py [--dask]
"""

from __future__ import annotations

import argparse
import os
import time

from uvm_correction.core.envelope import default_workers, sweep
from uvm_correction.core.scenario import load_scenario

SPEED_UP_TARGET = 1.7
CELLS_PER_SECOND_TARGET = 10.0
TOLERANCE = 1e-3
GRIDS = {
    "holding 4x4": ([0.5, 0.75, 1.0, 1.25], [0.5, 0.75, 1.0, 1.25]),
    "default 4x3": ([0.5, 1.0, 2.0, 4.0], [0.5, 1.0, 2.0]),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dask", action="store_true", help="also time a local Dask cluster")
    args = parser.parse_args()
    scenario = load_scenario(None)
    workers = default_workers()
    print(f"{workers} cores; load average before {os.getloadavg()[0]:.2f}")
    for name, (amplitudes, frequencies) in GRIDS.items():
        cells = len(amplitudes) * len(frequencies)
        timings = {}
        engines = [("serial", 1, "local"), (f"{workers} processes", workers, "local")]
        if args.dask:
            engines.append((f"dask, {workers} workers", workers, "dask"))
        results = {}
        for label, count, engine in engines:
            started = time.perf_counter()
            results[label] = sweep(scenario, amplitudes, frequencies, TOLERANCE, workers=count, engine=engine)
            timings[label] = time.perf_counter() - started
        serial = timings["serial"]
        identical = all(
            [c.record() for c in r] == [c.record() for c in results["serial"]] for r in results.values()
        )
        for label, wall in timings.items():
            rate = cells / wall
            speed_up = serial / wall
            line = f"{name}, {label}: {cells} cells in {wall:.2f} s, {rate:.1f} cells/s, "
            line += f"speed-up {speed_up:.2f}x"
            if label != "serial":
                met = "met" if speed_up >= SPEED_UP_TARGET else "not met"
                line += f" (target {SPEED_UP_TARGET}x: {met}); "
                line += f"{rate / CELLS_PER_SECOND_TARGET:.2f} of {CELLS_PER_SECOND_TARGET:g} cells/s"
            print(line)
        print(f"{name}: cells identical across engines: {identical}")
    print(f"load average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
