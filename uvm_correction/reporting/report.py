"""``report``: the accuracy table and Fig. 5/6 plots from recorded bags.

Reads one bag or two (with and without correction) with rosbags only (no ROS
needed). The effector's world position Pk is rebuilt from the recorded joint
states (``joint_states``, the plant's q) and the recorded ground truth
(``truth/vehicle_pose``) by the arm's direct kinematics: the truth is
interpolated between the two samples around each joint-state stamp, never
extrapolated, so Pk is what the arm really did. The plant's live
``arm/effector_pose`` has to extrapolate the truth to its publish time; its
eps is printed as a cross-check. P(t) (``fps/target``) is interpolated
linearly to each stamp (below 1 um of error on the paper's path at 100 Hz).
eps is computed with the offline simulator's metrics: the distance to P(t) and
the distance to the path curve (the curve and the arm from ``--scenario``).

The window starts at the program's t = 0: the stamp announced on
``fps/program_start`` when the bag has it, else where the program starts
moving (the first ``fps/target`` more than 1 um from the first one; before
that the arm holds the first point). It lasts ``--duration`` seconds
(default: to the end).

A teleoperated run (``fps`` ``source`` teleop) gets a section of its own
(:mod:`uvm_correction.reporting.teleop_section`): eps against the pilot's integrated target and
how far the effector moved while the target was at rest.

A bad start is never hidden: when eps of the corrected run at t = 0 is above
``--start-tolerance`` (the arm was not tracking when the program began), a
line of its own says so, with the time eps took to come below the tolerance
and stay there.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from uvm_correction.bags.bag_io import (
    TopicSeries,
    header_messages,
    joint_series,
    pose_series,
    read_bag,
    stamp_ns,
)
from uvm_correction.core.arm.serial_arm import SerialArm
from uvm_correction.core.correction.transform import uncorrect
from uvm_correction.core.rotation import matrix_from_quaternion
from uvm_correction.core.runners.metrics import point_deviation, summarize
from uvm_correction.core.runners.scenario import ScenarioError, load_scenario
from uvm_correction.core.runners.simulator import load_arm
from uvm_correction.core.vehicle.pose_at import Policy, interpolate_columns, poses_at
from uvm_correction.params_file import ParamsFileError
from uvm_correction.reporting.accuracy_table import AccuracyRow, format_table
from uvm_correction.reporting.plots import plot_deviation_comparison, plot_run
from uvm_correction.reporting.teleop_section import summarize_teleop, teleop_twists
from uvm_correction.ros.arm_params import arm_from_parameters, arm_values_in_file
from uvm_correction.ros.params import ParameterError

EFFECTOR_TOPIC = "arm/effector_pose"
TARGET_TOPIC = "fps/target"
JOINTS_TOPIC = "joint_states"
TRUTH_TOPIC = "truth/vehicle_pose"
PROGRAM_START_TOPIC = "fps/program_start"
MOVE_THRESHOLD = 1e-6
"""[m] the program has started once P(t) is this far from its first point."""
START_TOLERANCE = 1e-3
"""[m] default: eps of the corrected run above this at t = 0 is reported as a bad start."""
START_SPAN = 0.05
"""[s] eps "at t = 0" is the largest over the first samples of this span."""
START_FACTOR = 3.0
SETTLED_AFTER = 1.0
"""[s] the run's own eps level (for the start check) is its eps_rms from this time on."""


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
    live_point_error_max: float  # [m] eps_max of the plant's live arm/effector_pose

    def start_check(self, tolerance: float) -> str:
        """One line on the start: tracking at t = 0, or a bad start with its convergence time.

        The arm was not tracking when eps over the first :data:`START_SPAN` is above both
        ``tolerance`` and :data:`START_FACTOR` times the run's own eps_rms after
        :data:`SETTLED_AFTER` (noisy navigation keeps eps at its own level from the start)."""
        first = self.point_error[self.times <= self.times[0] + START_SPAN]
        at_start = float(first.max())
        later = self.point_error[self.times >= SETTLED_AFTER]
        level = START_FACTOR * float(np.sqrt(np.mean(later**2))) if later.size else 0.0
        bound = max(tolerance, level)
        what = f"{bound * 1000:.3g} mm" + (
            f" ({START_FACTOR:g} x the run's eps_rms)" if level > tolerance else ""
        )
        if at_start <= bound:
            return f"start: {self.label}: tracking at t = 0 (eps {at_start * 1000:.3f} mm <= {what})"
        above = np.flatnonzero(self.point_error > bound)
        last = int(above[-1])
        if last + 1 >= len(self.times):
            converged = f"eps never stayed below {bound * 1000:.3g} mm in the bag"
        else:
            converged = f"eps below {bound * 1000:.3g} mm from t = {self.times[last + 1]:.3f} s on"
        return (
            f"BAD START: {self.label}: eps at t = 0 was {at_start * 1000:.3f} mm > {what}: "
            f"the arm was not tracking when the program started; {converged}"
        )

    def row(self, duration: float | None) -> AccuracyRow:
        window = (0.0, float(self.times[-1]) if duration is None else duration)
        return AccuracyRow(
            self.label,
            summarize(self.times, self.point_error, window),
            summarize(self.times, self.path_error, window),
        )


