"""The compensability envelope: over which vehicle motions does the correction hold, and what breaks first.

A cell is one vehicle motion: the scenario's own (or a random sea state,
:func:`jonswap_motion`) with every term's amplitude multiplied by ``amplitude_scale``
and every angular frequency by ``frequency_scale`` (offsets and phases kept, position
and attitude alike). Each cell is the scenario's corrected, feedforward run of the
offline simulator (``core/runners/simulator.py``: same inputs, IK, reference estimator, control
law and exact actuator step), with what the simulator leaves out for speed or because
it never binds on the paper's case:

* the joints' drive limits of the plant (``core/drives/plant.py``): the control law's voltage
  clipped to the supply (``voltage``), then to the window in which the motor's steady
  speed ``k u`` stays within the velocity limit (``velocity``) and its acceleration
  ``(k u - q') / T1`` within the acceleration limit (``acceleration``); a joint beyond
  a position limit stops on it. Within the limits the arithmetic is the simulator's
  to the bit, so a cell where nothing binds gives ``offline_sim``'s eps;
* targets the IK cannot reach (``workspace``: outside the reach or no branch within the
  joint ranges; the arm is sent to the reachable configuration nearest the target, as
  ``ipk`` does) and the waist axis of the closed form (``singularity``); a velocity or
  acceleration limit that binds where the position Jacobian at the joint target is
  near singular (smallest over largest singular value below :data:`SINGULAR_RATIO`) is
  reported as ``singularity`` too, since that is why the rates blew up;
* no joint torques and no distance to the path curve (eps is to P(t)).

Per cell: eps_max and eps_rms of ``|Pk - P(t)|`` over [0, duration], ``holds`` when
eps_max <= ``tolerance``, and the binding limit. Rule: in a cell that does not hold,
the first limit in time that acted from t = 0 on (IK limits count from the start of the
lead-in, when the arm already holds the first point on the moving vehicle); failing that, the
first drive limit of the lead-in (there the arm starts from rest while the vehicle already
moves, a start the simulator makes: most cells see a limit act in its first milliseconds, so
these count only when nothing acts later); ``none`` in a cell that holds (the first limit
that acted there, if any, is in ``first_limit``). A cell that does not hold
with no limit acting names the larger error of the two left: ``estimator`` (the pose the
correction used, as the body-frame target it moves: ``|R_est^T (P - Pc_est) - R^T (P - Pc)|``)
or ``tracking`` (the arm behind its target). Limit names: ``workspace``, ``singularity``,
``velocity:<joint>``, ``acceleration:<joint>``, ``voltage:<joint>``.

Cells are independent and deterministic: a :class:`CellRunner` is built once per
process (arm, path and controller), and the same cell gives the same bits whichever
process or machine runs it (serial, :func:`sweep` with a process pool, or Dask).
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import math
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from uvm_correction.core.arm.closed_form import WAIST_AXIS_TOLERANCE, ArmModel
from uvm_correction.core.arm.dynamics import WaterProperties
from uvm_correction.core.arm.serial_arm import SerialArm, UnreachableTargetError, extrapolated_guess
from uvm_correction.core.correction.law import weighted_series
from uvm_correction.core.correction.transform import correct, uncorrect
from uvm_correction.core.drives.actuator import DiscreteActuator
from uvm_correction.core.drives.control import FeedforwardControl, ReferenceEstimator
from uvm_correction.core.rotation import matrix_from_quaternion
from uvm_correction.core.runners.metrics import point_deviation, summarize
from uvm_correction.core.runners.scenario import Scenario, ScenarioError
from uvm_correction.core.runners.simulator import (
    LEAD_IN,
    WARM_UP,
    JointLoop,
    checked_motion,
    joint_loop,
    load_arm,
    make_controller,
    measured_vehicle,
    navigation_streams,
    per_joint,
)
from uvm_correction.core.vehicle.estimator import EstimatorConfig, VehicleEstimator
from uvm_correction.core.vehicle.motion import AXES, SineSeries, SineTerm, VehicleMotion
from uvm_correction.core.vehicle.recorded import RecordedMotion
from uvm_correction.core.vehicle.sensor_model import NS_PER_S

FloatArray = NDArray[np.float64]

SINGULAR_RATIO = 0.05
"""Smallest over largest singular value of the position Jacobian below which a rate limit that
binds is put down to a singularity (about 2 cm from the paper arm's waist axis)."""

REACH_LOOKAHEAD = 0.25
"""[s] a drive limit that binds this soon before the IK loses the target (``workspace`` or
``singularity``) is put down to that: approaching the reach's boundary, the elbow's rate grows
without bound before the target leaves the shell."""

ENGINES = ("local", "dask")

_KIND_ORDER = {"workspace": 0, "singularity": 1, "velocity": 2, "acceleration": 3, "voltage": 4}


# --------------------------------------------------------------------------------------------
# Vehicle motions.
# --------------------------------------------------------------------------------------------


def scaled_motion(
    motion: VehicleMotion | RecordedMotion, amplitude_scale: float, frequency_scale: float
) -> VehicleMotion | RecordedMotion:
    """``motion`` with every term's amplitude times ``amplitude_scale``, angular frequency times
    ``frequency_scale`` (offsets and phases kept). Scales of 1 return ``motion`` itself; a recorded
    motion has no terms to scale and takes only those."""
    for name, value in (("amplitude_scale", amplitude_scale), ("frequency_scale", frequency_scale)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    if amplitude_scale == 1.0 and frequency_scale == 1.0:
        return motion
    if isinstance(motion, RecordedMotion):
        raise ValueError("a recorded vehicle motion is taken as it is: amplitude and frequency scale 1 only")
    series = {
        axis: SineSeries(
            s.offset,
            tuple(
                SineTerm(t.amplitude * amplitude_scale, t.angular_frequency * frequency_scale, t.phase)
                for t in s.terms
            ),
        )
        for axis, s in zip(AXES, motion.series(), strict=True)
    }
    return VehicleMotion(**series)


def jonswap_spectrum(omega: FloatArray, peak_period: float, gamma: float = 3.3) -> FloatArray:
    """The JONSWAP shape ``w^-5 exp(-1.25 (wp/w)^4) gamma^r`` at ``omega`` [rad/s] (not normalised)."""
    wp = 2.0 * math.pi / peak_period
    sigma = np.where(omega <= wp, 0.07, 0.09)
    r = np.exp(-((omega - wp) ** 2) / (2.0 * sigma**2 * wp**2))
    return np.asarray(omega**-5.0 * np.exp(-1.25 * (wp / omega) ** 4) * gamma**r)


def jonswap_motion(
    significant_motion: float,
    significant_angle: float,
    peak_period: float,
    *,
    gamma: float = 3.3,
    components: int = 24,
    seed: int = 1,
) -> VehicleMotion:
    """A random drift with a JONSWAP-shaped spectrum on each of the six axes.

    ``significant_motion`` [m] is ``4 sqrt(m0)`` of each position axis (as a significant wave
    height: about the largest crest-to-trough excursion in a few minutes), ``significant_angle``
    [rad] the same for each attitude angle; ``peak_period`` [s] the spectrum's peak. Each axis is
    ``components`` sines at equally spaced frequencies over [0.5, 3] times the peak frequency,
    amplitudes ``sqrt(2 S(w) dw)``, phases drawn from ``seed`` (each axis its own). The paper's
    motion is about 0.11-0.14 m and 0.11-0.17 rad significant, peak period 2.5-4 s.
    """
    for name, value in (("significant_motion", significant_motion), ("significant_angle", significant_angle)):
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    if not (math.isfinite(peak_period) and peak_period > 0.0):
        raise ValueError(f"peak_period must be a finite number > 0 [s], got {peak_period!r}")
    if not (math.isfinite(gamma) and gamma >= 1.0):
        raise ValueError(f"gamma must be a finite number >= 1, got {gamma!r}")
    if components < 1:
        raise ValueError(f"components must be >= 1, got {components!r}")
    wp = 2.0 * math.pi / peak_period
    omega = np.linspace(0.5 * wp, 3.0 * wp, components)
    step = omega[1] - omega[0] if components > 1 else wp
    shape = jonswap_spectrum(omega, peak_period, gamma)
    unit = np.sqrt(2.0 * shape * step)
    unit /= math.sqrt(float(np.sum(unit**2)) / 2.0)  # m0 = sum(a^2) / 2 = 1
    rng = np.random.default_rng(seed)
    series = {}
    for axis in AXES:
        significant = significant_motion if axis in ("x", "y", "z") else significant_angle
        amplitudes = unit * significant / 4.0
        phases = rng.uniform(0.0, 2.0 * math.pi, components)
        series[axis] = SineSeries(
            0.0,
            tuple(
                SineTerm(float(a), float(w), float(p))
                for a, w, p in zip(amplitudes, omega, phases, strict=True)
            ),
        )
    return VehicleMotion(**series)


# --------------------------------------------------------------------------------------------
# One cell.
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CellResult:
    """One cell of the envelope (module text)."""

    amplitude_scale: float
    frequency_scale: float
    eps_max_m: float
    eps_rms_m: float
    holds: bool
    binding_limit: str
    first_limit: str  # the first limit that acted ("none" if none), whether the cell holds or not
    first_limit_time_s: float | None
    limits: dict[str, float] = field(
        default_factory=dict
    )  # every limit that acted from t = 0: its first time [s]
    lead_in_limits: dict[str, float] = field(default_factory=dict)  # drive limits that acted in the lead-in
    estimate_error_max_m: float = 0.0  # max over [0, duration] of the target error the pose estimate made
    tracking_error_max_m: float = 0.0  # max over [0, duration] of |DK(q) - P*|

    def record(self) -> dict[str, Any]:
        """The JSON object of the cell."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class _Events:
    """First tick at which each limit acted (name -> tick index)."""

    ticks: dict[str, int]

    def first(self) -> tuple[str, int] | None:
        if not self.ticks:
            return None
        return min(
            self.ticks.items(), key=lambda item: (item[1], _KIND_ORDER[item[0].split(":")[0]], item[0])
        )


class CellRunner:
    """Runs cells of one scenario; built once per process (arm, path, controller, constants)."""

    def __init__(self, scenario: Scenario, tolerance: float) -> None:
        if not (math.isfinite(tolerance) and tolerance > 0.0):
            raise ValueError(f"tolerance must be a finite number > 0 [m], got {tolerance!r}")
        scenario = scenario.with_changes(control_law="feedforward")
        self.scenario = scenario
        self.tolerance = float(tolerance)
        self.arm: SerialArm = load_arm(scenario)
        period = scenario.control_period
        lead_ticks, run_ticks = round(LEAD_IN / period), round(scenario.duration / period)
        self.times = np.arange(-lead_ticks, run_ticks + 1) * period
        self.ticks_ns = np.round(self.times * NS_PER_S).astype(np.int64)
        self.keep = self.times >= 0.0
        self.start_tick = lead_ticks
        self.program = scenario.trajectory().sample_by_arc_length(self.times).position
        self.actuators = scenario.joint_actuators(self.arm.dof)
        self.plant = DiscreteActuator(self.actuators, period, joints=self.arm.dof)
        controller = make_controller(scenario, self.actuators)
        assert isinstance(controller, FeedforwardControl)
        self.controller = controller
        self.target_rotation = scenario.target_rotation() if self.arm.target_mode == "pose" else None
        self.window = (0.0, float(self.times[-1]))

    # ------------------------------------------------------------------ the run

    def run(self, amplitude_scale: float, frequency_scale: float) -> CellResult:
        """The cell of the scenario's motion scaled by ``amplitude_scale`` and ``frequency_scale``."""
        motion = scaled_motion(checked_motion(self.scenario), amplitude_scale, frequency_scale)
        scenario = self.scenario.with_changes(vehicle_motion=motion)
        truth = motion.sample(self.times)
        true_rotation = truth.rotation()
        _, rotation, target_body = self._measured(scenario)
        rotations = None
        if self.target_rotation is not None:
            rotations = np.einsum("nji,jk->nik", rotation, self.target_rotation)
        joint_targets, ik_events = self._joint_targets(target_body, rotations)
        reference = ReferenceEstimator(joints=self.arm.dof).reference_series(self.times, joint_targets)
        positions, drive_events, lead_events = self._track(reference, joint_targets[0])
        events = {**self._singular(drive_events, joint_targets), **ik_events}
        lead_in = self._singular(lead_events, joint_targets)
        keep = self.keep
        tool_body = self.arm.forward_many(positions[keep])
        effector = uncorrect(tool_body, truth.position[keep], true_rotation[keep])
        times = self.times[keep]
        summary = summarize(times, point_deviation(effector, self.program[keep]), self.window)
        true_target = correct(self.program[keep], truth.position[keep], true_rotation[keep])
        estimate_error = float(np.max(point_deviation(target_body[keep], true_target)))
        tracking_error = float(np.max(point_deviation(tool_body, target_body[keep])))
        holds = summary.maximum <= self.tolerance
        first = _Events(self._attributed(events)).first() or _Events(lead_in).first()
        first_name = "none" if first is None else first[0]
        if holds:
            binding = "none"
        elif first is not None:
            binding = first_name
        else:
            binding = "estimator" if estimate_error >= tracking_error else "tracking"
        return CellResult(
            amplitude_scale=float(amplitude_scale),
            frequency_scale=float(frequency_scale),
            eps_max_m=summary.maximum,
            eps_rms_m=summary.rms,
            holds=holds,
            binding_limit=binding,
            first_limit=first_name,
            first_limit_time_s=None if first is None else float(self.times[first[1]]),
            limits={
                name: float(self.times[tick]) for name, tick in sorted(events.items(), key=lambda i: i[1])
            },
            lead_in_limits={
                name: float(self.times[tick]) for name, tick in sorted(lead_in.items(), key=lambda i: i[1])
            },
            estimate_error_max_m=estimate_error,
            tracking_error_max_m=tracking_error,
        )

    def _measured(self, scenario: Scenario) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(Pc, R, P*) the correction used at each tick: the estimator's output with the correction
        law's weight (as offline_sim), or the direct path (unweighted)."""
        measurement = scenario.measurement
        if not measurement.estimator:
            position, rotation = measured_vehicle(scenario, self.times)
            return position, rotation, correct(self.program, position, rotation)
        gravity = WaterProperties().gravity
        params = measurement.sensor_parameters()
        streams = navigation_streams(scenario, self.times[0] - WARM_UP, self.times[-1], gravity)
        changes = {} if measurement.blend_time is None else {"blend_time": measurement.blend_time}
        estimator = VehicleEstimator(EstimatorConfig.for_sensors(params, gravity=gravity, **changes))
        position, quaternion, position_std, attitude_std = estimator.state_series(
            streams.deliveries(), self.ticks_ns
        )
        rotation = matrix_from_quaternion(quaternion)
        target_body, _ = weighted_series(
            self.ticks_ns, self.program, position, rotation, position_std, attitude_std
        )
        return position, rotation, target_body

    def _joint_targets(
        self, target_body: FloatArray, rotations: FloatArray | None
    ) -> tuple[FloatArray, dict[str, int]]:
        """q* per tick and the IK's events: the simulator's IK, or, where it cannot reach, the
        nearest reachable configuration from there on (``workspace`` / ``singularity``)."""
        arm = self.arm
        try:
            return arm.inverse_many_vectorised(target_body, rotations=rotations), {}
        except UnreachableTargetError:
            pass
        out = np.empty((len(target_body), arm.dof))
        events: dict[str, int] = {}
        previous: FloatArray | None = None
        before: FloatArray | None = None
        first = 0
        if isinstance(arm, ArmModel):  # the samples before the first one off the shell or on the axis at once
            margin, axis = arm.reach_margin_many(target_body)
            bad = np.flatnonzero((margin < 0.0) | (axis < WAIST_AXIS_TOLERANCE))
            if bad.size and bad[0] > 1:
                try:
                    out[: bad[0]] = arm.inverse_many_vectorised(target_body[: bad[0]])
                    first = int(bad[0])
                    previous, before = out[first - 1], out[first - 2]
                except UnreachableTargetError:
                    pass
        for i in range(first, len(target_body)):
            p = target_body[i]
            rotation = None if rotations is None else rotations[i]
            if isinstance(arm, ArmModel):
                try:
                    q = arm.inverse(p, previous)
                except UnreachableTargetError as error:
                    kind = "singularity" if "waist axis" in str(error) else "workspace"
                    events.setdefault(kind, i)
                    q = arm.limits.clip(arm.inverse_nearest(p, previous)[0])
            else:
                solution = arm.solve(p, previous, rotation, guess=extrapolated_guess(previous, before))
                if not solution.reached:
                    events.setdefault("workspace", i)
                q = solution.q
            out[i] = q
            previous, before = q, previous
        return out, events

    def _track(
        self, reference: tuple[FloatArray, FloatArray, FloatArray], start: FloatArray
    ) -> tuple[FloatArray, dict[str, int], dict[str, int]]:
        """The simulator's loop (``simulator.track``) with the plant's drive limits: joint positions,
        the drive limits' first ticks from t = 0 on, and in the lead-in."""
        controller, plant, arm = self.controller, self.plant, self.arm
        ref_q, ref_w, ref_a = reference
        feedforward = (ref_w + controller.feedforward_acceleration_gain * ref_a) / controller.motor_gain
        kp, kd, law_limit = controller.position_gain, controller.velocity_gain, controller.limit
        count, joints = ref_q.shape
        positions = np.empty((count, joints))
        events: dict[str, int] = {}
        lead_in: dict[str, int] = {}
        for j in range(joints):
            params = plant.joint_params[j]
            limit = min(per_joint(law_limit, j), params.voltage_limit)
            drive = (
                float(arm.limits.velocity[j]) / params.gain,
                float(arm.limits.acceleration[j]) * params.time_constant,
                params.gain,
                float(arm.limits.lower[j]),
                float(arm.limits.upper[j]),
                float(arm.limits.velocity[j]),
            )
            loop = joint_loop(j, feedforward, (ref_q, ref_w), (kp, kd), limit, plant.joint_zoh[j])
            column, firsts, lead = _track_joint_limited(loop, drive, float(start[j]), self.start_tick)
            positions[:, j] = column
            for kind, tick, early in zip(("voltage", "velocity", "acceleration"), firsts, lead, strict=True):
                if tick >= 0:
                    events[f"{kind}:{arm.joint_names[j]}"] = tick
                if early >= 0:
                    lead_in[f"{kind}:{arm.joint_names[j]}"] = early
        return positions, events, lead_in

    def _attributed(self, events: dict[str, int]) -> dict[str, int]:
        """``events`` without the drive limits that bound within :data:`REACH_LOOKAHEAD` before the
        IK's first ``workspace`` or ``singularity`` (module text)."""
        lost = [events[name] for name in ("workspace", "singularity") if name in events]
        if not lost:
            return events
        start = min(lost) - round(REACH_LOOKAHEAD / self.scenario.control_period)
        return {
            name: tick
            for name, tick in events.items()
            if name in ("workspace", "singularity") or not start <= tick <= min(lost)
        }

    def _singular(self, events: dict[str, int], joint_targets: FloatArray) -> dict[str, int]:
        """Rate limits that bound at a near-singular joint target renamed ``singularity``."""
        out: dict[str, int] = {}
        for name, tick in events.items():
            if name.startswith(("velocity:", "acceleration:")):
                values = np.linalg.svd(self.arm.jacobian(joint_targets[tick]), compute_uv=False)
                if values[-1] < SINGULAR_RATIO * values[0]:
                    out["singularity"] = min(tick, out.get("singularity", tick))
                    continue
            out[name] = tick
        return out


def _track_joint_limited(
    loop: JointLoop, drive: tuple[float, float, float, float, float, float], q: float, start: int
) -> tuple[list[float], tuple[int, int, int], tuple[int, int, int]]:
    """One joint from rest at ``q``: ``simulator._track_joint``'s law and step, the drive windows
    of ``ArmPlant._step`` between them; (positions, first tick of voltage, velocity and
    acceleration limiting from tick ``start`` on, the same before it; -1 for never)."""
    feedforward, ref_q, ref_w, (kp, kd, limit), (a00, a01, a11, b0, b1) = loop
    speed_voltage, acceleration_t1, gain, lower, upper, vmax = drive
    count = len(ref_q)
    qs = [0.0] * count
    w = 0.0
    low_limit, low_speed, low_vmax = -limit, -speed_voltage, -vmax  # not negated per tick
    first_voltage = first_velocity = first_acceleration = -1
    lead: tuple[int, int, int] = (-1, -1, -1)
    bounds = (0, start, count) if 0 < start < count else (0, count)
    for segment in range(len(bounds) - 1):  # the lead-in, then from `start` on (no test per tick)
        if segment:
            lead = (first_voltage, first_velocity, first_acceleration)
            first_voltage = first_velocity = first_acceleration = -1
        for k in range(bounds[segment], bounds[segment + 1]):
            qs[k] = q
            u = feedforward[k] + kp * (ref_q[k] - q) + kd * (ref_w[k] - w)
            if u > limit:
                u = limit
                if first_voltage < 0:
                    first_voltage = k
            elif u < low_limit:
                u = low_limit
                if first_voltage < 0:
                    first_voltage = k
            if u > speed_voltage or u < low_speed:
                u = speed_voltage if u > 0.0 else low_speed
                if first_velocity < 0:
                    first_velocity = k
            low, high = (w - acceleration_t1) / gain, (w + acceleration_t1) / gain
            if u > high or u < low:
                u = high if u > high else low
                u = limit if u > limit else low_limit if u < low_limit else u
                if first_acceleration < 0:
                    first_acceleration = k
            q, w = a00 * q + a01 * w + b0 * u, a11 * w + b1 * u
            if q < lower or q > upper:  # a hard stop
                q, w = (lower if q < lower else upper), 0.0
            if w > vmax or w < low_vmax:
                w = vmax if w > 0.0 else low_vmax
    return qs, (first_voltage, first_velocity, first_acceleration), lead


# --------------------------------------------------------------------------------------------
# The sweep.
# --------------------------------------------------------------------------------------------

_RUNNER: CellRunner | None = None


def _runner(scenario: Scenario, tolerance: float) -> CellRunner:
    """This process's runner for ``scenario`` (built on first use, kept for the next cells)."""
    global _RUNNER
    if (
        _RUNNER is None
        or _RUNNER.tolerance != tolerance
        or _RUNNER.scenario != scenario.with_changes(control_law="feedforward")
    ):
        _RUNNER = CellRunner(scenario, tolerance)
    return _RUNNER


def single_threaded_blas() -> contextlib.AbstractContextManager[Any]:
    """numpy's BLAS held to one thread (a context). A cell's (N, 3) by (3, 3) products wake
    OpenBLAS's thread pool, whose threads then spin on the other core after each product: a
    serial paper cell cost 0.24 s of CPU instead of 0.15 s, and each pool worker took CPU from
    the other. The values are the same (each product element is one thread's work either way)."""
    return threadpool_limits(limits=1, user_api="blas")


def run_cell(
    scenario: Scenario, tolerance: float, amplitude_scale: float, frequency_scale: float
) -> CellResult:
    """One cell in this process (the runner is built once per process)."""
    return _runner(scenario, tolerance).run(amplitude_scale, frequency_scale)


def run_chunk(scenario: Scenario, tolerance: float, cells: Sequence[tuple[float, float]]) -> list[CellResult]:
    """Consecutive cells in this process (the task a worker runs), its BLAS on one thread."""
    runner = _runner(scenario, tolerance)
    with single_threaded_blas():
        return [runner.run(a, f) for a, f in cells]


def _initialise(scenario: Scenario, tolerance: float) -> None:
    _runner(scenario, tolerance)


def _worker_ready() -> int:
    return os.getpid()


def grid(amplitude_scales: Sequence[float], frequency_scales: Sequence[float]) -> list[tuple[float, float]]:
    """The cells, amplitude-major: (a0, f0), (a0, f1), ..., (a1, f0), ..."""
    if not amplitude_scales or not frequency_scales:
        raise ValueError("the sweep needs at least one amplitude scale and one frequency scale")
    return [(float(a), float(f)) for a in amplitude_scales for f in frequency_scales]


def chunks(cells: Sequence[tuple[float, float]], workers: int) -> list[list[tuple[float, float]]]:
    """``cells`` cut in order into chunks, about eight per worker (at least one cell each): few
    enough that a task's overhead (~1 ms on the pool, a few on Dask) stays under 1 % of its
    cells' ~0.15 s each, many enough that the last chunks (a cell the IK loses costs up to 2 s)
    leave no worker idle for long."""
    size = max(1, math.ceil(len(cells) / (8 * max(workers, 1))))
    return [list(cells[i : i + size]) for i in range(0, len(cells), size)]


def costly_first(cells: Sequence[tuple[float, float]]) -> list[int]:
    """The cells' indices, the likely costliest first (largest amplitude x frequency: the drift
    that outruns the arm, whose cells the IK loses and runs sample by sample), so that the
    cheap cells fill the workers' last gaps. The results go back in grid order."""
    return sorted(range(len(cells)), key=lambda i: -cells[i][0] * cells[i][1])


def _scheduled(
    cells: Sequence[tuple[float, float]], workers: int
) -> tuple[list[list[tuple[float, float]]], list[int]]:
    """(chunks in the order submitted, the grid index of each of their cells in turn)."""
    order = costly_first(cells)
    return chunks([cells[i] for i in order], workers), order


def _in_grid_order(results: list[CellResult], order: list[int]) -> list[CellResult]:
    out: list[CellResult | None] = [None] * len(order)
    for index, result in zip(order, results, strict=True):
        out[index] = result
    return [r for r in out if r is not None]


def default_workers() -> int:
    """Every core this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


Progress = Callable[[int, int], None]


def _collect(
    futures: dict[Any, int],
    sizes: Sequence[int],
    wait_any: Callable[[set[Any]], tuple[set[Any], set[Any]]],
    progress: Progress | None,
) -> list[CellResult]:
    """The chunks' cells in chunk order, ``progress`` called as each chunk arrives."""
    results: list[list[CellResult] | None] = [None] * len(sizes)
    pending, done, total = set(futures), 0, sum(sizes)
    while pending:
        finished, pending = wait_any(pending)
        for future in finished:
            index = futures[future]
            results[index] = future.result()
            done += sizes[index]
            if progress is not None:
                progress(done, total)
    return [cell for chunk in results if chunk is not None for cell in chunk]


class CellPool:
    """Worker processes for one scenario's cells: started once (each with its runner) and fed
    chunks of cells, in as many sweeps as wanted; a context manager.

    Forked from this process where the platform forks: each worker starts with this process's
    modules and runner in milliseconds (spawn or forkserver pay about a second per worker
    importing Pinocchio)."""

    def __init__(self, scenario: Scenario, tolerance: float, workers: int) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers!r}")
        self.scenario, self.tolerance, self.workers = scenario, float(tolerance), int(workers)
        _runner(scenario, tolerance)  # a scenario the arm cannot be built for fails here, in this process
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        self._executor = ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context(method),
            initializer=_initialise,
            initargs=(scenario, self.tolerance),
        )
        # every worker started and its runner built before the first sweep is timed; this
        # process's objects frozen meanwhile, so that no collection in a worker writes to (and
        # copies) the pages it shares with this process
        gc.freeze()
        try:
            wait([self._executor.submit(_worker_ready) for _ in range(self.workers)])
        finally:
            gc.unfreeze()

    def run(self, cells: Sequence[tuple[float, float]], progress: Progress | None = None) -> list[CellResult]:
        """The cells, in their order (run the likely costliest first: :func:`costly_first`)."""
        parts, order = _scheduled(cells, self.workers)
        futures: dict[Future[list[CellResult]], int] = {
            self._executor.submit(run_chunk, self.scenario, self.tolerance, part): i
            for i, part in enumerate(parts)
        }

        def wait_any(pending: set[Any]) -> tuple[set[Any], set[Any]]:
            done, rest = wait(pending, return_when=FIRST_COMPLETED)
            return set(done), set(rest)

        return _in_grid_order(_collect(futures, [len(p) for p in parts], wait_any, progress), order)

    def close(self) -> None:
        self._executor.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> CellPool:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


