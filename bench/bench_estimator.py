"""Cost per sample of the sensor model and the vehicle-state estimator, and the accuracy table per
sensor preset (offline simulator).

Default: microseconds per call, each call timed on its own over a 20 s run of the paper's motion
(samples in delivery order, the output read at 1 kHz as the offline simulator does), median,
mean and 99th percentile, against the 50 us per-sample budget; and, for the choice of plain
floats, the same filter's algebra as one 15-state numpy EKF step (predict + a 3-axis update).

``--table``: per preset and seed, corrected and uncorrected eps (feedforward CS), the vehicle
estimate's own error against the true pose, the filter's reported position std, and the
position error of a Rauch-Tung-Striebel smoother run over the same samples (all of them, in
stamp order: the non-causal lower bound of the sensor set). ``--blend``: the blend time's
trade-off. ``--told``: the fixes' stated noise against the learned (noise_learning.py). Run from
the repository root::

    .venv/bin/python bench/bench_estimator.py [--table] [--blend] [--told] [--seeds 1,2,3]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from dataclasses import replace

import numpy as np

from uvm_correction.core.rotation import quaternion_from_angles
from uvm_correction.core.runners.scenario import MeasurementModel, load_scenario
from uvm_correction.core.runners.simulator import load_arm, simulate
from uvm_correction.core.vehicle import estimator as est
from uvm_correction.core.vehicle.estimator import EstimatorConfig, VehicleEstimator
from uvm_correction.core.vehicle.motion import VehicleMotion
from uvm_correction.core.vehicle.sensor_model import (
    NS_PER_S,
    ImuSample,
    PositionFix,
    SensorModel,
    SensorParameters,
    load_sensor_preset,
    sensor_streams,
)

BUDGET = 50.0
"""[us] per sample (an update or a query)."""
PRESETS = ("paper", "dvl_ins", "paper_accuracy", "usbl")


def feed(estimator: VehicleEstimator, sample: PositionFix | ImuSample) -> est.Admission:
    return estimator.add(sample)


def summary(label: str, samples: list[float]) -> None:
    us = sorted(x * 1e6 for x in samples)
    p99 = us[min(len(us) - 1, round(0.99 * len(us)))]
    verdict = "within" if statistics.median(us) <= BUDGET else "over"
    print(
        f"{label:52s} median {statistics.median(us):6.1f}  mean {statistics.fmean(us):6.1f}  "
        f"p99 {p99:6.1f} us  (n={len(us)}, {verdict} the {BUDGET:.0f} us budget)"
    )


def timed_run(preset: str) -> None:
    """Every call of a 20 s delivery-order run of ``preset``, timed on its own."""
    params = load_sensor_preset(preset)
    deliveries = sensor_streams(params, VehicleMotion.paper(), -5.0, 15.0).deliveries()
    estimator = VehicleEstimator(EstimatorConfig.for_sensors(params))
    clock = time.perf_counter
    imu, fixes, late, outputs, estimates = [], [], [], [], []
    j = 0
    for tick in range(-5000, 15000):
        stamp = tick * 1_000_000
        while j < len(deliveries) and deliveries[j].delivery_ns <= stamp:
            sample = deliveries[j]
            j += 1
            replays = estimator.replays
            started = clock()
            feed(estimator, sample)
            elapsed = clock() - started
            if estimator.replays > replays:
                late.append(elapsed)
            elif isinstance(sample, PositionFix):
                fixes.append(elapsed)
            else:
                imu.append(elapsed)
        if not estimator.ready:
            continue
        started = clock()
        estimator.output(stamp)
        outputs.append(clock() - started)
        started = clock()
        estimator.estimate(stamp)
        estimates.append(clock() - started)
    print(
        f"-- {preset}: {len(deliveries)} samples, {estimator.replays} re-run, {estimator.rejected} gated out"
    )
    summary("add_imu (in order)", imu)
    if fixes:
        summary("add_fix (in order)", fixes)
    if late:
        summary("a late sample, with its re-run", late)
    summary("output (1 kHz, smoothed)", outputs)
    summary("estimate (1 kHz, raw)", estimates)


def sensor_model_costs() -> None:
    model = SensorModel(load_sensor_preset("dvl_ins"))
    q = tuple(quaternion_from_angles(0.01, 0.02, 0.03).tolist())
    clock = time.perf_counter
    navs, imus = [], []
    for k in range(20000):
        started = clock()
        model.imu(k * 5_000_000, q, (0.01, 0.02, 0.03), (0.1, 0.2, 9.8))
        imus.append(clock() - started)
        if k % 20 == 0:
            started = clock()
            model.nav(k * 5_000_000, (0.1, 0.2, 0.3))
            navs.append(clock() - started)
    print("-- sensor model (dvl_ins: every error term on)")
    summary("SensorModel.imu", imus)
    summary("SensorModel.nav", navs)


def numpy_ekf_step_cost() -> float:
    """[us] one predict + one 3-axis update of a 15-state error-state EKF in numpy (the
    coupled alternative to the per-axis plain-float filter)."""
    n = 15
    rng = np.random.default_rng(1)
    F = np.eye(n) + 0.005 * rng.standard_normal((n, n))
    Q = np.diag(np.full(n, 1e-6))
    P = np.eye(n)
    H = np.zeros((3, n))
    H[:, :3] = np.eye(3)
    R = np.eye(3) * 1e-4
    x = np.zeros(n)
    z = np.zeros(3)
    eye = np.eye(n)

    def step() -> None:
        nonlocal P, x
        P = F @ P @ F.T + Q
        x = F @ x
        S = H @ P @ H.T + R
        K = np.linalg.solve(S, H @ P).T
        x = x + K @ (z - H @ x)
        P = (eye - K @ H) @ P
        P = 0.5 * (P + P.T)

    best = math.inf
    for _ in range(5):
        started = time.perf_counter()
        for _ in range(2000):
            step()
        best = min(best, (time.perf_counter() - started) / 2000)
    return best * 1e6


# --------------------------------------------------------------------------------------------
# The accuracy table.
# --------------------------------------------------------------------------------------------


class _Recorder(VehicleEstimator):
    """The estimator with each sample's prior and posterior state kept, for the smoother."""

    def __init__(self, config: EstimatorConfig) -> None:
        super().__init__(config)
        self.log: list[tuple[int, list[float], list[float]]] = []

    def _process(self, s: list[float], stamp_ns: int, event: est._Imu | est._Fix) -> est.Admission:
        self._propagate_translation(s, stamp_ns)
        prior = list(s)
        decision = super()._process(s, stamp_ns, event)
        self.log.append((stamp_ns, prior, list(s)))
        return decision


