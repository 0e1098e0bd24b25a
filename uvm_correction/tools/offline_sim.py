"""``offline_sim``: the paper's scenario in one process, with and without correction.

Prints the accuracy table (both CS, both eps definitions, ratios), the vehicle
estimate's own error when the correction reads the estimator, and writes Fig. 5 /
Fig. 6 style plots as PNG. Examples::

    offline_sim --scenario config/paper_scenario.yaml --output results/offline
    offline_sim --no-plots --sensors dvl_ins --seed 2   # a config/sensors preset instead
    offline_sim --scenario config/bravo7_scenario.yaml --no-plots --json results/bravo7.json
    offline_sim --vehicle-bag dive.db3 --pose-topic /odometry/filtered --world-convention ned \
        --body-convention frd --start 30 --duration 20     # the vehicle of a recorded dive

With a recorded vehicle (``--vehicle-bag``, or a scenario's ``vehicle_bag:`` section;
docs/recorded_dive.md) the report adds the vehicle's excursion, velocity and spectrum over the
window, what the bag reading skipped, the stated sensor noise and the first limit of the arm that
binds (the envelope's names, at ``--tolerance``).

``--json FILE`` writes the table's figures as a list of runs, each with ``label``,
``corrected``, ``control_law``, ``eps_max_m``, ``eps_rms_m`` (to P(t)) and, in pose
mode, ``eps_rot_max_rad``. After the table a line per joint gives the largest joint
rate the run asked against the arm's velocity limit.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from uvm_correction.bags.vehicle_bag import with_recording
from uvm_correction.core.arm.description import ArmDescriptionError
from uvm_correction.core.arm.serial_arm import SerialArm
from uvm_correction.core.runners.envelope import CellRunner
from uvm_correction.core.runners.scenario import (
    DEFAULT_BAG_START,
    MeasurementModel,
    Scenario,
    ScenarioError,
    VehicleBagSpec,
    load_scenario,
)
from uvm_correction.core.runners.simulator import RunResult, load_arm, simulate
from uvm_correction.core.runners.world_run import WorldFigures, simulate_on_world
from uvm_correction.core.vehicle.frame_convention import BODY_CONVENTIONS, WORLD_CONVENTIONS
from uvm_correction.core.vehicle.sensor_model import SensorParameterError, load_sensor_preset
from uvm_correction.reporting.accuracy_table import AccuracyRow, format_table
from uvm_correction.reporting.dive import dive_lines, motion_spectrum
from uvm_correction.reporting.plots import (
    plot_deviation_comparison,
    plot_joints,
    plot_run,
    plot_vehicle_estimate,
    plot_vehicle_spectrum,
)

RUNS = (
    ("corrected, feedforward CS", True, "feedforward"),
    ("uncorrected, feedforward CS", False, "feedforward"),
    ("corrected, proportional CS", True, "proportional"),
    ("uncorrected, proportional CS", False, "proportional"),
)
SERVO_RUNS = (
    ("corrected, servo drive", True, "feedforward"),
    ("uncorrected, servo drive", False, "feedforward"),
)
"""A scenario on the engine with the arm's firmware servo: no host CS to compare, two runs."""


def runs_for(scenario: Scenario) -> tuple[tuple[str, bool, str], ...]:
    """The runs of ``scenario``: (label, corrected, control law), corrected first in each pair."""
    world = scenario.world
    if world is not None and world.engine == "mujoco" and world.drive == "servo":
        return SERVO_RUNS
    return RUNS


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="offline_sim", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenario", default=None, help="scenario YAML (default: config/paper_scenario.yaml)"
    )
    parser.add_argument("--output", type=Path, default=Path("results/offline"), help="folder for the plots")
    parser.add_argument("--no-plots", action="store_true", help="print the table only")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--sensors",
        default=None,
        help="a config/sensors preset (name or path) replacing the scenario's measurement section; "
        "the correction reads the vehicle-state estimator",
    )
    parser.add_argument("--seed", type=int, default=None, help="the sensors' seed (default: the scenario's)")
    parser.add_argument("--json", type=Path, default=None, help="also write the runs' figures to this file")
    add_vehicle_bag_arguments(parser)
    parser.add_argument(
        "--tolerance", type=float, default=0.001, help="[m] eps_max the arm must hold for no limit to bind"
    )
    return parser.parse_args(argv)