def _topic(namespace: str, name: str) -> str:
    return f"/{namespace.strip('/')}/{name}" if namespace.strip("/") else f"/{name}"


def _sorted_pose(series: TopicSeries) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    stamps, positions, quaternions = pose_series(series)
    order = np.argsort(stamps, kind="stable")
    return stamps[order], positions[order], quaternions[order]


class RunArm(NamedTuple):
    """The arm a run used and the prefix its joint_states names carry."""

    arm: SerialArm
    joint_prefix: str = ""


def arm_of_params_file(path: Path) -> RunArm:
    """The arm of a graph's params file: ``ipk``'s arm parameters (its section over ``/**``; the defaults of
    :data:`~uvm_correction.ros.arm_params.ARM_PARAMETERS` for the ones it leaves out) and
    ``joint_prefix``; the run's own arm, not a scenario's copy of it."""
    try:
        section, values = arm_values_in_file(path, "ipk")
        arm = arm_from_parameters(values)
    except ParamsFileError as error:
        raise ReportError(str(error)) from None
    except (ParameterError, ValueError, OSError) as error:
        raise ReportError(f"{path}: the ipk section's arm: {error}") from None
    return RunArm(arm, str(section.get("joint_prefix", "")))


def _arm_columns(names: list[str], run_arm: RunArm, topic: str) -> list[int]:
    """Columns of the arm's joints (in its order, prefixed) among a JointState series' names."""
    wanted = [run_arm.joint_prefix + name for name in run_arm.arm.joint_names]
    missing = [name for name in wanted if name not in names]
    if missing:
        raise ReportError(f"{topic}: joint_states lack the arm's joints {missing} (names {names})")
    return [names.index(name) for name in wanted]


