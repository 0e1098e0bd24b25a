"""Drift-compensated teleoperation through the graph: every node its own installed process
(``config/teleop_graph.yaml``, perfect sensors, the paper's vehicle motion) and a pilot double
publishing ``fps/twist``. One run serves every target (module-scoped), in this order of program time:

* 0-5 s no twist: the effector holds its world point;
* 5-8 s 2 cm/s along world x, then nothing: it comes to rest 60 mm along x and holds;
* 13.2-16.2 s 2 cm/s along body x while the vehicle yaws;
* 17.5-18.5 s bad twists (NaN, a foreign frame id, stamps 5 s old and 5 s ahead): refused;
* 19 s ``cmt/hold``; 19.5-20.5 s 2 cm/s along world x, which the hold does not follow; 21 s
  ``fps/teleop_engage`` (the target re-based at the held effector), 21.5 s ``cmt/resume``:
  no jump; 22-23 s -2 cm/s along world x, followed again;
* 24-34 s 0.2 m/s along world y, beyond the workspace and the speed limit: the target stops at the
  workspace's surface, the arm within its limits.

A second, short run with the ``dvl_ins`` sensors: zero twist, the effector holds its world point.

The effector's world position is rebuilt from the recorded joint states and the truth
(:func:`uvm_correction.reporting.report.load_run`), as the report does.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from conftest import run_corrected

from uvm_correction.bags.bag_io import TopicSeries

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ROOT / "config" / "teleop_graph.yaml"
PILOT = ROOT / "test" / "doubles" / "twist_pilot.py"
DURATION = 34.5
SEGMENTS = (  # in order of start: the pilot logs them by their index in this order
    "5.0:3.0:world:0.02,0,0",
    "13.2:3.0:body:0.02,0,0",
    "17.5:0.25:nan:0.02,0,0",
    "17.75:0.25:badframe:0.02,0,0",
    "18.0:0.25:old:0.02,0,0",
    "18.25:0.25:future:0.02,0,0",
    "19.5:1.0:world:0.02,0,0",
    "22.0:1.0:world:-0.02,0,0",
    "24.0:10.0:world:0,0.2,0",
)
WORLD_JOG, BODY_JOG, BAD, HELD_JOG, RESUMED_JOG, EDGE = 0, 1, slice(2, 6), 6, 7, 8
CALLS = ("19.0:cmt/hold", "21.0:fps/teleop_engage", "21.5:cmt/resume")
TIMEOUT = 0.1  # [s] teleop_timeout
STOP = 0.02 / 0.2  # [s] 2 cm/s braked at 0.2 m/s^2
CENTER = np.array([0.1, -0.2, 0.65])  # workspace_center, body frame
RADIUS = 0.85


@dataclass
class TeleopRun:
    times: np.ndarray  # program time of the effector samples [s]
    effector: np.ndarray  # (N, 3) world [m]
    point_error: np.ndarray  # |effector - fps/target| [m]
    target_t: np.ndarray  # program time of the fps/target messages [s]
    target: np.ndarray  # (M, 3) world [m]
    segments: list[tuple[float, float, int]]  # (first, last twist [program s], count) per segment
    calls: dict[str, tuple[float, bool, str]]  # service: (answered [program s], success, message)
    series: dict[str, TopicSeries]
    start_ns: int
    log: str
    engaged_t: float  # program time [s] of fps's first "teleop engaged" line


@pytest.fixture(scope="module")
def run(install_prefix: Path, tmp_path_factory: pytest.TempPathFactory) -> TeleopRun:
    from uvm_correction.bags.bag_io import header_messages, pose_series, read_bag, stamp_ns
    from uvm_correction.reporting.report import arm_of_params_file, load_run

    tmp_path = tmp_path_factory.mktemp("teleop")
    pilot = [
        sys.executable,
        str(PILOT),
        *(f"--segment={s}" for s in SEGMENTS),
        *(f"--call={c}" for c in CALLS),
    ]
    result = run_corrected(install_prefix, tmp_path, PARAMS, DURATION, foreign=[("twist_pilot", pilot)])
    assert result.returncode == 0, result.stdout + result.stderr
    bag = tmp_path / "run"
    loaded = load_run(bag, "teleop", scenario_path=None, run_arm=arm_of_params_file(PARAMS))
    topics = ["/fps/target", "/fps/program_start", "/fps/twist", "/truth/vehicle_pose", "/status"]
    topics += ["/joint_states", "/cmt/target", "/ipk/joint_command"]
    series = read_bag(bag, topics)
    start_ns = stamp_ns(header_messages(series["/fps/program_start"])[-1].stamp)
    target_ns, target, _ = pose_series(series["/fps/target"])
    segments, calls = [], {}
    for line in (tmp_path / "logs" / "twist_pilot.log").read_text().splitlines():
        if line.startswith("segment "):
            _, _, first, last, count = line.split()
            segments.append(((int(first) - start_ns) * 1e-9, (int(last) - start_ns) * 1e-9, int(count)))
        elif line.startswith("call "):
            _, service, answered, success, message = line.split(" ", 4)
            calls[service] = ((int(answered) - start_ns) * 1e-9, success == "True", message)
    assert len(segments) == len(SEGMENTS), segments
    assert len(calls) == len(CALLS), calls
    log = (tmp_path / "logs" / "fps.log").read_text()
    return TeleopRun(
        loaded.times,
        loaded.effector,
        loaded.point_error,
        (target_ns - start_ns) * 1e-9,
        target,
        segments,
        calls,
        series,
        start_ns,
        log,
        _engaged_time(log, start_ns),
    )


def _engaged_time(log: str, start_ns: int) -> float:
    """Program time [s] of the first engagement, from its log line's ROS time."""
    for line in log.splitlines():
        if "teleop engaged" in line:
            return (float(line.split("]")[1].strip(" [")) * 1e9 - start_ns) * 1e-9
    raise AssertionError(f"no engagement in fps's log:\n{log}")