class DaskCells:
    """The same chunks on a Dask cluster: at ``address``, or a local cluster of ``workers``
    processes (one thread each) started once; the scenario is sent to every worker once. Needs
    ``dask`` and ``distributed``; a context manager."""

    def __init__(
        self, scenario: Scenario, tolerance: float, workers: int, address: str | None = None
    ) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as error:
            raise ScenarioError(f"engine dask needs the dask and distributed packages ({error})") from None
        self.tolerance = float(tolerance)
        self._cluster = None
        if address is None:
            self._cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
        try:
            self._client = Client(address if self._cluster is None else self._cluster)
            self.workers = max(1, len(self._client.scheduler_info().get("workers", {})))
            self._scenario = self._client.scatter(scenario, broadcast=True)
            # every worker's runner built before the first sweep is timed
            self._client.run(_initialise, scenario, self.tolerance)
        except BaseException:
            self.close()
            raise

    def run(self, cells: Sequence[tuple[float, float]], progress: Progress | None = None) -> list[CellResult]:
        """The cells, in their order (run the likely costliest first: :func:`costly_first`)."""
        from distributed import wait as dask_wait

        parts, order = _scheduled(cells, self.workers)
        futures = self._client.map(
            run_chunk, [self._scenario] * len(parts), [self.tolerance] * len(parts), parts, pure=False
        )
        index = {future: i for i, future in enumerate(futures)}

        def wait_any(pending: set[Any]) -> tuple[set[Any], set[Any]]:
            done, rest = dask_wait(list(pending), return_when="FIRST_COMPLETED")
            return set(done), set(rest)

        return _in_grid_order(_collect(index, [len(p) for p in parts], wait_any, progress), order)

    def close(self) -> None:
        client = getattr(self, "_client", None)
        if client is not None:
            client.close()
        if self._cluster is not None:
            self._cluster.close()

    def __enter__(self) -> DaskCells:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