def rebuilt_effector(
    joints: TopicSeries, truth: TopicSeries, scenario_path: str | None, run_arm: RunArm | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(stamps [ns], Pk (N, 3)) from joint states (by name) and the bracketing ground-truth poses;
    the arm is ``run_arm``'s, else the scenario's."""
    if run_arm is None:
        run_arm = RunArm(load_arm(load_scenario(scenario_path)))
    joint_ns, names, positions, _, _ = joint_series(joints)
    positions = positions[:, _arm_columns(names, run_arm, JOINTS_TOPIC)]
    truth_ns, truth_position, truth_quaternion = _sorted_pose(truth)
    keep = (joint_ns >= truth_ns[0]) & (joint_ns <= truth_ns[-1])
    joint_ns, positions = joint_ns[keep], positions[keep]
    vehicle, quaternion = poses_at(joint_ns, truth_ns, truth_position, truth_quaternion, Policy.NLERP)
    effector = uncorrect(run_arm.arm.forward_many(positions), vehicle, matrix_from_quaternion(quaternion))
    return joint_ns, effector


def load_run(
    bag: Path, label: str, *, scenario_path: str | None, namespace: str = "", run_arm: RunArm | None = None
) -> BagRun:
    """Effector and program series of a bag, with both eps definitions; the arm is ``run_arm``'s
    (a params file's, :func:`arm_of_params_file`), else the scenario's."""
    names = (EFFECTOR_TOPIC, TARGET_TOPIC, JOINTS_TOPIC, TRUTH_TOPIC)
    topics = {name: _topic(namespace, name) for name in names}
    start_topic = _topic(namespace, PROGRAM_START_TOPIC)
    if not (bag / "metadata.yaml").is_file():
        raise ReportError(f"{bag}: not a rosbag2 folder (no metadata.yaml)")
    series = read_bag(bag, [*topics.values(), start_topic])
    for name, topic in topics.items():
        if name != EFFECTOR_TOPIC and (topic not in series or len(series[topic]) < 2):
            raise ReportError(f"{bag}: topic {topic} missing or has fewer than 2 messages")
    target_ns, desired, _ = _sorted_pose(series[topics[TARGET_TOPIC]])
    announced = series.get(start_topic)
    if announced is not None and len(announced):
        start_ns = stamp_ns(header_messages(announced)[-1].stamp)
    else:
        moved = np.flatnonzero(np.linalg.norm(desired - desired[0], axis=1) > MOVE_THRESHOLD)
        if moved.size == 0:
            raise ReportError(f"{bag}: the program on {topics[TARGET_TOPIC]} never moves")
        start_ns = int(target_ns[moved[0]])
    target_t = (target_ns - start_ns) * 1e-9
    try:
        scenario = load_scenario(scenario_path)
        effector_ns, effector = rebuilt_effector(
            series[topics[JOINTS_TOPIC]], series[topics[TRUTH_TOPIC]], scenario_path, run_arm
        )
    except ScenarioError as error:
        raise ReportError(str(error)) from None

    def on_program(stamps: np.ndarray) -> np.ndarray:
        return (stamps >= target_ns[0]) & (stamps <= target_ns[-1]) & (stamps >= start_ns)

    inside = on_program(effector_ns)
    relative = (effector_ns[inside] - start_ns) * 1e-9
    effector = effector[inside]
    desired_at = interpolate_columns(relative, target_t, desired)
    path_error, _ = scenario.trajectory().distance_to_path(effector, desired_at[:, 1])
    live_error = np.empty(0)
    live = series.get(topics[EFFECTOR_TOPIC])
    if live is not None and len(live) >= 2:  # the plant's cross-check; a real arm has none
        live_ns, live_effector, _ = _sorted_pose(live)
        live_inside = on_program(live_ns)
        live_t = (live_ns[live_inside] - start_ns) * 1e-9
        live_desired = interpolate_columns(live_t, target_t, desired)
        live_error = point_deviation(live_effector[live_inside], live_desired)
    return BagRun(
        label,
        relative,
        effector,
        desired_at,
        point_deviation(effector, desired_at),
        path_error,
        float(live_error.max()) if live_error.size else float("nan"),
    )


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
    parser.add_argument(
        "--params-file",
        type=Path,
        default=None,
        help="the graph's params file: the arm and joint_prefix from its ipk section, not the scenario's",
    )
    parser.add_argument(
        "--start-tolerance",
        type=float,
        default=START_TOLERANCE,
        help="[m] eps of the corrected run at t = 0 above this is reported as a bad start",
    )
    parser.add_argument("--no-plots", action="store_true")
    return parser.parse_args(argv)


def _plots(runs: list[BagRun], output: Path) -> list[Path]:
    """Fig. 5 (the corrected run), Fig. 6 (the uncorrected one, if given) and the comparison."""
    corrected = "Graph, with correction: effector and eps(t)"
    written = [plot_run(runs[0], output / "fig5_graph_corrected.png", title=corrected)]
    if len(runs) == 2:
        uncorrected = "Graph, without correction: eps(t)"
        written.append(plot_run(runs[1], output / "fig6_graph_uncorrected.png", title=uncorrected))
    written.append(
        plot_deviation_comparison(
            [(run.label, run.times, run.point_error) for run in runs],
            output / "graph_deviation_comparison.png",
            title="eps(t) = |Pk - P(t)| from the bags",
        )
    )
    return written


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv if argv is not None else sys.argv[1:])
    try:
        run_arm = arm_of_params_file(args.params_file) if args.params_file is not None else None
        bags = [(args.corrected, "graph, corrected"), (args.uncorrected, "graph, uncorrected")]
        runs = [
            load_run(bag, label, scenario_path=args.scenario, namespace=args.namespace, run_arm=run_arm)
            for bag, label in bags
            if bag is not None
        ]
        rows = [run.row(args.duration) for run in runs]
    except (ReportError, ValueError) as error:
        print(f"report: {error}", file=sys.stderr)
        return 2
    comparisons = [(rows[1].label, rows[0].label)] if len(rows) == 2 else []
    print(format_table(rows, comparisons))
    print(runs[0].start_check(args.start_tolerance))
    for run in runs:
        if math.isnan(run.live_point_error_max):
            print(f"{run.label}: no arm/effector_pose in the bag (no plant): no live cross-check")
            continue
        print(
            f"{run.label}: eps_max of the plant's live arm/effector_pose "
            f"(truth extrapolated to its publish time) {run.live_point_error_max * 1000:.4f} mm"
        )
    for run, (bag, _) in zip(runs, [b for b in bags if b[0] is not None], strict=True):
        twists = teleop_twists(bag, args.namespace)
        if twists is not None:  # a teleoperated run: eps against the pilot's target, the holds
            inside = run.times <= (run.times[-1] if args.duration is None else args.duration)
            summary = summarize_teleop(
                run.label, run.times[inside], run.effector[inside], run.desired[inside], twists
            )
            print("\n".join(summary.lines()))
    if not args.no_plots:
        print("plots: " + ", ".join(str(path) for path in _plots(runs, args.output)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