def add_vehicle_bag_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of a recorded vehicle (``offline_sim`` and ``envelope``)."""
    dive = parser.add_argument_group("a recorded vehicle (instead of the scenario's vehicle_motion)")
    dive.add_argument(
        "--vehicle-bag", type=Path, default=None, help="rosbag2 folder (sqlite3, MCAP) or ROS 1 .bag"
    )
    dive.add_argument(
        "--pose-topic", default=None, help="nav_msgs/Odometry, PoseStamped or PoseWithCovarianceStamped"
    )
    dive.add_argument(
        "--imu-topic", default=None, help="sensor_msgs/Imu for the attitude (default: the pose's)"
    )
    dive.add_argument(
        "--world-convention", choices=WORLD_CONVENTIONS, default=None, help="enu (default) or ned"
    )
    dive.add_argument(
        "--body-convention", choices=BODY_CONVENTIONS, default=None, help="flu (default) or frd"
    )
    dive.add_argument(
        "--start",
        type=float,
        default=None,
        help=f"[s] the program's t = 0 after the bag's first message (default {DEFAULT_BAG_START:g})",
    )
    dive.add_argument(
        "--duration", type=float, default=None, help="[s] the run's length (default: the scenario's)"
    )


def bag_spec_for(args: argparse.Namespace, scenario: Scenario) -> VehicleBagSpec | None:
    """The scenario's ``vehicle_bag`` with the command line's choices applied (None: a motion law)."""
    spec = scenario.vehicle_bag
    given = {
        key: getattr(args, key)
        for key in ("pose_topic", "imu_topic", "world_convention", "body_convention", "start", "duration")
        if getattr(args, key) is not None
    }
    if args.vehicle_bag is not None:
        if spec is None and "pose_topic" not in given:
            raise ScenarioError("--vehicle-bag needs --pose-topic (the topic of the vehicle's pose)")
        base = spec if spec is not None else VehicleBagSpec(args.vehicle_bag, given["pose_topic"])
        return dataclasses.replace(base, bag=args.vehicle_bag, **given)
    if spec is None:
        if given:
            raise ScenarioError(
                f"--{next(iter(given)).replace('_', '-')} needs --vehicle-bag (or a scenario's vehicle_bag)"
            )
        return None
    return dataclasses.replace(spec, **given)


def scenario_for(args: argparse.Namespace) -> Scenario:
    """The scenario file with the command line's sensor choices applied."""
    scenario = load_scenario(args.scenario)
    measurement = scenario.measurement
    try:
        if args.sensors is not None:
            measurement = MeasurementModel.from_sensors(
                load_sensor_preset(args.sensors), preset=str(args.sensors), estimator=True
            )
        if args.seed is not None:
            measurement = dataclasses.replace(measurement, seed=args.seed)
            measurement.sensor_parameters()
    except SensorParameterError as error:
        raise ScenarioError(str(error)) from None
    return scenario_with_bag(scenario.with_changes(measurement=measurement), args)