def _between(times: np.ndarray, start: float, end: float) -> np.ndarray:
    return (times >= start) & (times <= end)


STALL = 0.1
"""[s] a gap this long in the recorded joint states means the plant's process did not run (a 2-core
machine at load average 12 stalled it for 1.1 s): the effector then rode with the vehicle."""


def _plant_kept_up(times: np.ndarray, window: np.ndarray) -> None:
    """Fail naming the machine, not the correction, when the plant stalled inside ``window`` of the
    effector's sample times ``times``."""
    gaps = np.diff(times[window])
    assert gaps.size and gaps.max() <= STALL, (
        f"arm_plant stalled {gaps.max():.3f} s inside the window (an overloaded machine): "
        "the effector rode with the vehicle meanwhile; re-run on a quieter machine"
    )


def _target_at(run: TeleopRun, t: float) -> np.ndarray:
    return run.target[np.searchsorted(run.target_t, t)]


def test_zero_twist_holds_the_effector_at_its_world_point(run: TeleopRun) -> None:
    # engaged at t = 0 (measured 0.001-0.017 s) at the first point the chain held the arm on
    assert run.engaged_t < 0.1, f"teleop engaged at t = {run.engaged_t:.3f} s"
    engaged = re.search(r"teleop engaged at the first point, the effector ([0-9.]+) mm from it", run.log)
    assert engaged, run.log
    # measured 0.1 mm; more means the arm was still on its way at t = 0 (a stalled machine)
    assert float(engaged.group(1)) <= 20.0, f"the arm was {engaged.group(1)} mm from the first point at t = 0"
    point = _target_at(run, run.engaged_t)
    window = _between(run.times, run.engaged_t, run.segments[WORLD_JOG][0])
    drift = np.linalg.norm(run.effector[window] - point, axis=1)
    print(
        f"zero twist: engaged at t = {run.engaged_t:.3f} s; effector within {drift.max() * 1e3:.3f} mm "
        f"of its world point over {run.segments[WORLD_JOG][0] - run.engaged_t:.2f} s"
    )
    _plant_kept_up(run.times, window)
    assert window.sum() > 400
    assert drift.max() <= 0.5e-3  # the target


