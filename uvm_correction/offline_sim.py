"""``offline_sim``: the paper's scenario in one process, with and without correction.

Prints the accuracy table (both CS, both eps definitions, ratios) and writes
Fig. 5 / Fig. 6 style plots as PNG. Example::

    offline_sim --scenario config/paper_scenario.yaml --output results/offline
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from uvm_correction.accuracy_table import AccuracyRow, format_table
from uvm_correction.core.scenario import ScenarioError, load_scenario
from uvm_correction.core.simulator import RunResult, load_arm, simulate
from uvm_correction.plots import plot_deviation_comparison, plot_effector

RUNS = (
    ("corrected, feedforward CS", True, "feedforward"),
    ("uncorrected, feedforward CS", False, "feedforward"),
    ("corrected, proportional CS", True, "proportional"),
    ("uncorrected, proportional CS", False, "proportional"),
)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="offline_sim", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenario", default=None, help="scenario YAML (default: config/paper_scenario.yaml)"
    )
    parser.add_argument("--output", type=Path, default=Path("results/offline"), help="folder for the plots")
    parser.add_argument("--no-plots", action="store_true", help="print the table only")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser.parse_args(argv)


def run_all(args: argparse.Namespace) -> dict[str, RunResult]:
    scenario = load_scenario(args.scenario)
    arm = load_arm(scenario)
    results: dict[str, RunResult] = {}
    for label, corrected, law in RUNS:
        with tqdm(total=100, desc=label, unit="%", disable=args.quiet, leave=False, file=sys.stderr) as bar:

            def advance(done: int, total: int, bar: tqdm = bar) -> None:
                bar.n = round(100 * done / total)
                bar.refresh()

            results[label] = simulate(
                scenario.with_changes(control_law=law), corrected=corrected, arm=arm, progress=advance
            )
    return results


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        results = run_all(args)
    except ScenarioError as error:
        print(f"offline_sim: {error}", file=sys.stderr)
        return 2
    rows = [AccuracyRow(label, r.point_summary(), r.path_summary()) for label, r in results.items()]
    labels = [label for label, _, _ in RUNS]
    print(format_table(rows, [(labels[1], labels[0]), (labels[3], labels[2])]))
    simulated = sum(float(r.times[-1] - r.times[0]) for r in results.values())
    wall = sum(r.wall_time for r in results.values())
    print(f"\nsimulated {simulated:.1f} s in {wall:.2f} s wall ({simulated / wall:.0f}x real time)")
    if not args.no_plots:
        best, uncorrected = results[labels[0]], results[labels[1]]
        written = [
            plot_effector(
                best.times,
                best.effector,
                best.desired,
                best.point_error,
                args.output / "fig5_corrected.png",
                title="With correction (feedforward CS): effector and eps(t)",
            ),
            plot_effector(
                uncorrected.times,
                uncorrected.effector,
                uncorrected.desired,
                uncorrected.point_error,
                args.output / "fig6_uncorrected.png",
                title="Without correction: effector and eps(t)",
            ),
            plot_deviation_comparison(
                [(label, r.times, r.point_error) for label, r in results.items()],
                args.output / "deviation_comparison.png",
                title="eps(t) = |Pk - P(t)|, all runs",
            ),
        ]
        print("plots: " + ", ".join(str(p) for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