def scenario_with_bag(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The scenario with the command line's recorded vehicle (``--vehicle-bag`` & co.) read and
    attached (offline_sim, envelope, graph_run)."""
    return with_recording(scenario.with_changes(vehicle_bag=bag_spec_for(args, scenario)))


def estimate_lines(results: dict[str, RunResult]) -> list[str]:
    """The vehicle estimate's error against the truth, per corrected run that used the estimator."""
    lines = []
    for label, result in results.items():
        track = result.vehicle
        if track is None or not np.any(track.position_std):
            continue
        position = float(np.sqrt(np.mean(track.position_error() ** 2)))
        attitude = float(np.sqrt(np.mean(track.attitude_error() ** 2)))
        reported = float(np.sqrt(np.mean(np.sum(track.position_std**2, axis=1))))
        lines.append(
            f"vehicle estimate ({label}): C error RMS {position * 1e3:.3f} mm (max "
            f"{np.max(track.position_error()) * 1e3:.3f}), attitude RMS {attitude * 1e3:.3f} mrad; "
            f"reported position std RMS {reported * 1e3:.3f} mm; {track.rejected} samples gated out, "
            f"{track.replays} re-run"
        )
    return lines


def run_records(results: dict[str, RunResult]) -> list[dict[str, object]]:
    """The ``--json`` list: one record per run (module text)."""
    records: list[dict[str, object]] = []
    for label, result in results.items():
        summary = result.point_summary()
        record: dict[str, object] = {
            "label": label,
            "corrected": result.corrected,
            "control_law": result.control_law,
            "eps_max_m": summary.maximum,
            "eps_rms_m": summary.rms,
        }
        if result.rotation_error is not None:
            record["eps_rot_max_rad"] = float(np.max(result.rotation_error))
        records.append(record)
    return records


def rate_lines(arm: SerialArm, results: dict[str, RunResult]) -> list[str]:
    """Per joint: the largest rate [rad/s] the runs' joint targets ask, against the arm's limit."""
    asked = np.zeros(arm.dof)
    for result in results.values():
        rates = np.abs(np.diff(result.joint_targets, axis=0)) / np.diff(result.times)[:, None]
        asked = np.maximum(asked, np.max(rates, axis=0))
    lines = []
    for name, rate, limit, own in zip(
        arm.joint_names, asked, arm.limits.velocity, arm.urdf_velocity_limits, strict=True
    ):
        text = f"joint {name}: asks up to {rate:.3f} rad/s; velocity limit used {limit:.3g} rad/s"
        if own != limit:
            text += f", the URDF's {own:.3g} rad/s" + (f" ({rate / own:.1f}x)" if 0.0 < own < rate else "")
        lines.append(text)
    return lines


def run_all(args: argparse.Namespace) -> tuple[Scenario, SerialArm, dict[str, RunResult]]:
    scenario = scenario_for(args)
    try:
        arm = load_arm(scenario)
    except ArmDescriptionError as error:
        raise ScenarioError(f"arm: {error}") from None
    for warning in arm.warnings:
        print(f"offline_sim: warning: {warning}", file=sys.stderr)
    results: dict[str, RunResult] = {}
    for label, corrected, law in runs_for(scenario):
        with tqdm(total=100, desc=label, unit="%", disable=args.quiet, leave=False, file=sys.stderr) as bar:

            def advance(done: int, total: int, bar: tqdm = bar) -> None:
                bar.n = round(100 * done / total)
                bar.refresh()

            run = scenario.with_changes(control_law=law)
            if scenario.world is not None and scenario.world.engine == "mujoco":
                results[label], figures = simulate_on_world(run, corrected=corrected, arm=arm)
                print(world_line(label, figures))
                limit_s = scenario.world.station_keeping.saturation_warning
                if figures.thrust_saturated_max > limit_s:
                    print(
                        f"offline_sim: WARN {label}: a thruster stayed at its limit for "
                        f"{figures.thrust_saturated_max:.2f} s (world.station_keeping.saturation_warning "
                        f"{limit_s:g} s): the station keeping cannot hold the set pose",
                        file=sys.stderr,
                    )
            else:
                results[label] = simulate(run, corrected=corrected, arm=arm, progress=advance)
    return scenario, arm, results


def binding_line(scenario: Scenario, tolerance: float) -> str:
    """The first limit of the arm that binds on the scenario's own vehicle (the envelope's names)."""
    try:
        cell = CellRunner(scenario, tolerance).run(1.0, 1.0)
    except ValueError as error:
        raise ScenarioError(f"--tolerance: {error}") from None
    eps = f"corrected eps_max {cell.eps_max_m * 1e3:.3f} mm against {tolerance * 1e3:g} mm"
    if cell.holds:
        return f"  arm limits (envelope): the correction keeps up, none binds ({eps})"
    when = ""
    if cell.first_limit_time_s is not None and cell.binding_limit == cell.first_limit:
        when = f" from t = {cell.first_limit_time_s:.3f} s"
    return f"  arm limits (envelope): binding: {cell.binding_limit}{when} ({eps})"


def world_line(label: str, figures: WorldFigures) -> str:
    """One run's engine figures: FK check, the vehicle's excursion and tilt, thrust saturation, speed."""
    return (
        f"world {label}: engine effector vs FK {figures.fk_gap_max:.2g} m; vehicle excursion "
        f"{figures.vehicle_excursion_max * 1e3:.1f} mm, tilt {figures.vehicle_tilt_max:.4f} rad; "
        f"thrust saturated {figures.thrust_saturated_max:.2f} s at most; "
        f"{figures.real_time_factor:.1f}x real time"
    )


def _plots(results: dict[str, RunResult], labels: list[str], arm: SerialArm, output: Path) -> list[Path]:
    """Fig. 5 and 6 (feedforward CS with and without correction), the comparison of all runs, the
    corrected run's joints and, with an estimator, its vehicle estimate against the truth."""
    best, uncorrected = results[labels[0]], results[labels[1]]
    limits = arm.limits
    written = [
        plot_run(
            best, output / "fig5_corrected.png", title="With correction (feedforward CS): effector and eps(t)"
        ),
        plot_run(
            uncorrected, output / "fig6_uncorrected.png", title="Without correction: effector and eps(t)"
        ),
        plot_deviation_comparison(
            [(label, r.times, r.point_error) for label, r in results.items()],
            output / "deviation_comparison.png",
            title="eps(t) = |Pk - P(t)|, all runs",
        ),
        plot_joints(
            best.times,
            best.joint_positions,
            list(arm.joint_names),
            limits.lower,
            limits.upper,
            limits.velocity,
            output / "joints_corrected.png",
            title="With correction (feedforward CS): joints q(t), q'(t)",
        ),
    ]
    track = best.vehicle
    if track is not None:
        title = "Vehicle position: estimate used by the correction against the truth"
        times = best.times[-len(track.position) :]
        estimate = (track.position, track.true_position, track.attitude_error())
        written.append(plot_vehicle_estimate(times, *estimate, output / "vehicle_estimate.png", title=title))
    return written


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        scenario, arm, results = run_all(args)
        dive = (
            None if scenario.recording is None else dive_lines(scenario.recording, (0.0, scenario.duration))
        )
        if dive is not None:
            dive.append(binding_line(scenario, args.tolerance))
    except ScenarioError as error:
        print(f"offline_sim: {error}", file=sys.stderr)
        return 2
    rows = [
        AccuracyRow(
            label,
            r.point_summary(),
            r.path_summary(),
            None if r.rotation_error is None else float(np.max(r.rotation_error)),
        )
        for label, r in results.items()
    ]
    labels = list(results)
    print(format_table(rows, [(labels[i + 1], labels[i]) for i in range(0, len(labels), 2)]))
    print("\n" + "\n".join(rate_lines(arm, results)))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(run_records(results), indent=2) + "\n", encoding="utf-8")
        print(f"figures: {args.json}")
    estimates = estimate_lines(results)
    if estimates:
        print("\n" + "\n".join(estimates))
    if dive is not None:
        print("\n" + "\n".join(dive))
    simulated = sum(float(r.times[-1] - r.times[0]) for r in results.values())
    wall = sum(r.wall_time for r in results.values())
    print(f"\nsimulated {simulated:.1f} s in {wall:.2f} s wall ({simulated / wall:.0f}x real time)")
    if not args.no_plots:
        written = _plots(results, labels, arm, args.output)
        if scenario.recording is not None:
            spectrum = motion_spectrum(scenario.recording, (0.0, scenario.duration))
            title = "The recorded vehicle's motion: where its energy is"
            path = args.output / "vehicle_spectrum.png"
            written.append(
                plot_vehicle_spectrum(
                    spectrum.frequency, spectrum.position, spectrum.attitude, path, title=title
                )
            )
        print("plots: " + ", ".join(str(p) for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