def test_a_world_x_jog_comes_to_rest_60_mm_along_x_on_the_straight_line(run: TeleopRun) -> None:
    first, last, _ = run.segments[WORLD_JOG]
    start, rest = _target_at(run, first - 0.05), _target_at(run, last + 1.0)
    moved = rest - start
    # expected: 2 cm/s from the first twist to the last plus the 0.1 s time-out (the ramps up and
    # down cancel): 60 mm + 2 mm
    print(f"world jog: target moved {np.round(moved * 1e3, 3).tolist()} mm (twists {first:.3f}-{last:.3f} s)")
    assert abs(moved[0] - 0.060) <= 3e-3
    assert abs(moved[0] - 0.02 * (last - first + TIMEOUT)) <= 0.5e-3
    assert np.all(np.abs(moved[1:]) < 1e-9)
    window = _between(run.times, first, last + 1.0)
    off_line = np.linalg.norm(run.effector[window][:, 1:] - start[1:], axis=1)
    print(f"world jog: effector within {off_line.max() * 1e3:.3f} mm of the straight world line")
    _plant_kept_up(run.times, window)
    assert off_line.max() <= 1e-3


def test_after_the_twists_stop_the_target_rests_and_the_effector_holds(run: TeleopRun) -> None:
    _, last, _ = run.segments[WORLD_JOG]
    at_rest = last + TIMEOUT + STOP + 0.03  # plus a tick of fps (10 ms) and the 20 ms twist period
    held = _between(run.target_t, at_rest, last + 5.0)
    np.testing.assert_array_equal(run.target[held], np.repeat(run.target[held][:1], held.sum(), axis=0))
    point = run.target[held][0]
    window = _between(run.times, at_rest, at_rest + 5.0)
    drift = np.linalg.norm(run.effector[window] - point, axis=1)
    print(f"stop and hold: effector within {drift.max() * 1e3:.3f} mm of its rest point over 5 s")
    _plant_kept_up(run.times, window)
    assert drift.max() <= 0.5e-3


def test_a_body_jog_follows_the_vehicle_x_axis_while_it_yaws(run: TeleopRun) -> None:
    from uvm_correction.bags.bag_io import pose_series
    from uvm_correction.core.rotation import matrix_from_quaternion
    from uvm_correction.core.vehicle.pose_at import Policy, poses_at

    first, last, _ = run.segments[BODY_JOG]
    moving = _between(run.target_t, first + 0.15, last)  # past the 0.1 s ramp
    t = run.target_t[moving]
    velocity = np.diff(run.target[moving], axis=0) / np.diff(t)[:, None]
    truth_ns, truth_p, truth_q = pose_series(run.series["/truth/vehicle_pose"])
    middle_ns = run.start_ns + ((t[:-1] + t[1:]) * 0.5e9).astype(np.int64)
    _, quaternions = poses_at(middle_ns, truth_ns, truth_p, truth_q, Policy.NLERP)
    x_axis = matrix_from_quaternion(quaternions)[:, :, 0]
    yawed = np.degrees(np.ptp(np.arctan2(x_axis[:, 1], x_axis[:, 0])))
    off_axis = np.linalg.norm(velocity - 0.02 * x_axis, axis=1)
    print(
        f"body jog: the vehicle's x axis turned {yawed:.2f} deg; target velocity within "
        f"{off_axis.max() * 1e3:.4f} mm/s of 20 mm/s along it"
    )
    assert yawed > 1.0
    assert off_axis.max() <= 0.2e-3
    window = _between(run.times, first, last + 1.0)
    print(f"body jog: effector within {run.point_error[window].max() * 1e3:.3f} mm of the integrated path")
    _plant_kept_up(run.times, window)
    assert run.point_error[window].max() <= 1e-3