def smoothed_position_error(
    params: SensorParameters, motion: VehicleMotion, start: float, end: float
) -> float:
    """[m] RMS over [0, end] of |smoothed - true| of C: the per-axis translation filter run over
    every sample in stamp order, then Rauch-Tung-Striebel backwards."""
    streams = sensor_streams(params, motion, start, end)
    recorder = _Recorder(replace(EstimatorConfig.for_sensors(params), history=1e9))
    samples: list[PositionFix | ImuSample] = [*streams.imu, *streams.nav]
    for sample in sorted(samples, key=lambda s: (s.stamp_ns, isinstance(s, PositionFix))):
        feed(recorder, sample)
    log = [entry for entry in recorder.log if entry[1][est._POS_ON]]
    count = len(log)
    stamps = np.array([entry[0] for entry in log], dtype=np.int64)
    errors = np.zeros((count, 3))
    truth = motion.sample(stamps / NS_PER_S).position
    for axis in range(3):
        j, p = est._CT + 6 * axis, (est._P + axis, est._V + axis, est._BA + axis)

        def cov(s: list[float], j: int = j) -> np.ndarray:
            pp, pv, pb, vv, vb, bb = s[j : j + 6]
            return np.array([[pp, pv, pb], [pv, vv, vb], [pb, vb, bb]])

        def mean(s: list[float], p: tuple[int, int, int] = p) -> np.ndarray:
            return np.array([s[p[0]], s[p[1]], s[p[2]]])

        x_s, P_s = mean(log[-1][2]), cov(log[-1][2])
        smoothed = np.zeros(count)
        smoothed[-1] = x_s[0]
        for k in range(count - 2, -1, -1):
            tau = (log[k + 1][0] - log[k][0]) / NS_PER_S
            F = np.array([[1.0, tau, -0.5 * tau * tau], [0.0, 1.0, -tau], [0.0, 0.0, 1.0]])
            P_post, P_prior = cov(log[k][2]), cov(log[k + 1][1])
            C = P_post @ F.T @ np.linalg.pinv(P_prior)
            x_s = mean(log[k][2]) + C @ (x_s - mean(log[k + 1][1]))
            P_s = P_post + C @ (P_s - P_prior) @ C.T
            smoothed[k] = x_s[0]
        errors[:, axis] = smoothed - truth[:, axis]
    keep = stamps >= 0
    return float(np.sqrt(np.mean(np.sum(errors[keep] ** 2, axis=1))))


