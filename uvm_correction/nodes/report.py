"""``report``: the accuracy table and Fig. 5/6 plots from recorded bags.

Reads ``arm/effector_pose`` (Pk, world) and ``fps/target`` (P(t), world) from
one bag or two (with and without correction), with rosbags only (no ROS
needed). P(t) is interpolated linearly to each effector stamp (the program is
sampled at 200 Hz; the interpolation error is below 1 um on the paper's path).
eps is computed with the offline simulator's metrics: the distance to P(t) and
the distance to the path curve (the curve from ``--scenario``).

The window starts where the program starts moving in the bag (the first
``fps/target`` more than 1 um from the first one; before that the arm holds
the first point) and lasts ``--duration`` seconds (default: to the end).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uvm_correction.accuracy_table import AccuracyRow, format_table
from uvm_correction.bag_io import pose_series, read_bag
from uvm_correction.core.metrics import point_deviation, summarize
from uvm_correction.core.scenario import ScenarioError, load_scenario
from uvm_correction.plots import plot_deviation_comparison, plot_effector

EFFECTOR_TOPIC = "arm/effector_pose"
TARGET_TOPIC = "fps/target"
MOVE_THRESHOLD = 1e-6
"""[m] the program has started once P(t) is this far from its first point."""


class ReportError(ValueError):
    """A bag that cannot be reported on; the message names the bag and topic."""


@dataclass(frozen=True)
class BagRun:
    """One recorded run, on the program's time axis (t = 0 at its start)."""

    label: str
    times: np.ndarray  # (N,) [s]
    effector: np.ndarray  # (N, 3) [m]
    desired: np.ndarray  # (N, 3) [m]
    point_error: np.ndarray  # (N,) [m]
    path_error: np.ndarray  # (N,) [m]

    def row(self, duration: float | None) -> AccuracyRow:
        window = (0.0, float(self.times[-1]) if duration is None else duration)
        return AccuracyRow(
            self.label,
            summarize(self.times, self.point_error, window),
            summarize(self.times, self.path_error, window),
        )


def _topic(namespace: str, name: str) -> str:
    return f"/{namespace.strip('/')}/{name}" if namespace.strip("/") else f"/{name}"


def load_run(bag: Path, label: str, *, scenario_path: str | None, namespace: str = "") -> BagRun:
    """Effector and program series of a bag, with both eps definitions."""
    effector_topic, target_topic = _topic(namespace, EFFECTOR_TOPIC), _topic(namespace, TARGET_TOPIC)
    if not (bag / "metadata.yaml").is_file():
        raise ReportError(f"{bag}: not a rosbag2 folder (no metadata.yaml)")
    series = read_bag(bag, [effector_topic, target_topic])
    for topic in (effector_topic, target_topic):
        if topic not in series or len(series[topic]) < 2:
            raise ReportError(f"{bag}: topic {topic} missing or has fewer than 2 messages")
    effector_ns, effector, _ = pose_series(series[effector_topic])
    target_ns, desired, _ = pose_series(series[target_topic])
    order = np.argsort(target_ns, kind="stable")
    target_ns, desired = target_ns[order], desired[order]
    moved = np.flatnonzero(np.linalg.norm(desired - desired[0], axis=1) > MOVE_THRESHOLD)
    if moved.size == 0:
        raise ReportError(f"{bag}: the program on {target_topic} never moves")
    start_ns = int(target_ns[moved[0]])
    inside = (effector_ns >= target_ns[0]) & (effector_ns <= target_ns[-1]) & (effector_ns >= start_ns)
    effector_ns, effector = effector_ns[inside], effector[inside]
    relative = (effector_ns - start_ns) * 1e-9
    target_t = (target_ns - start_ns) * 1e-9
    desired_at = np.stack([np.interp(relative, target_t, desired[:, axis]) for axis in range(3)], -1)
    try:
        trajectory = load_scenario(scenario_path).trajectory()
    except ScenarioError as error:
        raise ReportError(str(error)) from None
    path_error, _ = trajectory.distance_to_path(effector, desired_at[:, 1])
    return BagRun(label, relative, effector, desired_at, point_deviation(effector, desired_at), path_error)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="report", description=__doc__.splitlines()[0])
    parser.add_argument("--corrected", type=Path, required=True, help="bag of the run with correction")
    parser.add_argument("--uncorrected", type=Path, default=None, help="bag of the run without correction")
    parser.add_argument("--output", type=Path, default=Path("results/report"), help="folder for the plots")
    parser.add_argument(
        "--duration", type=float, default=None, help="window length from the program's start [s]"
    )
    parser.add_argument("--scenario", default=None, help="scenario YAML with the path (default: the paper's)")
    parser.add_argument("--namespace", default="", help="namespace the graph ran in")
    parser.add_argument("--no-plots", action="store_true")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv if argv is not None else sys.argv[1:])
    try:
        runs = [
            load_run(
                args.corrected, "graph, corrected", scenario_path=args.scenario, namespace=args.namespace
            )
        ]
        if args.uncorrected is not None:
            runs.append(
                load_run(
                    args.uncorrected,
                    "graph, uncorrected",
                    scenario_path=args.scenario,
                    namespace=args.namespace,
                )
            )
        rows = [run.row(args.duration) for run in runs]
    except (ReportError, ValueError) as error:
        print(f"report: {error}", file=sys.stderr)
        return 2
    comparisons = [(rows[1].label, rows[0].label)] if len(rows) == 2 else []
    print(format_table(rows, comparisons))
    if not args.no_plots:
        written = [
            plot_effector(
                runs[0].times,
                runs[0].effector,
                runs[0].desired,
                runs[0].point_error,
                args.output / "fig5_graph_corrected.png",
                title="Graph, with correction: effector and eps(t)",
            )
        ]
        if len(runs) == 2:
            written.append(
                plot_effector(
                    runs[1].times,
                    runs[1].effector,
                    runs[1].desired,
                    runs[1].point_error,
                    args.output / "fig6_graph_uncorrected.png",
                    title="Graph, without correction: eps(t)",
                )
            )
        written.append(
            plot_deviation_comparison(
                [(run.label, run.times, run.point_error) for run in runs],
                args.output / "graph_deviation_comparison.png",
                title="eps(t) = |Pk - P(t)| from the bags",
            )
        )
        print("plots: " + ", ".join(str(path) for path in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
