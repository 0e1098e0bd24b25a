"""``envelope``: which vehicle motions can this arm absorb on this task, and which limit breaks first.

Sweeps the scenario's vehicle motion (or a JONSWAP-shaped random drift, ``--sea jonswap``)
scaled in amplitude and frequency, one offline run per cell on every core
(``uvm_correction/core/runners/envelope.py`` says what a cell runs and how the binding limit is
chosen). Prints a table, writes ``--json`` (a list, one object per cell: ``amplitude_scale``,
``frequency_scale``, ``eps_max_m``, ``eps_rms_m``, ``holds``, ``binding_limit``, and
``first_limit``, ``limits`` ...) and a heat map. Examples::

    envelope --amplitude-scales 0.5,1,2,4 --frequency-scales 0.5,1,2 --tolerance 0.001 --json env.json
    envelope --scenario config/alpha5_scenario.yaml --workers 2 --output results/envelope
    envelope --sea jonswap --significant-motion 0.14 --significant-angle 0.15 --peak-period 3.1
    envelope --scenario config/bluerov2_heavy_alpha5_sea_scenario.yaml --significant-heights 0,0.2,0.5
                                                  # a free vehicle on the engine: sea states Hs x Tp
    envelope --engine dask                        # the same cells on a local Dask cluster
    envelope --engine dask --dask-address tcp://scheduler:8786   # on an existing cluster
    envelope --vehicle-bag dive.db3 --pose-topic /odom      # one cell: the recorded dive's vehicle

A recorded vehicle (``offline_sim``'s ``--vehicle-bag`` options, or a scenario's ``vehicle_bag``)
is taken as it was: its one cell, scales 1.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from tqdm import tqdm

from uvm_correction.core.arm.description import ArmDescriptionError
from uvm_correction.core.runners.envelope import ENGINES, CellResult, default_workers, jonswap_motion, sweep
from uvm_correction.core.runners.scenario import Scenario, ScenarioError
from uvm_correction.core.runners.world_envelope import SeaCell, sea_sweep
from uvm_correction.tools import offline_sim


def _scales(text: str) -> list[float]:
    try:
        values = [float(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not values or any(not (v > 0.0 and v < float("inf")) for v in values):
        raise argparse.ArgumentTypeError(f"expected numbers > 0, got {text!r}")
    return values


def _levels(text: str) -> list[float]:
    try:
        values = [float(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not values or any(not (v >= 0.0 and v < float("inf")) for v in values):
        raise argparse.ArgumentTypeError(f"expected numbers >= 0, got {text!r}")
    return values


DEFAULT_AMPLITUDE_SCALES = [0.5, 1.0, 2.0, 4.0]
DEFAULT_FREQUENCY_SCALES = [0.5, 1.0, 2.0]


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="envelope", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenario", default=None, help="scenario YAML (default: config/paper_scenario.yaml)"
    )
    parser.add_argument(
        "--amplitude-scales",
        type=_scales,
        default=None,
        help="e.g. 0.5,1,2,4 (default; 1 for a recorded vehicle)",
    )
    parser.add_argument(
        "--frequency-scales",
        type=_scales,
        default=None,
        help="e.g. 0.5,1,2 (default; 1 for a recorded vehicle)",
    )
    parser.add_argument(
        "--tolerance", type=float, default=0.001, help="[m] eps_max at or below which it holds"
    )
    parser.add_argument("--workers", type=int, default=None, help="processes (default: every core)")
    parser.add_argument("--engine", choices=ENGINES, default="local", help="local process pool or Dask")
    parser.add_argument(
        "--dask-address", default=None, help="an existing Dask scheduler (default: a local cluster)"
    )
    parser.add_argument(
        "--sensors", default=None, help="a config/sensors preset replacing the measurement section"
    )
    parser.add_argument("--seed", type=int, default=None, help="the sensors' seed")
    parser.add_argument(
        "--sea", choices=("scenario", "jonswap"), default="scenario", help="the motion scaled"
    )
    parser.add_argument(
        "--significant-motion", type=float, default=0.14, help="[m] jonswap: 4 sqrt(m0) per axis"
    )
    parser.add_argument("--significant-angle", type=float, default=0.15, help="[rad] jonswap: per angle")
    parser.add_argument("--peak-period", type=float, default=3.1, help="[s] jonswap: spectral peak")
    parser.add_argument("--gamma", type=float, default=3.3, help="jonswap: peak enhancement")
    parser.add_argument("--sea-seed", type=int, default=1, help="jonswap: the phases' seed")
    parser.add_argument(
        "--significant-heights",
        type=_levels,
        default=[0.0, 0.2, 0.5],
        help="[m] free vehicle on the engine: the sea states' Hs, e.g. 0,0.2,0.5",
    )
    parser.add_argument(
        "--peak-periods", type=_scales, default=[3.0, 5.0, 8.0], help="[s] free vehicle: the sea states' Tp"
    )
    parser.add_argument("--json", type=Path, default=None, help="write the cells to this file")
    parser.add_argument(
        "--output", type=Path, default=Path("results/envelope"), help="folder for the heat map"
    )
    parser.add_argument("--no-plots", action="store_true", help="no heat map")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    offline_sim.add_vehicle_bag_arguments(parser)
    return parser.parse_args(argv)


def grid_for(args: argparse.Namespace, scenario: Scenario) -> tuple[list[float], list[float]]:
    """The amplitude and frequency scales: the command line's, or the defaults (1 and 1 for a
    recorded vehicle, which is taken as it was)."""
    if scenario.recording is None:
        return (
            args.amplitude_scales or DEFAULT_AMPLITUDE_SCALES,
            args.frequency_scales or DEFAULT_FREQUENCY_SCALES,
        )
    for name in ("amplitude_scales", "frequency_scales"):
        if getattr(args, name) not in (None, [1.0]):
            raise ScenarioError(f"--{name.replace('_', '-')}: a recorded vehicle is taken as it was: 1 only")
    return [1.0], [1.0]


def scenario_for(args: argparse.Namespace) -> Scenario:
    """The scenario file with the command line's sensors (as offline_sim's) and sea applied."""
    scenario = offline_sim.scenario_for(args)
    if args.sea == "jonswap":
        if scenario.recording is not None:
            raise ScenarioError("--sea jonswap: the vehicle is a recorded one already")
        try:
            motion = jonswap_motion(
                args.significant_motion,
                args.significant_angle,
                args.peak_period,
                gamma=args.gamma,
                seed=args.sea_seed,
            )
        except ValueError as error:
            raise ScenarioError(f"--sea jonswap: {error}") from None
        scenario = scenario.with_changes(vehicle_motion=motion)
    return scenario


def format_table(cells: list[CellResult], tolerance: float) -> str:
    """The cells as a markdown table."""
    lines = [
        f"| amplitude x | frequency x | eps_max [mm] | eps_rms [mm] | holds ({tolerance * 1e3:g} mm) "
        "| binding limit | first limit (t [s]) |",
        "|---:|---:|---:|---:|:---:|---|---|",
    ]
    for c in cells:
        first = (
            c.first_limit if c.first_limit_time_s is None else f"{c.first_limit} ({c.first_limit_time_s:.3f})"
        )
        lines.append(
            f"| {c.amplitude_scale:g} | {c.frequency_scale:g} | {c.eps_max_m * 1e3:.4f} "
            f"| {c.eps_rms_m * 1e3:.4f} | "
            f"{'yes' if c.holds else 'no'} | {c.binding_limit} | {first} |"
        )
    return "\n".join(lines)


def plot_heat_map(cells: list[CellResult], tolerance: float, path: Path, title: str) -> Path:
    """eps_max over the grid (log colour), each cell labelled with its eps and binding limit."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import LogNorm

    amplitudes = sorted({c.amplitude_scale for c in cells})
    frequencies = sorted({c.frequency_scale for c in cells})
    eps = np.full((len(amplitudes), len(frequencies)), np.nan)
    for c in cells:
        eps[amplitudes.index(c.amplitude_scale), frequencies.index(c.frequency_scale)] = c.eps_max_m * 1e3
    figure, axis = plt.subplots(figsize=(1.9 * len(frequencies) + 2.5, 0.9 * len(amplitudes) + 2.0))
    floor = max(float(np.nanmin(eps)), 1e-4)
    image = axis.imshow(
        eps,
        origin="lower",
        cmap="RdYlGn_r",
        norm=LogNorm(vmin=floor, vmax=max(float(np.nanmax(eps)), floor * 10)),
        aspect="auto",
    )
    for c in cells:
        i, j = amplitudes.index(c.amplitude_scale), frequencies.index(c.frequency_scale)
        label = "holds" if c.holds else c.binding_limit
        axis.text(j, i, f"{c.eps_max_m * 1e3:.3g} mm\n{label}", ha="center", va="center", fontsize=7)
    axis.set_xticks(range(len(frequencies)), [f"{f:g}" for f in frequencies])
    axis.set_yticks(range(len(amplitudes)), [f"{a:g}" for a in amplitudes])
    axis.set_xlabel("frequency scale")
    axis.set_ylabel("amplitude scale")
    figure.colorbar(image, ax=axis, label="eps_max [mm]")
    axis.set_title(f"{title}\n(holds: eps_max <= {tolerance * 1e3:g} mm)", fontsize=9)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def format_sea_table(cells: list[SeaCell], tolerance: float) -> str:
    """The sea-state cells as a markdown table."""
    lines = [
        f"| Hs [m] | Tp [s] | eps_max [mm] | eps_rms [mm] | holds ({tolerance * 1e3:g} mm) | binding limit "
        "| vehicle excursion [mm] | tilt [rad] | thrust saturated [s] |",
        "|---:|---:|---:|---:|:---:|---|---:|---:|---:|",
    ]
    for c in cells:
        lines.append(
            f"| {c.significant_height_m:g} | {c.peak_period_s:g} | {c.eps_max_m * 1e3:.4f} "
            f"| {c.eps_rms_m * 1e3:.4f} | {'yes' if c.holds else 'no'} | {c.binding_limit} "
            f"| {c.vehicle_excursion_m * 1e3:.1f} | {c.vehicle_tilt_rad:.4f} | {c.thrust_saturated_s:.2f} |"
        )
    return "\n".join(lines)