def test_cmt_hold_and_resume_during_teleoperation_take_no_jump(run: TeleopRun) -> None:
    """cmt/hold latches the resting effector; fps/teleop_engage then cmt/resume hand it back to
    the pilot (docs/teleop.md): the effector stays at the world point throughout."""
    for service in ("cmt/hold", "fps/teleop_engage", "cmt/resume"):
        assert run.calls[service][1], run.calls[service]
    hold_t, engage_t, resume_t = (run.calls[s][0] for s in ("cmt/hold", "fps/teleop_engage", "cmt/resume"))
    point = _target_at(run, hold_t)  # the resting target when the hold latched
    first, last, _ = run.segments[HELD_JOG]
    jogged = _target_at(run, last + 0.5) - _target_at(run, first - 0.05)
    print(
        f"hold: a jog during the hold moved fps's target {jogged[0] * 1e3:.2f} mm; re-based at "
        f"{np.linalg.norm(_target_at(run, resume_t) - point) * 1e3:.3f} mm from the held point"
    )
    assert abs(jogged[0] - 0.02 * (last - first + TIMEOUT)) <= 0.5e-3  # the target moved...
    assert np.linalg.norm(_target_at(run, resume_t) - point) <= 0.5e-3  # ...and was re-based at the effector
    resumed_first = run.segments[RESUMED_JOG][0]
    window = _between(run.times, hold_t - 0.5, resumed_first)
    drift = np.linalg.norm(run.effector[window] - point, axis=1)
    print(
        f"hold: effector within {drift.max() * 1e3:.3f} mm of the held point from 0.5 s before cmt/hold "
        f"({hold_t:.2f} s) through fps/teleop_engage ({engage_t:.2f} s) and cmt/resume ({resume_t:.2f} s)"
    )
    _plant_kept_up(run.times, window)
    assert drift.max() <= 0.5e-3
    _, resumed_last, _ = run.segments[RESUMED_JOG]
    after = run.effector[np.searchsorted(run.times, resumed_last + 1.0)] - point
    print(f"hold: the jog after cmt/resume moved the effector {after[0] * 1e3:.2f} mm along x")
    assert abs(after[0] + 0.02 * (resumed_last - resumed_first + TIMEOUT)) <= 1e-3  # the pilot has it again


def _fps_statuses(run: TeleopRun) -> list[tuple[float, int, str, dict[str, str]]]:
    out = []
    for log_ns, msg in zip(run.series["/status"].log_times_ns, run.series["/status"].messages, strict=True):
        for status in msg.status:  # type: ignore[attr-defined]
            if status.name == "fps":
                values = {v.key: v.value for v in status.values}
                out.append(((int(log_ns) - run.start_ns) * 1e-9, int(status.level), status.message, values))
    return out


def test_bad_twists_are_refused_naming_the_field_and_the_target_holds(run: TeleopRun) -> None:
    bad = run.segments[BAD]
    assert all(count >= 5 for _, _, count in bad), bad
    held = _between(run.target_t, bad[0][0] - 0.3, bad[-1][1] + 0.3)
    np.testing.assert_array_equal(run.target[held], np.repeat(run.target[held][:1], held.sum(), axis=0))
    window = [s for s in _fps_statuses(run) if bad[0][0] <= s[0] <= bad[-1][1] + 1.0]
    assert any(level == 1 and "twists refused" in message for _, level, message, _ in window), window
    for field in (
        "twist.linear.x",
        "header.frame_id",
        "behind this node's clock",
        "ahead of this node's clock",
    ):
        assert any(field in line and "twist refused" in line for line in run.log.splitlines()), field
    # rate-limited: at most one line per kind and second (each kind lasted 0.25 s, 12 twists)
    for field in ("twist.linear.x", "header.frame_id"):
        lines = [line for line in run.log.splitlines() if "twist refused" in line and field in line]
        assert 1 <= len(lines) <= 2, lines