def table(seeds: list[int]) -> None:
    scenario = load_scenario()
    arm = load_arm(scenario)
    plain = simulate(scenario, corrected=False, arm=arm).point_summary()
    cases: list[tuple[str, SensorParameters]] = [
        ("paper", load_sensor_preset("paper")),
        ("paper + latency 0.05 s", replace(load_sensor_preset("paper"), latency=0.05)),
        ("paper + latency 0.1 s", replace(load_sensor_preset("paper"), latency=0.1)),
        *((name, load_sensor_preset(name)) for name in PRESETS[1:]),
    ]
    print(
        f"uncorrected (feedforward CS): eps_max {plain.maximum * 1e3:.2f} mm, "
        f"eps_rms {plain.rms * 1e3:.2f} mm\n"
    )
    print(
        "| sensors | seed | corrected eps_max / eps_rms [mm] | uncorrected [mm] "
        "| estimate: C error RMS (max) [mm] | attitude RMS [mrad] | reported std RMS [mm] "
        "| RTS smoother C RMS [mm] | saturated ticks |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    spread: dict[str, list[tuple[float, float, float, float, float]]] = {}
    for label, base in cases:
        for seed in seeds if base.position_noise > 0.0 else seeds[:1]:
            params = replace(base, seed=seed)
            run = simulate(
                scenario.with_changes(measurement=MeasurementModel.from_sensors(params, estimator=True)),
                arm=arm,
            )
            s, v = run.point_summary(), run.vehicle
            assert v is not None
            position = v.position_error()
            attitude = float(np.sqrt(np.mean(v.attitude_error() ** 2)))
            reported = float(np.sqrt(np.mean(np.sum(v.position_std**2, axis=1))))
            motion = scenario.vehicle_motion
            assert isinstance(motion, VehicleMotion)  # the paper's law, not a recorded dive
            bound = smoothed_position_error(params, motion, -6.0, scenario.duration)
            print(
                f"| {label} | {seed} | {s.maximum * 1e3:.3f} / {s.rms * 1e3:.3f} | "
                f"{plain.maximum * 1e3:.1f} / {plain.rms * 1e3:.1f} | "
                f"{np.sqrt(np.mean(position**2)) * 1e3:.3f} ({np.max(position) * 1e3:.3f}) | "
                f"{attitude * 1e3:.3f} | "
                f"{reported * 1e3:.3f} | {bound * 1e3:.3f} | {run.saturated_ticks} |",
                flush=True,
            )
            rms_position = float(np.sqrt(np.mean(position**2)))
            spread.setdefault(label, []).append((s.maximum, s.rms, rms_position, reported, bound))
    print("\nover the seeds: mean [min, max] in mm\n")
    print("| sensors | seeds | eps_max | eps_rms | C error RMS | reported std RMS | RTS smoother C RMS |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for label, rows in spread.items():
        columns = np.array(rows).T * 1e3
        cells = " | ".join(f"{c.mean():.3f} [{c.min():.3f}, {c.max():.3f}]" for c in columns)
        print(f"| {label} | {len(rows)} | {cells} |")


def blend(seeds: list[int]) -> None:
    scenario = load_scenario()
    arm = load_arm(scenario)
    cases = [
        ("paper", load_sensor_preset("paper")),
        ("paper + latency 0.1 s", replace(load_sensor_preset("paper"), latency=0.1)),
        *((name, load_sensor_preset(name)) for name in PRESETS[1:]),
    ]
    print(
        "| sensors | blend time [s] | eps_max / eps_rms [mm] | saturated ticks | max abs voltage [V] "
        "| max abs q*'' (2nd difference) [rad/s^2] |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for label, params in cases:
        default = EstimatorConfig.for_sensors(params).blend_time
        for blend_time in sorted({0.0, 0.01, 0.03, 0.1, default}):
            values = []
            for seed in seeds[:1]:
                measurement = MeasurementModel.from_sensors(
                    replace(params, seed=seed), estimator=True, blend_time=blend_time
                )
                run = simulate(scenario.with_changes(measurement=measurement), arm=arm)
                qdd = np.diff(run.joint_targets, 2, axis=0) / scenario.control_period**2
                values.append(
                    (
                        run.point_summary(),
                        run.saturated_ticks,
                        np.max(np.abs(run.voltages)),
                        np.max(np.abs(qdd)),
                    )
                )
            s, saturated, volts, accel = values[0]
            mark = " (default)" if blend_time == default else ""
            print(
                f"| {label} | {blend_time:.3f}{mark} | {s.maximum * 1e3:.3f} / {s.rms * 1e3:.3f} | "
                f"{saturated} | "
                f"{volts:.1f} | {accel:.1f} |",
                flush=True,
            )


DVL_INS_CLASS = SensorParameters(
    nav_rate=10.0,
    gyro_rate=100.0,
    position_noise=0.002,
    attitude_noise=0.0002,
    latency=0.05,
    acceleration_noise=0.02,
)
"""The DVL-aided-INS class stream of docs/estimator.md's noise table (nav_gyro_sim's keys on the
paper graph's 100 Hz IMU)."""
CM_CLASS = replace(DVL_INS_CLASS, position_noise=0.01, attitude_noise=0.001)
"""The 1 cm class of the same table."""


def told(seeds: list[int]) -> None:
    """The noise table: what the estimator is told about the fixes' noise against what it learns."""
    scenario = load_scenario()
    arm = load_arm(scenario)
    cases = [
        ("DVL-aided-INS class", DVL_INS_CLASS, "the truth", None),
        ("DVL-aided-INS class", DVL_INS_CLASS, "5x too high", 0.01),
        ("DVL-aided-INS class", DVL_INS_CLASS, "5x too low", 0.0004),
        ("DVL-aided-INS class", DVL_INS_CLASS, "nothing", 0.0),
        ("DVL-aided-INS class", DVL_INS_CLASS, "placeholder 1e-9 m^2", math.sqrt(1e-9)),
        ("DVL-aided-INS class", DVL_INS_CLASS, "placeholder 1.0 m^2", 1.0),
        ("1 cm class", CM_CLASS, "the truth", None),
        ("1 cm class", CM_CLASS, "nothing", 0.0),
        ("paper (perfect)", load_sensor_preset("paper"), "nothing", 0.0),
    ]
    print(
        "| stream | told | seed | corrected eps_max / eps_rms [mm] | learned fix std after 10 s of fixes "
        "[mm] (per axis) | C error RMS [mm] |"
    )
    print("|---|---|---:|---:|---:|---:|")
    for label, base, what, stated in cases:
        for seed in seeds if base.position_noise > 0.0 else seeds[:1]:
            params = replace(base, seed=seed, stated_position_noise=stated)
            run = simulate(
                scenario.with_changes(measurement=MeasurementModel.from_sensors(params, estimator=True)),
                arm=arm,
            )
            s, v = run.point_summary(), run.vehicle
            assert v is not None
            learned = _learned_after(params, 10.0)
            cells = " ".join(f"{x * 1e3:.2f}" for x in learned) if learned else "-"
            print(
                f"| {label} | {what} | {seed} | {s.maximum * 1e3:.3f} / {s.rms * 1e3:.3f} | {cells} | "
                f"{np.sqrt(np.mean(v.position_error() ** 2)) * 1e3:.3f} |",
                flush=True,
            )


def _learned_after(params: SensorParameters, seconds: float) -> tuple[float, ...] | None:
    """The fixes' learned std per axis [m] once ``seconds`` of fixes were fused (stamp order)."""
    estimator = VehicleEstimator(EstimatorConfig.for_sensors(params))
    first = None
    for sample in sensor_streams(params, VehicleMotion.paper(), -6.0, 10.0).deliveries():
        estimator.add(sample)
        if isinstance(sample, PositionFix):
            first = sample.stamp_ns if first is None else first
            if sample.stamp_ns - first >= seconds * NS_PER_S:
                break
    fix = estimator.learned_noise().fix
    return None if fix is None else fix.std


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", action="store_true", help="the accuracy table per preset")
    parser.add_argument("--blend", action="store_true", help="the blend time's trade-off")
    parser.add_argument("--told", action="store_true", help="stated fix noise against learned (noise table)")
    parser.add_argument("--seeds", default="1,2,3", help="seeds of the noisy presets (comma-separated)")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    if args.table:
        table(seeds)
        return
    if args.blend:
        blend(seeds)
        return
    if args.told:
        told(seeds)
        return
    sensor_model_costs()
    for preset in ("dvl_ins", "usbl"):
        timed_run(preset)
    print(f"-- numpy 15-state EKF step (predict + 3-axis update): {numpy_ekf_step_cost():.1f} us")


if __name__ == "__main__":
    main()