def sea_main(args: argparse.Namespace, scenario: Scenario, workers: int) -> int:
    """The envelope of a free vehicle on the engine: sea states instead of scale factors."""
    started = time.perf_counter()
    try:
        cells = sea_sweep(
            scenario, args.significant_heights, args.peak_periods, args.tolerance, workers=workers
        )
    except (ScenarioError, ArmDescriptionError, ValueError) as error:
        print(f"envelope: {error}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - started
    print(format_sea_table(cells, args.tolerance))
    print(f"\n{len(cells)} sea states of scenario {scenario.name!r} in {wall:.1f} s on {workers} worker(s)")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps([c.record() for c in cells], indent=2) + "\n", encoding="utf-8")
        print(f"cells: {args.json}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if not (args.tolerance > 0.0 and args.tolerance < float("inf")):
        print(f"envelope: --tolerance must be > 0 [m], got {args.tolerance}", file=sys.stderr)
        return 2
    if args.workers is not None and args.workers < 1:
        print(f"envelope: --workers must be >= 1, got {args.workers}", file=sys.stderr)
        return 2
    workers = args.workers if args.workers is not None else default_workers()
    try:
        scenario = scenario_for(args)
        if (
            scenario.world is not None
            and scenario.world.engine == "mujoco"
            and scenario.world.vehicle == "free"
        ):
            return sea_main(args, scenario, workers)
        amplitude_scales, frequency_scales = grid_for(args, scenario)
        total = len(amplitude_scales) * len(frequency_scales)
        with tqdm(total=total, desc="cells", unit="cell", disable=args.quiet, file=sys.stderr) as bar:

            def advance(done: int, _total: int) -> None:
                bar.n = done
                bar.refresh()

            started = time.perf_counter()
            cells = sweep(
                scenario,
                amplitude_scales,
                frequency_scales,
                args.tolerance,
                workers=workers,
                engine=args.engine,
                dask_address=args.dask_address,
                progress=advance,
            )
            wall = time.perf_counter() - started
    except (ScenarioError, ArmDescriptionError, ValueError) as error:
        print(f"envelope: {error}", file=sys.stderr)
        return 2
    print(format_table(cells, args.tolerance))
    print(
        f"\n{len(cells)} cells of scenario {scenario.name!r} ({scenario.duration:g} s each) "
        f"in {wall:.2f} s on "
        f"{workers} worker(s), engine {args.engine}: {len(cells) / wall:.1f} cells/s"
    )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps([c.record() for c in cells], indent=2) + "\n", encoding="utf-8")
        print(f"cells: {args.json}")
    if not args.no_plots:
        path = plot_heat_map(
            cells, args.tolerance, args.output / f"envelope_{scenario.name}.png", f"envelope: {scenario.name}"
        )
        print(f"heat map: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