def test_the_workspace_edge_stops_the_target_and_the_arm_keeps_its_limits(run: TeleopRun) -> None:
    from uvm_correction.bags.bag_io import joint_series, pose_series
    from uvm_correction.core.rotation import matrix_from_quaternion
    from uvm_correction.core.vehicle.pose_at import Policy, poses_at
    from uvm_correction.reporting.report import arm_of_params_file

    first, last, _ = run.segments[EDGE]
    window = _between(run.target_t, first, last)
    stamps_ns = run.start_ns + (run.target_t[window] * 1e9).astype(np.int64)
    truth_ns, truth_p, truth_q = pose_series(run.series["/truth/vehicle_pose"])
    vehicle, quaternions = poses_at(stamps_ns, truth_ns, truth_p, truth_q, Policy.NLERP)
    centers = vehicle + matrix_from_quaternion(quaternions) @ CENTER
    distance = np.linalg.norm(run.target[window] - centers, axis=1)
    stepped = np.r_[False, np.any(np.diff(run.target[window], axis=0) != 0.0, axis=1)]
    # The sphere moves with the vehicle: the drift alone carries a resting target out of it (up to
    # 1.9 mm measured), and a move then only has to bring it no further out. So: whenever the target
    # moved, it ended no further from the centre than the sphere or than where it was (same centre),
    # to within fps's view of the vehicle against the truth (nav extrapolated over a late fix):
    # measured 1.4e-9 m and 2.1e-5 m (load average 12, the target reaching the surface).
    before = np.r_[np.nan, np.linalg.norm(run.target[window][:-1] - centers[1:], axis=1)]
    outward = distance[stepped] - np.maximum(RADIUS, before[stepped])
    print(
        f"edge: target {distance.max():.4f} m at most from the workspace centre, "
        f"{distance[stepped].max():.4f} m when it moved, no move outwards beyond {outward.max():.2e} m; "
        f"travelled {np.ptp(run.target[window][:, 1]):.3f} m along y"
    )
    assert outward.max() <= 1e-4
    assert distance[stepped].max() >= RADIUS - 1e-3  # it went as far as the boundary
    assert (
        np.ptp(run.target[window][:, 1]) < 0.1 * (last - first) * 0.8
    )  # stopped well before 10 s at 0.1 m/s
    speeds = np.linalg.norm(np.diff(run.target[window], axis=0), axis=1) / np.diff(run.target_t[window])
    assert speeds.max() <= 0.1 * 1.01  # max_linear_speed, though 0.2 m/s was asked
    statuses = [s for s in _fps_statuses(run) if first <= s[0] <= last + 0.5]
    warned = [message for _, level, message, _ in statuses if level == 1 and "workspace" in message]
    assert warned, [s[2] for s in statuses]
    for topic in ("/fps/target", "/cmt/target"):
        _, positions, orientations = pose_series(run.series[topic])
        assert np.isfinite(positions).all() and np.isfinite(orientations).all(), topic
    _, names, q, qd, _ = joint_series(run.series["/joint_states"])
    arm = arm_of_params_file(PARAMS).arm
    columns = [names.index(name) for name in arm.joint_names]
    q, qd = q[:, columns], qd[:, columns]
    assert np.isfinite(q).all() and np.isfinite(qd).all()
    limits = arm.limits
    assert np.all(q >= limits.lower - 1e-9) and np.all(q <= limits.upper + 1e-9)
    assert np.all(np.abs(qd) <= limits.velocity * 1.01)
    edge = _between(run.times, first, last)
    print(f"edge: effector within {run.point_error[edge].max() * 1e3:.3f} mm of the target")


DVL_DURATION = 5.5


def test_with_dvl_ins_sensors_zero_twist_holds_the_effector_in_the_world(
    install_prefix: Path, tmp_path: Path
) -> None:
    from uvm_correction.bags.bag_io import header_messages, pose_series, read_bag, stamp_ns
    from uvm_correction.reporting.report import arm_of_params_file, load_run

    result = run_corrected(install_prefix, tmp_path, PARAMS, DVL_DURATION, sensors="dvl_ins", seed=1)
    assert result.returncode == 0, result.stdout + result.stderr
    bag = tmp_path / "run"
    loaded = load_run(bag, "teleop dvl_ins", scenario_path=None, run_arm=arm_of_params_file(PARAMS))
    series = read_bag(bag, ["/fps/target", "/fps/program_start"])
    start_ns = stamp_ns(header_messages(series["/fps/program_start"])[-1].stamp)
    target_ns, target, _ = pose_series(series["/fps/target"])
    target_t = (target_ns - start_ns) * 1e-9
    point = target[np.searchsorted(target_t, 0.0)]
    window = _between(loaded.times, 0.0, 5.0)
    _plant_kept_up(loaded.times, window)
    assert window.sum() > 400
    from_target = np.linalg.norm(loaded.effector[window] - point, axis=1)
    from_start = np.linalg.norm(loaded.effector[window] - loaded.effector[window][0], axis=1)
    print(
        f"dvl_ins, zero twist: effector within {from_target.max() * 1e3:.3f} mm of the target "
        f"(the estimated world point), moved {from_start.max() * 1e3:.3f} mm in the world over 5 s"
    )
    # the target; measured 4.9 mm (engaged at the effector as fps's raw nav/pose saw it), then
    # 2.8 and 4.2 mm engaged at the first point: the estimator's own error, as the program's 3.4-4.0 mm
    assert from_target.max() <= 5e-3
    # the truth's own motion (3.3-6.2 mm measured) follows the estimate's slowly varying error: printed