def sweep(
    scenario: Scenario,
    amplitude_scales: Sequence[float],
    frequency_scales: Sequence[float],
    tolerance: float,
    *,
    workers: int | None = None,
    engine: str = "local",
    dask_address: str | None = None,
    progress: Progress | None = None,
) -> list[CellResult]:
    """Every cell of the grid (in :func:`grid` order), on ``workers`` processes.

    ``engine`` ``local``: this process (``workers`` 1) or a :class:`CellPool` of ``workers``
    processes (default every core). ``dask``: the same chunks on a Dask cluster
    (:class:`DaskCells`), at ``dask_address`` or on a local cluster of ``workers`` processes
    started for the sweep. ``progress(done, total)``.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    cells = grid(amplitude_scales, frequency_scales)
    for a, f in cells:
        scaled_motion(VehicleMotion(), a, f)  # refuses a bad scale before any process starts
    count = default_workers() if workers is None else int(workers)
    if count < 1:
        raise ValueError(f"workers must be >= 1, got {workers!r}")
    runner = _runner(scenario, tolerance)  # a scenario the arm cannot be built for fails here
    if engine == "dask":
        with DaskCells(scenario, tolerance, min(count, len(cells)), dask_address) as cluster:
            return cluster.run(cells, progress)
    if count == 1:
        results = []
        with single_threaded_blas():
            for i, (a, f) in enumerate(cells):
                results.append(runner.run(a, f))
                if progress is not None:
                    progress(i + 1, len(cells))
        return results
    with CellPool(scenario, tolerance, min(count, len(cells))) as pool:
        return pool.run(cells, progress)
