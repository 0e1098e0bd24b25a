"""Vehicle-state estimator: position fixes, orientation, body rates and specific force fused into
the vehicle's pose and rates at any requested stamp, predicted past the newest sample.

Model (generic kinematics driven by the IMU; nothing about the motion's form)
    Translation, per world axis, state ``(p, v, b)``: the acceleration is the IMU's
    specific force turned into the world frame plus gravity, ``a = R f + g - b``,
    held from one IMU sample to the next (and past the newest one); ``b`` is the
    accelerometer bias as seen in the world frame (a random walk). Position fixes
    update ``p`` (scalar updates with the fix's variance per axis).

    Attitude: a nominal quaternion q (body to world, x y z w) and the gyro bias
    ``b_g`` (body); the error state per body axis is ``(dtheta, db_g)``, with
    ``q_true = q * exp(dtheta)``. q is propagated by the body rate
    ``omega(t) = w + w' (t - t_k) - b_g``, where ``(w, w')`` is a per-axis
    constant-angular-acceleration tracker (a two-state Kalman filter) of the gyro
    samples: the angular acceleration it carries is what makes a prediction 0.1 s
    ahead accurate to 0.2 mrad on the paper's motion instead of 2 mrad with the rate
    held. The IMU's orientation output updates ``dtheta`` (its rotation vector
    ``log(q^-1 q_meas)``, the sample's variance per axis) and through the
    correlation the gyro bias.

    The axes are filtered separately (3x3 and 2x2 covariances on plain floats): the
    terms this drops are the turning of the error frame by the body rate over one
    sample (|omega| dt ~ 1e-3 here) and the off-diagonal covariances of the fixes;
    a body-frame accelerometer bias turning with the vehicle is followed by the
    bias walk. In exchange an update costs ~15 us in CPython where numpy on 15x15
    matrices costs several times that in call overhead alone (bench/bench_estimator.py).

Gating
    A fix (3 axes) or an orientation sample whose normalised innovation squared
    ``sum(nu_i^2 / (S_i + floor^2))`` exceeds ``gate`` (chi-square, 3 degrees of freedom;
    16.27 is p = 0.001) is rejected; ``floor`` (``gate_position_floor``,
    ``gate_attitude_floor``, 1 mm and 1 mrad) stands for the model's own error, which the
    covariance does not carry, so that near-exact samples after a gap are not refused.
    After ``max_rejections`` consecutive rejections the
    filter believes the measurements instead: the channel is re-initialised from the
    next one (a filter that lost track must not refuse the truth for ever).

Outages
    The IMU drives the whole model, so a prediction across an IMU outage longer than
    ``max_gap`` (a restarted navigation process) is not trusted: the filter starts
    again, the attitude from the next IMU sample and the position (velocity zero,
    its prior variance) from the next fix. Without this the acceleration and angular
    acceleration held across seconds left a velocity and attitude far off with a
    covariance that did not say so, and the gate then refused most good fixes.
    A shorter gap (a stalled process: a sensor stream missing for tenths of a
    second) is bridged by the prediction, and over any propagation longer than
    ``gap_after`` the covariance also takes the error of holding the acceleration
    and the angular acceleration that long: white jerk of ``gap_jerk_psd`` (position
    ``j tau^5 / 20``, velocity ``j tau^3 / 3``) and angular jerk of
    ``angular_jerk_psd`` (attitude). Without it the filter came out of such a gap far
    more certain than it was right, gated the next samples out and took seconds to
    forget the error: a graph run of 11.4 mm RMS with ``paper_accuracy`` had a 0.34 s
    hole in both streams 3.4 s before the program started. Offline, six seeds, both
    streams cut for 0.34 s: at t = 4 s, RMS error over the 3 s after it
    ``paper_accuracy`` 6.7-18.7 mm without, 6.8-8.5 mm with, ``dvl_ins`` 2.5-4.1 mm
    without, 2.1-2.6 mm with; at t = 1 s, over 4.4 to 9 s after it, ``paper_accuracy``
    6.3-21.9 mm without, 4.4-7.6 mm with (``gap_jerk_psd`` 0.2 let the noisy fixes in
    too fast: 8-12 mm; 0.001 was too slow).

Out-of-order samples
    Every sample is kept for ``history`` seconds with the filter state after it. A
    sample older than the newest processed one is inserted at its stamp and the
    filter is re-run from the state before it (the result is the same as if the
    samples had come in stamp order). A sample older than the kept history is refused.

Output
    :meth:`VehicleEstimator.estimate` is the filter's own prediction at a stamp (pure).
    :meth:`VehicleEstimator.output` is the same, smoothed for a consumer that
    differentiates it: each time the filter changes (a sample), the jump of the
    prediction in position, velocity and attitude is not passed on but blended in
    by a critically damped second-order decay of time constant ``blend_time``
    [s] (both poles at ``-1/blend_time``), so the output is continuous with a
    continuous first derivative and its second derivative is bounded by the jump
    sizes over ``blend_time^2``. The cost is a lag of the corrections; docs/estimator.md
    measures both.

Units SI, angles rad, stamps integer nanoseconds. Nothing here depends on ROS.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from uvm_correction.core.rotation import (
    Quaternion4,
    quaternion_exp,
    quaternion_log,
    quaternion_normalised,
    quaternion_product,
    quaternion_rotate,
)
from uvm_correction.core.vehicle import noise_learning as _nl
from uvm_correction.core.vehicle.noise_learning import FIX_SIZE, IMU_SIZE, Learned
from uvm_correction.core.vehicle.sensor_model import (
    EXACT_VARIANCE,
    GRAVITY,
    ImuSample,
    PositionFix,
    SensorParameters,
)

NS_PER_S = 1_000_000_000
_sqrt, _sin, _cos, _exp_f, _atan2 = math.sqrt, math.sin, math.cos, math.exp, math.atan2
Vector3 = tuple[float, float, float]

CHI2_3DOF_999 = 16.266
"""Chi-square quantile, 3 degrees of freedom, p = 0.999."""

BLEND_LEARNED = -1.0
"""``EstimatorConfig.blend_time``: ``max(MIN_BLEND_TIME, sqrt(fix std / blend_acceleration))`` with the
fixes' std the filter uses (learned), re-chosen at each restart of the blend."""
MIN_BLEND_TIME = 0.01
"""[s] the least learned blend time (perfect sensors: each IMU sample's change passed on in 10 ms)."""


@dataclass(frozen=True)
class EstimatorConfig:
    """Tuning of :class:`VehicleEstimator` (the measurement variances come with each sample).

    The process noise densities are the IMU's white noise (each sample's variance times
    the sampling interval) plus the floors below, which stand for the model's own error
    (the acceleration held between samples, the rate extrapolated) and keep the filter
    from trusting perfect sensors so far that it gates out the next sample.
    """

    gravity: float = GRAVITY  # [m/s^2]
    acceleration_psd_floor: float = 1e-6  # [m^2/s^3] ~0.01 m/s^2 per sample at 100 Hz
    rate_psd_floor: float = 1e-9  # [rad^2/s]
    accel_bias_walk: float = 1e-4  # [m/s^2/sqrt(s)] the filter's, >= the sensor's
    gyro_bias_walk: float = 1e-6  # [rad/s/sqrt(s)]
    accel_bias_std: float = 0.01  # [m/s^2] prior
    gyro_bias_std: float = 1e-3  # [rad/s] prior
    velocity_std: float = 0.5  # [m/s] prior at the first fix
    angular_jerk_psd: float = 1.0  # [rad^2/s^5] of the rate tracker
    angular_acceleration_std: float = 1.0  # [rad/s^2] the tracker's prior
    gate: float = CHI2_3DOF_999
    gate_position_floor: float = 1e-3  # [m] added (squared) to the innovation variance for the gate only
    gate_attitude_floor: float = 1e-3  # [rad] the same for orientation samples: the model's own error
    # (acceleration and angular acceleration held across a gap of a stalled process) is not in the
    # covariance, and near-exact sensors must not be gated out for it
    max_rejections: int = 5
    max_gap: float = 1.0  # [s] an IMU outage longer than this re-initialises the filter (module text)
    gap_after: float = 0.05  # [s] a propagation longer than this adds the held model's error (module text)
    gap_jerk_psd: float = 0.005  # [m^2/s^5] white jerk standing for the acceleration held over a gap
    history: float = 2.0  # [s]
    blend_time: float = 0.01  # [s] 0: no blending; BLEND_LEARNED: from the fixes' noise as learned
    blend_acceleration: float = 2.0  # [m/s^2] for_sensors: what a fix-noise-sized jump may cost (the
    # arm follows it through its own joint acceleration limits: 2 m/s^2 at a 1 m lever is ~2 rad/s^2)
    blend_limit_position: float = 0.5  # [m] larger jumps are passed on at once
    blend_limit_attitude: float = 0.2  # [rad]
    max_interval: float = 0.1  # [s] longest IMU interval taken as a noise density's period
    learn_noise: bool = True  # False: each sample's stated variance is the truth (0 taken as exact)

    @classmethod
    def for_sensors(cls, params: SensorParameters, **changes: Any) -> EstimatorConfig:
        """The tuning for a sensor set's datasheet figures: bias priors and walks, and a blend
        time long enough that a jump of the fix noise's size is blended in at no more than
        ``blend_acceleration``, ``blend_time = max(0.01 s, sqrt(position_noise / blend_acceleration))``
        (0.032 s for dvl_ins, 0.071 s for paper_accuracy, 0.16 s for usbl). Unless ``blend_time`` is
        among ``changes`` that figure is the fixes' std as the estimator learns it
        (:data:`BLEND_LEARNED`), not the datasheet's: the same rule, re-evaluated at each blend restart."""
        base = dataclasses.replace(cls(), **{k: v for k, v in changes.items() if k == "blend_acceleration"})
        values: dict[str, Any] = {
            "accel_bias_walk": max(base.accel_bias_walk, params.accel_bias_walk),
            "gyro_bias_walk": max(base.gyro_bias_walk, params.gyro_bias_walk),
            "accel_bias_std": max(base.accel_bias_std, 2.0 * params.accel_bias),
            "gyro_bias_std": max(base.gyro_bias_std, 2.0 * params.gyro_bias),
            "blend_time": BLEND_LEARNED,
        }
        values.update(changes)
        return dataclasses.replace(base, **values)


def loop_safe_angular_jerk_psd(params: SensorParameters, default: float) -> float:
    """[rad^2/s^5] the rate tracker's jerk density kept within ``1/latency``: on a vehicle the
    arm moves (docs/world.md), a faster tracker closes a loop through the correction, the arm's
    reaction and the late gyro;
    ``min(default, R dt / tau^4)``; ``default`` when the IMU has no latency."""
    latency = params.latency if params.gyro_latency is None else params.gyro_latency
    if latency <= 0.0:
        return default
    variance = max(params.rate_noise**2, EXACT_VARIANCE)
    return min(default, variance / params.gyro_rate / latency**4)


class VehicleState(NamedTuple):
    """The vehicle at one stamp (world frame unless said otherwise), with the filter's std."""

    stamp_ns: int
    position: Vector3  # [m] C in the world frame
    velocity: Vector3  # [m/s]
    acceleration: Vector3  # [m/s^2]
    quaternion: Quaternion4  # body to world (x, y, z, w), w >= 0
    angular_velocity: Vector3  # [rad/s] body frame
    angular_acceleration: Vector3  # [rad/s^2] body frame
    position_std: Vector3  # [m] per world axis
    velocity_std: Vector3  # [m/s]
    attitude_std: Vector3  # [rad] per body axis
    horizon: float  # [s] how far past the newest sample of the state the prediction started from


class LearnedNoise(NamedTuple):
    """:meth:`VehicleEstimator.learned_noise`: per quantity the learned std per axis and its std."""

    fix: Learned | None  # [m] world axes
    attitude: Learned | None  # [rad] body axes
    rate: Learned | None  # [rad/s]
    force: Learned | None  # [m/s^2]
    fix_std_used: float  # [m] the largest per-axis std the last fix was fused with (prior and data)


class Admission(NamedTuple):
    """What became of an offered sample."""

    accepted: bool
    reason: str = ""


_ACCEPTED = Admission(True)


# The filter state is one flat list of floats (copied whole as a snapshot after each sample).
_P, _V, _BA, _Q, _BG, _W, _WD, _A = 0, 3, 6, 9, 13, 16, 19, 22
_CT = 25  # translation covariance, per axis 6: pp pv pb vv vb bb
_CA = 43  # attitude covariance, per axis 3: tt tb bb
_CW = 52  # rate tracker covariance, per axis 3: ww wd dd
_TT, _TIMU, _QA, _QG = 61, 62, 63, 64  # translation's time, attitude's (the newest IMU stamp)
_POS_ON, _ATT_ON, _POS_REJ, _ATT_REJ, _NEWEST = 65, 66, 67, 68, 69
_ISO_T, _ISO_A, _ISO_W = 70, 71, 72  # 1.0 while the axes' covariances are equal
_NF = 73  # the fixes' noise learner (noise_learning.py's layout)
_NI = _NF + FIX_SIZE  # the IMU's
_SIZE = _NI + IMU_SIZE

_IMU, _FIX = 0, 1


class _Imu(NamedTuple):
    quaternion: Quaternion4
    orientation_variance: Vector3
    angular_velocity: Vector3
    rate_variance: Vector3
    specific_force: Vector3
    force_variance: Vector3


class _Fix(NamedTuple):
    position: Vector3
    variance: Vector3


def _floats3(values: Sequence[float], name: str) -> Vector3:
    if type(values) is tuple and len(values) == 3:  # the per-sample case: plain floats, checked at once
        x, y, z = values
        if type(x) is float and type(y) is float and type(z) is float and math.isfinite(x + y + z):
            return values
    if len(values) != 3:
        raise ValueError(f"{name} must have 3 elements, got {len(values)}")
    x, y, z = float(values[0]), float(values[1]), float(values[2])
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f"{name} is not finite: {(x, y, z)}")
    return (x, y, z)


def _variances3(values: Sequence[float] | float, name: str) -> Vector3:
    """Per-axis variances from 3 values, a row-major 3x3 covariance (its diagonal) or one number
    (a stated figure: 0 is unknown, see noise_learning.py)."""
    if type(values) is tuple and len(values) == 3:
        x, y, z = values
        if (
            type(x) is float
            and type(y) is float
            and type(z) is float
            and (0.0 <= x < math.inf and 0.0 <= y < math.inf and 0.0 <= z < math.inf)
        ):
            return values
    if isinstance(values, int | float):
        v = float(values)
        out = (v, v, v)
    elif len(values) == 9:
        out = (float(values[0]), float(values[4]), float(values[8]))
    else:
        out = _floats3(values, name)
    if not all(math.isfinite(v) and v >= 0.0 for v in out):
        raise ValueError(f"{name} must be finite and >= 0, got {out}")
    return out  # 0: unknown (the noise learner's figure is used)


class VehicleEstimator:
    """The estimator of the module text: ``add_imu`` / ``add_fix`` in any order, then
    ``estimate`` or ``output`` at any stamp."""

    def __init__(self, config: EstimatorConfig | None = None) -> None:
        self.config = c = config if config is not None else EstimatorConfig()
        if not (
            (c.blend_time >= 0.0 or c.blend_time == BLEND_LEARNED)
            and c.history > 0.0
            and c.gate > 0.0
            and c.max_rejections >= 1
            and c.max_gap > 0.0
        ):
            raise ValueError(f"invalid estimator config: {c}")
        self._s = [0.0] * _SIZE
        self._s[_Q + 3] = 1.0
        self._base: list[float] = list(self._s)  # the state before the first kept sample
        self._trimmed = False
        self._keys: list[tuple[int, int, int]] = []
        self._events: list[_Imu | _Fix] = []
        self._states: list[list[float]] = []
        self._decisions: list[Admission] = []
        self._seq = 0
        self.version = 0
        """Increments whenever the filter state changes."""
        self.replays = 0
        """Samples re-processed because an older sample arrived after them."""
        self.rejected = 0
        """Samples gated out when they were offered (a later re-run may decide otherwise)."""
        self._qba = c.accel_bias_walk * c.accel_bias_walk
        self._history_ns = round(c.history * NS_PER_S)
        # the variances last checked (orientation, rate, force, fix) as _variances3 returned them: an
        # argument that is the same tuple (immutable, and kept alive here) is not checked again
        unset = (math.nan, math.nan, math.nan)
        self._checked: list[Vector3] = [unset, unset, unset, unset]
        self._qbg = c.gyro_bias_walk * c.gyro_bias_walk
        # output blending
        self._blend_learned = c.blend_time == BLEND_LEARNED
        self._fix_std = _nl.DEFAULT_FIX_STD  # [m] the largest per-axis std the last fix was fused with
        if self._blend_learned:
            self._blend_w = 1.0 / self._learned_blend_time()
        else:
            self._blend_w = 1.0 / c.blend_time if c.blend_time > 0.0 else 0.0
        self._out_ns: int | None = None
        self._out_version = -1
        self._out_state: list[float] = []
        self._anchor_ns = 0
        self._offset: tuple[float, ...] = (0.0,) * 12  # p(3) v(3) theta(3) theta'(3) at the anchor

    # ----------------------------------------------------------------------------------------
    # Input.
    # ----------------------------------------------------------------------------------------

    @property
    def ready(self) -> bool:
        """True once an IMU sample and a fix have initialised the filter."""
        return bool(self._s[_POS_ON]) and bool(self._s[_ATT_ON])

    @property
    def newest_stamp_ns(self) -> int | None:
        return self._keys[-1][0] if self._keys else None

    def add_imu(
        self,
        stamp_ns: int,
        quaternion: Sequence[float],
        orientation_variance: Sequence[float] | float,
        angular_velocity: Sequence[float],
        rate_variance: Sequence[float] | float,
        specific_force: Sequence[float],
        force_variance: Sequence[float] | float,
    ) -> Admission:
        """One IMU sample: orientation (x, y, z, w) body to world with its variance per body
        axis [rad^2], body rates [rad/s] and specific force [m/s^2] (body), each with its
        variance (3 values, a row-major 3x3 covariance, or one number)."""
        if len(quaternion) != 4:
            raise ValueError(f"quaternion must have 4 elements, got {len(quaternion)}")
        if type(quaternion) is tuple and type(quaternion[3]) is float:
            q = quaternion
        else:
            q = (float(quaternion[0]), float(quaternion[1]), float(quaternion[2]), float(quaternion[3]))
        norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        if not (math.isfinite(norm) and abs(norm - 1.0) <= 0.01):
            raise ValueError(f"quaternion is not a unit quaternion: {q}")
        if q[3] < 0.0:  # quaternion_normalised(q) on the norm above (the same operations)
            norm = -norm
        # a source hands the same variance tuples on with every sample: checked once
        checked = self._checked
        ov, rv, fv = checked[0], checked[1], checked[2]
        if orientation_variance is not ov:
            ov = checked[0] = _variances3(orientation_variance, "orientation_variance")
        w = _floats3(angular_velocity, "angular_velocity")
        if rate_variance is not rv:
            rv = checked[1] = _variances3(rate_variance, "rate_variance")
        f = _floats3(specific_force, "specific_force")
        if force_variance is not fv:
            fv = checked[2] = _variances3(force_variance, "force_variance")
        event = _Imu((q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm), ov, w, rv, f, fv)
        return self._add(int(stamp_ns), _IMU, event)

    def add_fix(
        self, stamp_ns: int, position: Sequence[float], variance: Sequence[float] | float
    ) -> Admission:
        """One position fix of C [m] (world) with its variance [m^2] (3 values, 3x3 row-major or one)."""
        p = _floats3(position, "position")
        checked = self._checked[3]
        if variance is not checked:
            checked = self._checked[3] = _variances3(variance, "variance")
        event = _Fix(p, checked)
        return self._add(int(stamp_ns), _FIX, event)

    def add(self, sample: PositionFix | ImuSample) -> Admission:
        """A sample as :mod:`~uvm_correction.core.vehicle.sensor_model` gives it (delivery time unused)."""
        if isinstance(sample, PositionFix):
            return self.add_fix(sample.stamp_ns, sample.position, sample.variance)
        return self.add_imu(
            sample.stamp_ns,
            sample.quaternion,
            sample.orientation_variance,
            sample.angular_velocity,
            sample.rate_variance,
            sample.specific_force,
            sample.force_variance,
        )

    def _add(self, stamp_ns: int, kind: int, event: _Imu | _Fix) -> Admission:
        self._seq += 1
        key = (stamp_ns, kind, self._seq)
        keys = self._keys
        if not keys or key > keys[-1]:
            decision = self._process(self._s, stamp_ns, event)
            keys.append(key)
            self._events.append(event)
            self._states.append(list(self._s))
            self._decisions.append(decision)
            if len(keys) > 64 and keys[32][0] < stamp_ns - self._history_ns:
                self._trim(stamp_ns)
        else:
            index = bisect.bisect(keys, key)
            if index == 0 and self._trimmed:
                return Admission(False, "older than the kept history")
            keys.insert(index, key)
            self._events.insert(index, event)
            self._states.insert(index, [])
            self._decisions.insert(index, Admission(True))
            s = list(self._states[index - 1]) if index > 0 else list(self._base)
            if kind == _FIX:
                s = self._replay_translation(s, index)
            else:
                for i in range(index, len(keys)):
                    self._decisions[i] = self._process(s, keys[i][0], self._events[i])
                    self._states[i] = list(s)
            self.replays += len(keys) - index - 1
            self._s = s
            decision = self._decisions[index]
        if not decision.accepted:
            self.rejected += 1
        self.version += 1
        return decision

    def _replay_translation(self, s: list[float], index: int) -> list[float]:
        """Re-run from ``index`` (a late fix) the translation only: a fix changes nothing of the
        attitude, the gyro tracker or the world acceleration the IMU samples gave, so each kept
        state after it takes the re-run translation and keeps the rest (the same states as a
        full re-run, at a fifth of its cost)."""
        keys, events, states, decisions = self._keys, self._events, self._states, self._decisions
        for i in range(index, len(keys)):
            stamp, kind = keys[i][0], keys[i][1]
            if kind == _FIX:
                decisions[i] = self._process(s, stamp, events[i])
                states[i] = list(s)
                continue
            if not s[_ATT_ON]:  # the IMU sample that initialised the filter
                s = list(states[i])
                continue
            self._propagate_translation(s, stamp)  # with the A and QA of the sample before
            kept = list(states[i])
            kept[0:9] = s[0:9]
            kept[_CT : _CT + 18] = s[_CT : _CT + 18]
            kept[_NF:_NI] = s[_NF:_NI]  # the fixes' learner: changed only by fixes
            kept[_TT], kept[_POS_ON], kept[_POS_REJ], kept[_ISO_T] = (
                s[_TT],
                s[_POS_ON],
                s[_POS_REJ],
                s[_ISO_T],
            )
            if s[_NEWEST] > kept[_NEWEST]:
                kept[_NEWEST] = s[_NEWEST]
            states[i] = kept
            s = list(kept)
        return s

    def _trim(self, newest_ns: int) -> None:
        horizon = newest_ns - self._history_ns
        keys = self._keys
        if len(keys) > 64 and keys[32][0] < horizon:
            cut = bisect.bisect(keys, (horizon, -1, -1)) - 1
            cut = max(cut, 1)
            self._base = self._states[cut - 1]
            del keys[:cut], self._events[:cut], self._states[:cut], self._decisions[:cut]
            self._trimmed = True

    def _process(self, s: list[float], stamp_ns: int, event: _Imu | _Fix) -> Admission:
        if isinstance(event, _Imu):
            return self._imu(s, stamp_ns, event)
        return self._fix(s, stamp_ns, event)

    # ----------------------------------------------------------------------------------------
    # The filter.
    # ----------------------------------------------------------------------------------------

    def _propagate_translation(self, s: list[float], stamp_ns: int) -> None:
        """Advance the translation and its covariance to ``stamp_ns`` (>= its time).

        Where the three axes' covariances are equal (every sample so far had equal variances
        on its axes, the usual case) one axis is computed and copied to the others."""
        tau = (stamp_ns - s[_TT]) * 1e-9
        s[_TT] = stamp_ns
        if tau <= 0.0 or not s[_POS_ON]:
            return
        h = 0.5 * tau * tau
        t2 = tau * tau
        t3 = t2 * tau
        a0, a1, a2 = s[22] - s[6], s[23] - s[7], s[24] - s[8]
        v0, v1, v2 = s[3], s[4], s[5]
        s[0:6] = (
            s[0] + (v0 * tau + a0 * h),
            s[1] + (v1 * tau + a1 * h),
            s[2] + (v2 * tau + a2 * h),
            v0 + a0 * tau,
            v1 + a1 * tau,
            v2 + a2 * tau,
        )
        qa, qb = s[_QA], self._qba
        add_pp, add_pv, add_pb = (
            qa * t3 / 3.0 + qb * t3 * t2 / 20.0,
            qa * h + qb * t2 * t2 / 8.0,
            qb * t3 / 6.0,
        )
        add_vv, add_vb, add_bb = qa * tau + qb * t3 / 3.0, qb * h, qb * tau
        if tau > self.config.gap_after:  # the held acceleration's error over a gap (module text)
            jerk = self.config.gap_jerk_psd
            add_pp += jerk * t3 * t2 / 20.0
            add_pv += jerk * t2 * t2 / 8.0
            add_vv += jerk * t3 / 3.0
        iso = s[_ISO_T]
        for j in (_CT,) if iso else (_CT, _CT + 6, _CT + 12):
            pp, pv, pb, vv, vb, bb = s[j : j + 6]
            row = (
                pp + 2.0 * tau * pv - 2.0 * h * pb + t2 * vv - 2.0 * tau * h * vb + h * h * bb + add_pp,
                pv - tau * pb + tau * vv - t2 * vb - h * vb + h * tau * bb + add_pv,
                pb + tau * vb - h * bb - add_pb,
                vv - 2.0 * tau * vb + t2 * bb + add_vv,
                vb - tau * bb - add_vb,
                bb + add_bb,
            )
            if iso:
                s[_CT : _CT + 18] = row * 3
            else:
                s[j : j + 6] = row

    def _propagate_attitude(self, s: list[float], stamp_ns: int) -> float:
        """Advance the attitude and its covariance from the newest IMU stamp to ``stamp_ns``;
        the interval [s] is returned (the rate tracker is advanced by the caller)."""
        tau = (stamp_ns - s[_TIMU]) * 1e-9
        if tau <= 0.0:
            return 0.0
        h = 0.5 * tau * tau
        t2 = tau * tau
        wd0, wd1, wd2 = s[19], s[20], s[21]
        s[9:13] = _turned(  # normalised after the orientation update
            s[9],
            s[10],
            s[11],
            s[12],
            (s[16] - s[13]) * tau + wd0 * h,
            (s[17] - s[14]) * tau + wd1 * h,
            (s[18] - s[15]) * tau + wd2 * h,
        )
        qbg = self._qbg
        add_tt, add_tb, add_bb = s[_QG] * tau + qbg * t2 * tau / 3.0, qbg * h, qbg * tau
        if tau > self.config.gap_after:  # the held angular acceleration's error (module text)
            add_tt += self.config.angular_jerk_psd * t2 * t2 * tau / 20.0
        iso = s[_ISO_A]
        for j in (_CA,) if iso else (_CA, _CA + 3, _CA + 6):
            tt, tb, bb = s[j], s[j + 1], s[j + 2]
            row = (tt - 2.0 * tau * tb + t2 * bb + add_tt, tb - tau * bb - add_tb, bb + add_bb)
            if iso:
                s[_CA : _CA + 9] = row * 3
            else:
                s[j : j + 3] = row
        return tau

    def _world_acceleration(self, s: list[float], force: Vector3) -> None:
        ax, ay, az = quaternion_rotate((s[9], s[10], s[11], s[12]), force)
        s[_A], s[_A + 1], s[_A + 2] = ax, ay, az - self.config.gravity

    def _outage(self, s: list[float], stamp_ns: int) -> float:
        """The IMU outage [s] before ``stamp_ns`` if longer than ``max_gap``, the filter then
        switched off (module text: Outages); else 0."""
        gap = (stamp_ns - s[_TIMU]) * 1e-9
        if not s[_ATT_ON] or gap <= self.config.max_gap:
            return 0.0
        s[_ATT_ON] = s[_POS_ON] = s[_ATT_REJ] = s[_POS_REJ] = 0.0
        return gap

    def _imu(self, s: list[float], stamp_ns: int, m: _Imu) -> Admission:
        c = self.config
        if c.learn_noise:
            _nl.imu_sample(s, _NI, stamp_ns, m.quaternion, m.angular_velocity, m.specific_force)
            orientation_var, rate_var, force_var = _nl.imu_variances(
                s, _NI, m.orientation_variance, m.rate_variance, m.force_variance
            )
        else:
            orientation_var, rate_var, force_var = m.orientation_variance, m.rate_variance, m.force_variance
            orientation_var, rate_var = _floored(orientation_var), _floored(rate_var)
            force_var = _floored(force_var)
        outage = self._outage(s, stamp_ns)
        if not s[_ATT_ON]:
            s[_NEWEST] = stamp_ns
            s[9:13] = m.quaternion
            s[_BG : _BG + 3] = (0.0, 0.0, 0.0)
            s[_W : _W + 3] = m.angular_velocity
            s[_WD : _WD + 3] = (0.0, 0.0, 0.0)
            bias, accel = c.gyro_bias_std**2, c.angular_acceleration_std**2
            for i in (0, 1, 2):
                s[_CA + 3 * i : _CA + 3 * i + 3] = (orientation_var[i], 0.0, bias)
                s[_CW + 3 * i : _CW + 3 * i + 3] = (rate_var[i], 0.0, accel)
            s[_ISO_A] = float(orientation_var[0] == orientation_var[1] == orientation_var[2])
            s[_ISO_W] = float(rate_var[0] == rate_var[1] == rate_var[2])
            s[_TT] = s[_TIMU] = stamp_ns
            s[_QG] = max(rate_var) * 0.01 + c.rate_psd_floor
            s[_QA] = max(force_var) * 0.01 + c.acceleration_psd_floor
            s[_ATT_ON] = 1.0
            self._world_acceleration(s, m.specific_force)
            if outage:
                return Admission(True, f"re-initialised after {outage:.3f} s without an IMU sample")
            return Admission(True)
        if stamp_ns > s[_NEWEST]:
            s[_NEWEST] = stamp_ns
        interval = self._propagate_attitude(s, stamp_ns)
        self._propagate_translation(s, stamp_ns)
        # min(max(interval, 1e-4), c.max_interval), NaN and ties as min and max
        period = 1e-4 if interval < 1e-4 else interval
        if c.max_interval < period:
            period = c.max_interval
        # the rate tracker: predict over the interval, update with the gyro
        rv0, rv1, rv2 = rate_var
        iso = s[_ISO_W]
        if iso and not rv0 == rv1 == rv2:
            s[_ISO_W] = iso = 0.0
        qj = c.angular_jerk_psd
        t2 = interval * interval
        add_ww, add_wd, add_dd = qj * t2 * interval / 3.0, qj * 0.5 * t2, qj * interval
        for k in (_CW,) if iso else (_CW, _CW + 3, _CW + 6):  # iso: one axis, copied by the update
            ww, wd, dd = s[k], s[k + 1], s[k + 2]
            s[k : k + 3] = (
                ww + 2.0 * interval * wd + t2 * dd + add_ww,
                wd + interval * dd + add_wd,
                dd + add_dd,
            )
        kw0, kw1, kw2, kd0, kd1, kd2 = _direct_update(s, _CW, rate_var, iso)
        g0, g1, g2 = m.angular_velocity
        w0, w1, w2 = s[16] + s[19] * interval, s[17] + s[20] * interval, s[18] + s[21] * interval
        g0, g1, g2 = g0 - w0, g1 - w1, g2 - w2
        s[16:22] = (
            w0 + kw0 * g0,
            w1 + kw1 * g1,
            w2 + kw2 * g2,
            s[19] + kd0 * g0,
            s[20] + kd1 * g1,
            s[21] + kd2 * g2,
        )
        s[_TIMU] = stamp_ns
        s[_QG] = (rv0 + rv1 + rv2) * (period / 3.0) + c.rate_psd_floor
        fv = force_var
        s[_QA] = (fv[0] + fv[1] + fv[2]) * (period / 3.0) + c.acceleration_psd_floor
        # the orientation
        qx, qy, qz, qw = s[9], s[10], s[11], s[12]
        n0, n1, n2 = _relative_log((qx, qy, qz, qw), m.quaternion)
        ov0, ov1, ov2 = orientation_var
        iso = s[_ISO_A]
        if iso and not ov0 == ov1 == ov2:
            s[_ISO_A] = iso = 0.0
        spread = (s[_CA] + ov0, s[_CA + 3] + ov1, s[_CA + 6] + ov2)
        d2 = _nis(n0, n1, n2, spread, c.gate_attitude_floor, iso)
        if d2 > c.gate:
            s[_ATT_REJ] += 1
            if s[_ATT_REJ] < c.max_rejections:
                self._world_acceleration(s, m.specific_force)
                return Admission(False, f"orientation gated out (NIS {d2:.1f} > {c.gate:.1f})")
            s[_ATT_REJ] = 0.0  # lost track: believe the measurement
            s[9:13] = m.quaternion
            for i in (0, 1, 2):
                s[_CA + 3 * i : _CA + 3 * i + 2] = (orientation_var[i], 0.0)
            self._world_acceleration(s, m.specific_force)
            return Admission(True, "orientation re-initialised after repeated rejections")
        s[_ATT_REJ] = 0.0
        k0, k1, k2, b0, b1, b2 = _direct_update(s, _CA, orientation_var, iso)
        s[13:16] = (s[13] + b0 * n0, s[14] + b1 * n1, s[15] + b2 * n2)
        q = _turned_normalised(qx, qy, qz, qw, k0 * n0, k1 * n1, k2 * n2)
        s[9:13] = q
        x, y, z, w = q  # quaternion_rotate(q, m.specific_force) written out
        vx, vy, vz = m.specific_force
        tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
        s[22:25] = (
            vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx) - c.gravity,
        )
        return _ACCEPTED

    def _fix(self, s: list[float], stamp_ns: int, m: _Fix) -> Admission:
        outage = self._outage(s, stamp_ns)
        if outage:
            return Admission(False, f"no IMU sample for {outage:.3f} s: the filter starts again")
        if not s[_ATT_ON]:
            return Admission(False, "no IMU sample yet")
        self._propagate_translation(s, stamp_ns)
        if stamp_ns > s[_NEWEST]:
            s[_NEWEST] = stamp_ns
        if not s[_POS_ON]:
            _nl.restart(s, _NF)
        if self.config.learn_noise:
            _nl.fix_sample(s, _NF, stamp_ns, m.position, s[0:3], s[3:6])
            variance = _used(_nl.fix_variance(s, _NF, m.variance))
        else:
            variance = _floored(m.variance)
        self._fix_std = _sqrt(max(variance))
        decision = self._fix_update(s, m, variance)
        _nl.fix_posterior(s, _NF, s[0:3], s[3:6])
        return decision

    def _fix_update(self, s: list[float], m: _Fix, variance: Vector3) -> Admission:
        c = self.config
        if not s[_POS_ON]:
            self._initialise_position(s, m, variance)
            return Admission(True)
        va0, va1, va2 = variance
        iso = s[_ISO_T]
        if iso and not va0 == va1 == va2:
            s[_ISO_T] = iso = 0.0
        z = m.position
        n0, n1, n2 = z[0] - s[0], z[1] - s[1], z[2] - s[2]
        d2 = _nis(n0, n1, n2, (s[_CT] + va0, s[_CT + 6] + va1, s[_CT + 12] + va2), c.gate_position_floor, iso)
        if d2 > c.gate:
            s[_POS_REJ] += 1
            if s[_POS_REJ] < c.max_rejections:
                return Admission(False, f"fix gated out (NIS {d2:.1f} > {c.gate:.1f})")
            s[_POS_REJ] = 0.0
            self._initialise_position(s, m, variance, keep_velocity=True)
            return Admission(True, "position re-initialised after repeated rejections")
        s[_POS_REJ] = 0.0
        if iso:  # one axis computed, copied to the others
            pp, pv, pb, vv, vb, bb = s[_CT : _CT + 6]
            S = pp + va0
            p0 = p1 = p2 = pp / S
            v0 = v1 = v2 = pv / S
            b0 = b1 = b2 = pb / S
            s[_CT : _CT + 18] = (
                pp - p0 * pp,
                pv - p0 * pv,
                pb - p0 * pb,
                vv - v0 * pv,
                vb - v0 * pb,
                bb - b0 * pb,
            ) * 3
        else:
            gains = []
            for i, j in ((0, _CT), (1, _CT + 6), (2, _CT + 12)):
                pp, pv, pb, vv, vb, bb = s[j : j + 6]
                S = pp + variance[i]
                kp, kv, kb = pp / S, pv / S, pb / S
                s[j : j + 6] = (
                    pp - kp * pp,
                    pv - kp * pv,
                    pb - kp * pb,
                    vv - kv * pv,
                    vb - kv * pb,
                    bb - kb * pb,
                )
                gains.append((kp, kv, kb))
            (p0, v0, b0), (p1, v1, b1), (p2, v2, b2) = gains
        s[0:9] = (
            s[0] + p0 * n0,
            s[1] + p1 * n1,
            s[2] + p2 * n2,
            s[3] + v0 * n0,
            s[4] + v1 * n1,
            s[5] + v2 * n2,
            s[6] + b0 * n0,
            s[7] + b1 * n1,
            s[8] + b2 * n2,
        )
        return _ACCEPTED

    def _initialise_position(
        self, s: list[float], m: _Fix, variance: Vector3, keep_velocity: bool = False
    ) -> None:
        c = self.config
        for i in (0, 1, 2):
            s[_P + i] = m.position[i]
            j = _CT + 6 * i
            vv = max(s[j + 3], c.velocity_std**2) if keep_velocity else c.velocity_std**2
            # the bias back to its prior, mean and variance alike: one learned while the fixes were
            # taken as far more exact than they are (a wrong stated figure before the noise was
            # learned) was confidently wrong, and kept, it lost the filter again within 0.5 s
            s[_BA + i] = 0.0
            if not keep_velocity:
                s[_V + i] = 0.0
            s[j : j + 6] = [variance[i], 0.0, 0.0, vv, 0.0, c.accel_bias_std**2]
        iso = variance[0] == variance[1] == variance[2] and s[_CT + 3] == s[_CT + 9] == s[_CT + 15]
        s[_ISO_T] = float(iso)
        s[_POS_ON] = 1.0

    # ----------------------------------------------------------------------------------------
    # Queries.
    # ----------------------------------------------------------------------------------------

    def _state_for(self, stamp_ns: int) -> list[float] | None:
        """The kept state the prediction to ``stamp_ns`` starts from (the newest not after it)."""
        s = self._s
        if not self._keys or stamp_ns >= self._keys[-1][0]:
            return s
        index = bisect.bisect(self._keys, (stamp_ns, 2, 0)) - 1
        if index < 0:
            return None if self._trimmed else self._base
        return self._states[index]

    def estimate(self, stamp_ns: int) -> VehicleState | None:
        """The filter's prediction at ``stamp_ns`` (None before it is ready, or before the kept
        history); no smoothing, no side effect."""
        s = self._state_for(int(stamp_ns))
        if s is None or not (s[_POS_ON] and s[_ATT_ON]):
            return None
        return self._predict(s, int(stamp_ns))

    def _predict(self, s: list[float], stamp_ns: int, std: bool = True) -> VehicleState:
        """The state ``s`` predicted to ``stamp_ns`` (the std fields are zeros unless ``std``)."""
        position, q, tau, since = _predicted_pose(s, stamp_ns)
        a0, a1, a2 = s[22] - s[6], s[23] - s[7], s[24] - s[8]
        v0, v1, v2 = s[3], s[4], s[5]
        wd0, wd1, wd2 = s[19], s[20], s[21]
        r0, r1, r2 = s[16] - s[13], s[17] - s[14], s[18] - s[15]
        zero = (0.0, 0.0, 0.0)
        pstd, vstd, astd = self._predicted_std(s, tau, since) if std else (zero, zero, zero)
        return VehicleState(
            stamp_ns,
            position,
            (v0 + a0 * tau, v1 + a1 * tau, v2 + a2 * tau),
            (a0, a1, a2),
            q,
            (r0 + wd0 * since, r1 + wd1 * since, r2 + wd2 * since),
            (wd0, wd1, wd2),
            pstd,
            vstd,
            astd,
            (stamp_ns - s[_NEWEST]) * 1e-9,
        )

    def _predicted_std(self, s: list[float], tau: float, since: float) -> tuple[Vector3, Vector3, Vector3]:
        """(position, velocity, attitude) std per axis of the state ``s`` predicted ``tau`` past its
        translation stamp and ``since`` past its IMU stamp [s] (no growth backwards)."""
        ahead = tau if tau > 0.0 else 0.0
        t2 = ahead * ahead
        t3 = t2 * ahead
        hh = 0.5 * t2
        qa, qb = s[_QA], self._qba
        add_pp = qa * t3 / 3.0 + qb * t3 * t2 / 20.0
        add_vv = qa * ahead
        pstd, vstd, astd = [], [], []
        for j in (_CT,) if s[_ISO_T] else (_CT, _CT + 6, _CT + 12):
            pp, pv, pb, vv, vb, bb = s[j : j + 6]
            pstd.append(
                math.sqrt(
                    max(
                        pp
                        + 2.0 * ahead * pv
                        - 2.0 * hh * pb
                        + t2 * vv
                        - 2.0 * ahead * hh * vb
                        + hh * hh * bb
                        + add_pp,
                        0.0,
                    )
                )
            )
            vstd.append(math.sqrt(max(vv - 2.0 * ahead * vb + t2 * bb + add_vv, 0.0)))
        late = since if since > 0.0 else 0.0
        add_tt = s[_QG] * late + self._qbg * late * late * late / 3.0
        for j in (_CA,) if s[_ISO_A] else (_CA, _CA + 3, _CA + 6):
            tt, tb, bb = s[j], s[j + 1], s[j + 2]
            astd.append(math.sqrt(max(tt - 2.0 * late * tb + late * late * bb + add_tt, 0.0)))
        if len(pstd) == 1:
            pstd *= 3
            vstd *= 3
        if len(astd) == 1:
            astd *= 3
        return (pstd[0], pstd[1], pstd[2]), (vstd[0], vstd[1], vstd[2]), (astd[0], astd[1], astd[2])

    def output(self, stamp_ns: int) -> VehicleState | None:
        """:meth:`estimate` with the filter's jumps blended in (see the module text).

        Meant to be called with non-decreasing stamps (a control loop); a stamp before the
        previous one restarts the blending from the raw estimate."""
        return self._output(int(stamp_ns), True)

    def _output(self, stamp_ns: int, std: bool) -> VehicleState | None:
        """:meth:`output`; its std fields zeros unless ``std`` (they cost a third of it)."""
        s = self._state_for(stamp_ns)
        if s is None or not (s[_POS_ON] and s[_ATT_ON]):
            return None
        raw = self._predict(s, stamp_ns, std)
        w = self._blend_w
        if w == 0.0:
            return raw
        if self._out_ns is None or stamp_ns < self._out_ns:
            self._restart_blend(stamp_ns, s, (0.0,) * 12)
            self._out_ns = stamp_ns
            return raw
        if self.version != self._out_version:
            old = self._blended(self._predict(self._out_state, stamp_ns, std=False), stamp_ns)
            e = self._jump(old, raw)
            if self._blend_learned:  # a new time constant from the restart on: the output stays C1
                self._blend_w = 1.0 / self._learned_blend_time()
            self._restart_blend(stamp_ns, s, e)
        self._out_ns = stamp_ns
        return self._blended(raw, stamp_ns)

    def _learned_blend_time(self) -> float:
        """[s] :data:`BLEND_LEARNED`'s blend time for the fixes' std in use."""
        return max(MIN_BLEND_TIME, _sqrt(self._fix_std / self.config.blend_acceleration))

    def learned_noise(self) -> LearnedNoise:
        """The sensors' noise as learned so far (noise_learning.py); None where too few samples."""
        s = self._s
        imu = _nl.imu_learned(s, _NI)
        attitude, rate, force = (None, None, None) if imu is None else imu
        return LearnedNoise(_nl.fix_learned(s, _NF), attitude, rate, force, self._fix_std)

    @property
    def blend_time(self) -> float:
        """[s] the output blend's time constant now (0: none)."""
        return 1.0 / self._blend_w if self._blend_w > 0.0 else 0.0

    def _pose_output(self, stamp_ns: int) -> tuple[Vector3, Quaternion4] | None:
        """:meth:`output`'s position and quaternion for :meth:`pose_series`: the same operations in
        the same order (:meth:`_predict`, :meth:`_blended`, :meth:`_jump` written out) on the
        fields these need, without building the states (most of the cost of a whole run)."""
        w = self._blend_w
        s = self._state_for(stamp_ns)
        if w == 0.0 or self._out_ns is None or stamp_ns < self._out_ns or s is None:
            state = self._output(stamp_ns, False)
            return None if state is None else (state.position, state.quaternion)
        if not (s[_POS_ON] and s[_ATT_ON]):
            return None
        (p0, p1, p2), q, tau, since = _predicted_pose(s, stamp_ns)
        if self.version != self._out_version:
            self._restart_pose_blend(stamp_ns, s, (p0, p1, p2), tau, since, q)
        self._out_ns = stamp_ns
        tau = (stamp_ns - self._anchor_ns) * 1e-9
        decay = _exp_f(-w * tau)
        o = self._offset
        return (
            (
                p0 + (o[0] + (o[3] + w * o[0]) * tau) * decay,
                p1 + (o[1] + (o[4] + w * o[1]) * tau) * decay,
                p2 + (o[2] + (o[5] + w * o[2]) * tau) * decay,
            ),
            _turned_normalised(
                q[0],
                q[1],
                q[2],
                q[3],
                (o[6] + (o[9] + w * o[6]) * tau) * decay,
                (o[7] + (o[10] + w * o[7]) * tau) * decay,
                (o[8] + (o[11] + w * o[8]) * tau) * decay,
            ),
        )

    def _restart_pose_blend(
        self, stamp_ns: int, s: list[float], p: Vector3, tau: float, since: float, q: Quaternion4
    ) -> None:
        """:meth:`_output`'s restart of the blend after a sample, for :meth:`_pose_output`: the old
        output at ``stamp_ns`` (the previous state predicted and blended) less the new raw one
        (``p``, ``q`` and ``s``'s velocity and rate at ``tau``, ``since``), as :meth:`_jump`."""
        w = self._blend_w
        v0, v1, v2 = s[3] + (s[22] - s[6]) * tau, s[4] + (s[23] - s[7]) * tau, s[5] + (s[24] - s[8]) * tau
        r0 = s[16] - s[13] + s[19] * since
        r1 = s[17] - s[14] + s[20] * since
        r2 = s[18] - s[15] + s[21] * since
        # the old output: the previous state predicted (as _predict) ...
        z = self._out_state
        (op0, op1, op2), oq, o_tau, o_since = _predicted_pose(z, stamp_ns)
        oa0, oa1, oa2 = z[22] - z[6], z[23] - z[7], z[24] - z[8]
        or0, or1, or2 = z[16] - z[13], z[17] - z[14], z[18] - z[15]
        owd0, owd1, owd2 = z[19], z[20], z[21]
        # ... plus the previous blend's decay (as _blended)
        bt = (stamp_ns - self._anchor_ns) * 1e-9
        decay = _exp_f(-w * bt)
        o0, o1, o2, o3, o4, o5, o6, o7, o8, o9, o10, o11 = self._offset
        c0, c1, c2 = o3 + w * o0, o4 + w * o1, o5 + w * o2
        c6, c7, c8 = o9 + w * o6, o10 + w * o7, o11 + w * o8
        dp0 = op0 + (o0 + c0 * bt) * decay - p[0]
        dp1 = op1 + (o1 + c1 * bt) * decay - p[1]
        dp2 = op2 + (o2 + c2 * bt) * decay - p[2]
        dv0 = z[3] + oa0 * o_tau + (o3 - w * c0 * bt) * decay - v0
        dv1 = z[4] + oa1 * o_tau + (o4 - w * c1 * bt) * decay - v1
        dv2 = z[5] + oa2 * o_tau + (o5 - w * c2 * bt) * decay - v2
        old_q = _turned_normalised(
            oq[0], oq[1], oq[2], oq[3], (o6 + c6 * bt) * decay, (o7 + c7 * bt) * decay, (o8 + c8 * bt) * decay
        )
        dt0, dt1, dt2 = _relative_log(q, old_q)
        dw0 = or0 + owd0 * o_since + (o9 - w * c6 * bt) * decay - r0
        dw1 = or1 + owd1 * o_since + (o10 - w * c7 * bt) * decay - r1
        dw2 = or2 + owd2 * o_since + (o11 - w * c8 * bt) * decay - r2
        c = self.config
        if _sqrt(dp0**2 + dp1**2 + dp2**2) > c.blend_limit_position:
            dp0 = dp1 = dp2 = dv0 = dv1 = dv2 = 0.0
        if _sqrt(dt0**2 + dt1**2 + dt2**2) > c.blend_limit_attitude:
            dt0 = dt1 = dt2 = dw0 = dw1 = dw2 = 0.0
        self._restart_blend(stamp_ns, s, (dp0, dp1, dp2, dv0, dv1, dv2, dt0, dt1, dt2, dw0, dw1, dw2))

    def _restart_blend(self, stamp_ns: int, s: list[float], offset: tuple[float, ...]) -> None:
        self._anchor_ns = stamp_ns
        self._out_state = list(s)
        self._out_version = self.version
        self._offset = offset

    def _jump(self, old: VehicleState, raw: VehicleState) -> tuple[float, ...]:
        """The offset (p, v, theta, theta') that makes raw + offset equal the old output."""
        c = self.config
        dp = [old.position[i] - raw.position[i] for i in range(3)]
        dv = [old.velocity[i] - raw.velocity[i] for i in range(3)]
        qr = raw.quaternion
        dth = quaternion_log(quaternion_product((-qr[0], -qr[1], -qr[2], qr[3]), old.quaternion))
        dw = [old.angular_velocity[i] - raw.angular_velocity[i] for i in range(3)]
        if math.sqrt(dp[0] ** 2 + dp[1] ** 2 + dp[2] ** 2) > c.blend_limit_position:
            dp, dv = [0.0] * 3, [0.0] * 3
        if math.sqrt(dth[0] ** 2 + dth[1] ** 2 + dth[2] ** 2) > c.blend_limit_attitude:
            dth, dw = (0.0, 0.0, 0.0), [0.0] * 3
        return (*dp, *dv, *dth, *dw)

    def _blended(self, raw: VehicleState, stamp_ns: int) -> VehicleState:
        """``raw`` plus the blend offset's critically damped decay since the anchor."""
        w = self._blend_w
        tau = (stamp_ns - self._anchor_ns) * 1e-9
        decay = math.exp(-w * tau)
        o = self._offset
        out = []
        for e0, d0 in ((o[0], o[3]), (o[1], o[4]), (o[2], o[5]), (o[6], o[9]), (o[7], o[10]), (o[8], o[11])):
            c1 = d0 + w * e0
            out.append(
                (
                    (e0 + c1 * tau) * decay,
                    (d0 - w * c1 * tau) * decay,
                    (-w * (c1 + d0) + w * w * c1 * tau) * decay,
                )
            )
        (e0, d0, f0), (e1, d1, f1), (e2, d2, f2), (t0, u0, g0), (t1, u1, g1), (t2, u2, g2) = out
        p, v, a, wr, wa = (
            raw.position,
            raw.velocity,
            raw.acceleration,
            raw.angular_velocity,
            raw.angular_acceleration,
        )
        return VehicleState(
            raw.stamp_ns,
            (p[0] + e0, p[1] + e1, p[2] + e2),
            (v[0] + d0, v[1] + d1, v[2] + d2),
            (a[0] + f0, a[1] + f1, a[2] + f2),
            quaternion_normalised(quaternion_product(raw.quaternion, quaternion_exp(t0, t1, t2))),
            (wr[0] + u0, wr[1] + u1, wr[2] + u2),
            (wa[0] + g0, wa[1] + g1, wa[2] + g2),
            raw.position_std,
            raw.velocity_std,
            raw.attitude_std,
            raw.horizon,
        )

    # ----------------------------------------------------------------------------------------
    # Introspection.
    # ----------------------------------------------------------------------------------------

    # ----------------------------------------------------------------------------------------
    # A whole run's output at once.
    # ----------------------------------------------------------------------------------------

    def pose_series(
        self, deliveries: Sequence[PositionFix | ImuSample], stamps_ns: Sequence[int] | NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(position (N, 3) [m], quaternion (N, 4) x y z w) of :meth:`output` at each of the
        non-decreasing ``stamps_ns``, each stamp seeing every sample of ``deliveries`` (in
        delivery order) delivered by then, as a control loop calling :meth:`add` and
        :meth:`output` tick by tick would (:meth:`state_series` adds the std)."""
        position, quaternion, _, _ = self.state_series(deliveries, stamps_ns)
        return position, quaternion

    def state_series(
        self, deliveries: Sequence[PositionFix | ImuSample], stamps_ns: Sequence[int] | NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`pose_series` with the position and attitude std (N, 3) [m], [rad] of :meth:`output`
        at each stamp (the same formulas as :meth:`_predicted_std`, on whole arrays).

        The first stamp after a sample is :meth:`output` itself; the stamps up to the next
        sample share its state and blend, so they are predicted afterwards, all runs on whole
        arrays (the same formulas in the same order; numpy's sin, cos and exp may differ from
        ``math``'s in the last bit). RuntimeError if the filter has no state at a stamp."""
        if self._blend_learned:
            return self._state_series_per_tick(deliveries, stamps_ns)
        ticks = np.asarray(stamps_ns, dtype=np.int64)
        count = len(ticks)
        position, quaternion = np.empty((count, 3)), np.empty((count, 4))
        due = np.searchsorted(ticks, [d.delivery_ns for d in deliveries], side="left").tolist()
        tick_list = ticks.tolist()
        add, keys, w = self.add, self._keys, self._blend_w
        firsts = _Firsts()
        blends: list[tuple[float, tuple[float, ...]]] = []  # (anchor, offset) after each first stamp
        runs: list[float] = []  # per run its state's first 25 floats and its two times
        run_blends: list[int] = []  # per run its first stamp's entry in blends
        run_starts: list[int] = []  # each run's rows [start, end)
        run_ends: list[int] = []
        j, total, k = 0, len(deliveries), 0
        covariances: list[float] = []  # per state used: _COV_FIELDS' floats
        cov_of = np.empty(count, dtype=np.intp)  # per row its state's entry in covariances
        cov_version = -1
        while k < count:
            while j < total and due[j] <= k:
                add(deliveries[j])
                j += 1
            stamp = tick_list[k]
            s = self._s
            if keys and stamp < keys[-1][0]:  # a stamp before the newest sample: an older state
                used = self._state_for(stamp)
                covariances += _covariance_fields(used if used is not None else s)
                cov_version = -1
            elif self.version != cov_version:
                covariances += _covariance_fields(s)
                cov_version = self.version
            cov_of[k] = len(covariances) // _COV_SIZE - 1
            if (
                w != 0.0
                and (not keys or stamp >= keys[-1][0])
                and s[_POS_ON]
                and s[_ATT_ON]
                and (self._out_ns is None or stamp >= self._out_ns)
            ):  # the usual case: the output at this stamp gathered (see _Firsts)
                if self._out_ns is None:
                    kind = _START
                elif self.version != self._out_version:
                    kind = _RESTART
                else:
                    kind = _KEEP
                firsts.add(k, stamp, kind, s, len(blends))
                if kind != _KEEP:
                    self._out_version = self.version
                self._out_ns = stamp
                blends.append((0.0, ()))  # filled by _flush_firsts
            else:
                self._flush_firsts(firsts, position, quaternion, blends)
                pose = self._pose_output(stamp)
                if pose is None:
                    raise RuntimeError(
                        f"the estimator has no state at t = {stamp * 1e-9:.3f} s (too few samples)"
                    )
                position[k], quaternion[k] = pose
                blends.append((float(self._anchor_ns), self._offset) if w != 0.0 else (0.0, (0.0,) * 12))
            end = count if j >= total else max(due[j], k + 1)
            if end > k + 1 and (not keys or tick_list[k + 1] >= keys[-1][0]):
                runs += s[:25]
                runs += (s[_TT], s[_TIMU])
                run_blends.append(len(blends) - 1)
                run_starts.append(k + 1)
                run_ends.append(end)
                if cov_version != self.version:  # row k's state was an older one: the run's is s
                    covariances += _covariance_fields(s)
                    cov_version = self.version
                cov_of[k + 1 : end] = len(covariances) // _COV_SIZE - 1
                self._out_ns = tick_list[end - 1]
                k = end
            else:
                k += 1
        self._flush_firsts(firsts, position, quaternion, blends)
        if runs:
            lengths = np.subtract(run_ends, run_starts)
            run_of = np.repeat(np.arange(len(run_starts)), lengths)  # per row, in row order
            rows = np.arange(len(run_of)) + np.repeat(
                np.asarray(run_starts) - (np.cumsum(lengths) - lengths), lengths
            )
            flat: list[float] = []
            for i, b in enumerate(run_blends):
                anchor, offset = blends[b]
                flat += runs[27 * i : 27 * i + 27]
                flat.append(anchor)
                flat += offset
            table = np.fromiter(flat, dtype=np.float64, count=len(flat)).reshape(len(run_starts), 40)
            # per row, by columns: each column contiguous (the operations run at twice the speed)
            columns = np.ascontiguousarray(table.T)[:, run_of]
            self._predict_runs(columns, ticks[rows], position, quaternion, rows)
        table = np.asarray(covariances, dtype=np.float64).reshape(-1, _COV_SIZE)[cov_of]
        position_std, attitude_std = _predicted_std_columns(
            np.ascontiguousarray(table.T), ticks.astype(np.float64), self._qba, self._qbg
        )
        return position, quaternion, position_std, attitude_std

    def _state_series_per_tick(
        self, deliveries: Sequence[PositionFix | ImuSample], stamps_ns: Sequence[int] | NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`state_series` by :meth:`output` tick by tick: a blend time that changes with the
        learned noise (:data:`BLEND_LEARNED`) is not one the whole-array runs can share."""
        ticks = np.asarray(stamps_ns, dtype=np.int64).tolist()
        due = np.searchsorted(ticks, [d.delivery_ns for d in deliveries], side="left").tolist()
        rows = []
        j, total, add, output = 0, len(deliveries), self.add, self.output
        for k, stamp in enumerate(ticks):
            while j < total and due[j] <= k:
                add(deliveries[j])
                j += 1
            state = output(stamp)
            if state is None:
                raise RuntimeError(
                    f"the estimator has no state at t = {stamp * 1e-9:.3f} s (too few samples)"
                )
            rows.append((*state.position, *state.quaternion, *state.position_std, *state.attitude_std))
        table = np.array(rows, dtype=np.float64).reshape(-1, 13)
        return table[:, 0:3], table[:, 3:7], table[:, 7:10], table[:, 10:13]

    def _flush_firsts(
        self,
        firsts: _Firsts,
        position: NDArray[np.float64],
        quaternion: NDArray[np.float64],
        blends: list[tuple[float, tuple[float, ...]]],
    ) -> None:
        """:meth:`_pose_output` at the gathered stamps, in their order: the raw predictions (and
        the old outputs' predictions at each restart) on whole arrays, then the blend restarts one
        after the other (the same operations; the blend's state left as :meth:`_pose_output`'s)."""
        count = len(firsts.rows)
        if not count:
            return
        w = self._blend_w
        # the states predicted: the blend's before the gathering (its old output's) then each one's
        prior = self._out_state if firsts.kinds[0] != _START else []
        states = [*prior[:25], *prior[_TT : _TT + 2]] if prior else []
        base = 1 if prior else 0
        sources = list(range(base, base + count))  # the raw prediction of each
        times = list(firsts.stamps)
        restarts = []  # per restart: (its index, its old output's row in the predictions)
        last = 0  # the state of the latest restart (its row)
        for i, kind in enumerate(firsts.kinds):
            if kind == _RESTART:
                restarts.append((i, len(sources)))
                sources.append(last)
                times.append(firsts.stamps[i])
            if kind != _KEEP:
                last = base + i
        table = np.fromiter(
            [*states, *firsts.states], dtype=np.float64, count=len(states) + len(firsts.states)
        ).reshape(-1, 27)
        columns = np.ascontiguousarray(table.T)[:, sources]
        p, v, q, r = _predicted_columns(columns, np.asarray(times, dtype=np.float64))
        predicted = np.array([*p, *v, *q, *r]).T.tolist()  # per row (p, v, q, rate): 13 floats
        anchor, offset = self._anchor_ns, self._offset
        old_of = dict(restarts)
        out_p: list[Vector3] = []
        out_q: list[Quaternion4] = []
        for i in range(count):
            stamp, kind = firsts.stamps[i], firsts.kinds[i]
            p0, p1, p2, v0, v1, v2, qx, qy, qz, qw, r0, r1, r2 = predicted[i]
            if kind == _START:  # _output's: the raw prediction, the blend from zero
                anchor, offset = stamp, (0.0,) * 12
                out_p.append((p0, p1, p2))
                out_q.append((qx, qy, qz, qw))
                blends[firsts.slots[i]] = (float(anchor), offset)
                continue
            if kind == _RESTART:  # _restart_pose_blend's
                op0, op1, op2, ov0, ov1, ov2, ox, oy, oz, ow, or0, or1, or2 = predicted[old_of[i]]
                bt = (stamp - anchor) * 1e-9
                decay = _exp_f(-w * bt)
                o0, o1, o2, o3, o4, o5, o6, o7, o8, o9, o10, o11 = offset
                c0, c1, c2 = o3 + w * o0, o4 + w * o1, o5 + w * o2
                c6, c7, c8 = o9 + w * o6, o10 + w * o7, o11 + w * o8
                dp0 = op0 + (o0 + c0 * bt) * decay - p0
                dp1 = op1 + (o1 + c1 * bt) * decay - p1
                dp2 = op2 + (o2 + c2 * bt) * decay - p2
                dv0 = ov0 + (o3 - w * c0 * bt) * decay - v0
                dv1 = ov1 + (o4 - w * c1 * bt) * decay - v1
                dv2 = ov2 + (o5 - w * c2 * bt) * decay - v2
                old_q = _turned_normalised(
                    ox, oy, oz, ow, (o6 + c6 * bt) * decay, (o7 + c7 * bt) * decay, (o8 + c8 * bt) * decay
                )
                dt0, dt1, dt2 = _relative_log((qx, qy, qz, qw), old_q)
                dw0 = or0 + (o9 - w * c6 * bt) * decay - r0
                dw1 = or1 + (o10 - w * c7 * bt) * decay - r1
                dw2 = or2 + (o11 - w * c8 * bt) * decay - r2
                c = self.config
                if _sqrt(dp0**2 + dp1**2 + dp2**2) > c.blend_limit_position:
                    dp0 = dp1 = dp2 = dv0 = dv1 = dv2 = 0.0
                if _sqrt(dt0**2 + dt1**2 + dt2**2) > c.blend_limit_attitude:
                    dt0 = dt1 = dt2 = dw0 = dw1 = dw2 = 0.0
                anchor = stamp
                offset = (dp0, dp1, dp2, dv0, dv1, dv2, dt0, dt1, dt2, dw0, dw1, dw2)
            tau = (stamp - anchor) * 1e-9  # _pose_output's blended output
            decay = _exp_f(-w * tau)
            o = offset
            out_p.append(
                (
                    p0 + (o[0] + (o[3] + w * o[0]) * tau) * decay,
                    p1 + (o[1] + (o[4] + w * o[1]) * tau) * decay,
                    p2 + (o[2] + (o[5] + w * o[2]) * tau) * decay,
                )
            )
            out_q.append(
                _turned_normalised(
                    qx,
                    qy,
                    qz,
                    qw,
                    (o[6] + (o[9] + w * o[6]) * tau) * decay,
                    (o[7] + (o[10] + w * o[7]) * tau) * decay,
                    (o[8] + (o[11] + w * o[8]) * tau) * decay,
                )
            )
            blends[firsts.slots[i]] = (float(anchor), offset)
        position[firsts.rows] = out_p
        quaternion[firsts.rows] = out_q
        self._anchor_ns, self._offset = anchor, offset
        if firsts.restarted is not None:
            self._out_state = firsts.restarted
        firsts.clear()

    def _predict_runs(
        self,
        columns: NDArray[np.float64],
        stamps: NDArray[np.int64],
        position: NDArray[np.float64],
        quaternion: NDArray[np.float64],
        rows: NDArray[np.intp],
    ) -> None:
        """:meth:`output` at ``stamps`` (into ``rows``), each from its run's state and blend
        (``columns`` (40, N), per stamp: the state's first 25 floats, its two times, the blend's anchor
        and offset), as :meth:`_predict` followed by :meth:`_blended`."""
        c = columns
        t = stamps.astype(np.float64)
        tau, since = (t - c[25]) * 1e-9, (t - c[26]) * 1e-9
        h, hs = 0.5 * tau * tau, 0.5 * since * since
        p = [c[i] + c[3 + i] * tau + (c[22 + i] - c[6 + i]) * h for i in range(3)]
        turn = [(c[16 + i] - c[13 + i]) * since + c[19 + i] * hs for i in range(3)]
        q = _normalised(quaternion_product((c[9], c[10], c[11], c[12]), _exp(*turn)))
        w = self._blend_w
        if w != 0.0:
            bt = (t - c[27]) * 1e-9
            decay = np.exp(-w * bt)
            o = c[28:]
            p = [p[i] + (o[i] + (o[3 + i] + w * o[i]) * bt) * decay for i in range(3)]
            blend = [(o[6 + i] + (o[9 + i] + w * o[6 + i]) * bt) * decay for i in range(3)]
            q = _normalised(quaternion_product(q, _exp(*blend)))
        for i in range(3):
            position[rows, i] = p[i]
        for i in range(4):
            quaternion[rows, i] = q[i]

    def kept(self) -> int:
        """Samples in the kept history."""
        return len(self._keys)

    def gyro_bias(self) -> Vector3:
        """[rad/s] the estimated gyro bias (body)."""
        s = self._s
        return (s[_BG], s[_BG + 1], s[_BG + 2])

    def accel_bias_world(self) -> Vector3:
        """[m/s^2] the estimated accelerometer bias as seen in the world frame."""
        s = self._s
        return (s[_BA], s[_BA + 1], s[_BA + 2])


_START, _RESTART, _KEEP = 0, 1, 2  # a gathered output: the blend's first, after a sample, neither


class _Firsts:
    """The first stamps after samples that :meth:`VehicleEstimator.pose_series` gathers for
    ``_flush_firsts``: their rows, stamps, kinds, states (the first 25 floats and the two times)
    and entries in the blends list; ``restarted`` the whole state of the latest restart."""

    def __init__(self) -> None:
        self.rows: list[int] = []
        self.stamps: list[int] = []
        self.kinds: list[int] = []
        self.states: list[float] = []
        self.slots: list[int] = []
        self.restarted: list[float] | None = None

    def add(self, row: int, stamp_ns: int, kind: int, s: list[float], slot: int) -> None:
        self.rows.append(row)
        self.stamps.append(stamp_ns)
        self.kinds.append(kind)
        self.states += s[:25]
        self.states += (s[_TT], s[_TIMU])
        self.slots.append(slot)
        if kind != _KEEP:
            self.restarted = list(s)

    def clear(self) -> None:
        self.__init__()  # type: ignore[misc]


_COV_SIZE = 31  # _covariance_fields: translation (18), attitude (9) covariances, QA, QG, TT, TIMU


def _covariance_fields(s: list[float]) -> list[float]:
    """What :meth:`VehicleEstimator._predicted_std` reads of a state."""
    return [*s[_CT : _CT + 18], *s[_CA : _CA + 9], s[_QA], s[_QG], s[_TT], s[_TIMU]]


def _predicted_std_columns(
    c: NDArray[np.float64], t: NDArray[np.float64], qb: float, qbg: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(position std (N, 3), attitude std (N, 3)) of ``VehicleEstimator._predicted_std`` from
    :func:`_covariance_fields` columns ``c`` (31, N) at stamps ``t`` [ns], the same operations in
    the same order (the axes of an isotropic state hold equal values, so every axis is computed)."""
    tau, since = (t - c[29]) * 1e-9, (t - c[30]) * 1e-9
    ahead = np.maximum(tau, 0.0)
    t2 = ahead * ahead
    t3 = t2 * ahead
    hh = 0.5 * t2
    add_pp = c[27] * t3 / 3.0 + qb * t3 * t2 / 20.0
    position = np.empty((len(t), 3))
    attitude = np.empty((len(t), 3))
    late = np.maximum(since, 0.0)
    add_tt = c[28] * late + qbg * late * late * late / 3.0
    for i in range(3):
        pp, pv, pb, vv, vb, bb = c[6 * i : 6 * i + 6]
        var = pp + 2.0 * ahead * pv - 2.0 * hh * pb + t2 * vv - 2.0 * ahead * hh * vb + hh * hh * bb + add_pp
        position[:, i] = np.sqrt(np.maximum(var, 0.0))
        tt, tb, ab = c[18 + 3 * i : 21 + 3 * i]
        attitude[:, i] = np.sqrt(np.maximum(tt - 2.0 * late * tb + late * late * ab + add_tt, 0.0))
    return position, attitude


def _predicted_columns(c: NDArray[np.float64], t: NDArray[np.float64]) -> tuple[list[Any], ...]:
    """(position, velocity, quaternion, body rate) columns of ``VehicleEstimator._predict`` from
    states ``c`` (27, N: the first 25 floats and the two times) at stamps ``t`` [ns], the same
    operations in the same order."""
    tau, since = (t - c[25]) * 1e-9, (t - c[26]) * 1e-9
    h, hs = 0.5 * tau * tau, 0.5 * since * since
    a = [c[22 + i] - c[6 + i] for i in range(3)]
    r = [c[16 + i] - c[13 + i] for i in range(3)]
    q = _normalised(
        quaternion_product(
            (c[9], c[10], c[11], c[12]), _exp(*(r[i] * since + c[19 + i] * hs for i in range(3)))
        )
    )
    return (
        [c[i] + c[3 + i] * tau + a[i] * h for i in range(3)],
        [c[3 + i] + a[i] * tau for i in range(3)],
        list(q),
        [r[i] + c[19 + i] * since for i in range(3)],
    )


def _predicted_pose(s: list[float], stamp_ns: int) -> tuple[Vector3, Quaternion4, float, float]:
    """(position, quaternion) of the state ``s`` predicted to ``stamp_ns`` by the kinematic model
    (module text), and its two prediction times (tau from the translation's stamp, since from the
    IMU's) [s]: the one prediction of ``_predict``, ``_pose_output`` and the blend's restart."""
    tau = (stamp_ns - s[_TT]) * 1e-9
    since = (stamp_ns - s[_TIMU]) * 1e-9
    h = 0.5 * tau * tau
    hs = 0.5 * since * since
    position = (
        s[0] + s[3] * tau + (s[22] - s[6]) * h,
        s[1] + s[4] * tau + (s[23] - s[7]) * h,
        s[2] + s[5] * tau + (s[24] - s[8]) * h,
    )
    q = _turned_normalised(
        s[9],
        s[10],
        s[11],
        s[12],
        (s[16] - s[13]) * since + s[19] * hs,
        (s[17] - s[14]) * since + s[20] * hs,
        (s[18] - s[15]) * since + s[21] * hs,
    )
    return position, q, tau, since


def _used(variances: Sequence[float]) -> Vector3:
    """A learned or stated variance per axis as the filter takes it: pooled over the axes when they
    agree within a factor 2 (noise_learning.pooled), at least EXACT_VARIANCE."""
    return _floored(_nl.pooled((variances[0], variances[1], variances[2])))


def _floored(variances: Sequence[float]) -> Vector3:
    """Per-axis variances, at least EXACT_VARIANCE (0, unknown, taken as exact)."""
    a, b, c = variances[0], variances[1], variances[2]
    return (
        a if a > EXACT_VARIANCE else EXACT_VARIANCE,
        b if b > EXACT_VARIANCE else EXACT_VARIANCE,
        c if c > EXACT_VARIANCE else EXACT_VARIANCE,
    )


def _direct_update(
    s: list[float], base: int, variance: Sequence[float], iso: float
) -> tuple[float, float, float, float, float, float]:
    """Kalman update of three per-axis (x, d) blocks ``s[base + 3 i : base + 3 i + 3]`` = (xx, xd, dd)
    by a direct measurement of each x with ``variance[i]``; the gains (kx_0..2, kd_0..2). With
    ``iso`` the axes are alike: axis 0 is computed and copied to the others."""
    if iso:
        xx, xd, dd = s[base], s[base + 1], s[base + 2]
        S = xx + variance[0]
        kx, kd = xx / S, xd / S
        s[base : base + 9] = (xx - kx * xx, xd - kx * xd, dd - kd * xd) * 3
        return kx, kx, kx, kd, kd, kd
    gains = []
    for i, j in ((0, base), (1, base + 3), (2, base + 6)):
        xx, xd, dd = s[j], s[j + 1], s[j + 2]
        S = xx + variance[i]
        kx, kd = xx / S, xd / S
        s[j : j + 3] = (xx - kx * xx, xd - kx * xd, dd - kd * xd)
        gains.append((kx, kd))
    (kx0, kd0), (kx1, kd1), (kx2, kd2) = gains
    return kx0, kx1, kx2, kd0, kd1, kd2


def _nis(n0: float, n1: float, n2: float, spread: Vector3, floor: float, iso: float) -> float:
    """The gate's NIS of the innovation ``n`` (module text): per axis ``n_i^2 / (P_i + R_i + floor^2)``
    summed, ``spread`` = ``P_i + R_i``; one denominator when the axes are alike (``iso``)."""
    f2 = floor * floor
    if iso:
        return (n0 * n0 + n1 * n1 + n2 * n2) / (spread[0] + f2)
    return n0 * n0 / (spread[0] + f2) + n1 * n1 / (spread[1] + f2) + n2 * n2 / (spread[2] + f2)


def _turned(ax: float, ay: float, az: float, aw: float, x: float, y: float, z: float) -> Quaternion4:
    """``quaternion_product((ax, ay, az, aw), quaternion_exp(x, y, z))`` in one call: the same
    operations in the same order (the per-sample paths call it several times a sample)."""
    angle = _sqrt(x * x + y * y + z * z)
    if angle < 1e-8:  # quaternion_exp's second-order branch
        bx = 0.5 * x
        by = 0.5 * y
        bz = 0.5 * z
        bw = 1.0 - angle * angle / 8.0
        norm = _sqrt(bx * bx + by * by + bz * bz + bw * bw)
        bx = bx / norm
        by = by / norm
        bz = bz / norm
        bw = bw / norm
    else:
        k = _sin(0.5 * angle) / angle
        bx = k * x
        by = k * y
        bz = k * z
        bw = _cos(0.5 * angle)
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _turned_normalised(
    ax: float, ay: float, az: float, aw: float, x: float, y: float, z: float
) -> Quaternion4:
    """``quaternion_normalised(_turned(ax, ay, az, aw, x, y, z))``, the same operations."""
    qx, qy, qz, qw = _turned(ax, ay, az, aw, x, y, z)
    norm = _sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if qw < 0.0:
        norm = -norm
    return (qx / norm, qy / norm, qz / norm, qw / norm)


def _relative_log(a: Quaternion4, b: Quaternion4) -> Vector3:
    """``quaternion_log(quaternion_product(conjugate(a), b))``: the rotation vector taking ``a`` to
    ``b`` (body axes of ``a``), the same operations."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    ax, ay, az = -ax, -ay, -az
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    w = aw * bw - ax * bx - ay * by - az * bz
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = _sqrt(x * x + y * y + z * z)
    if s < 1e-8:
        k = 2.0 / w if w > 0.0 else 2.0
        return (k * x, k * y, k * z)
    k = 2.0 * _atan2(s, w) / s
    return (k * x, k * y, k * z)


# ----------------------------------------------------------------------------------------------
# Quaternions on arrays (x, y, z, w columns), as the float functions of rotation.py.
# ----------------------------------------------------------------------------------------------

_Columns = tuple[Any, Any, Any, Any]


def _exp(x: NDArray[np.float64], y: NDArray[np.float64], z: NDArray[np.float64]) -> _Columns:
    """:func:`quaternion_exp` per element (its second-order branch below 1e-8 rad too)."""
    angle = np.sqrt(x * x + y * y + z * z)
    small = angle < 1e-8
    safe = np.where(small, 1.0, angle)
    s = np.sin(0.5 * safe) / safe
    out = (s * x, s * y, s * z, np.cos(0.5 * safe))
    if np.any(small):
        q = (0.5 * x, 0.5 * y, 0.5 * z, 1.0 - angle * angle / 8.0)
        norm = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        qx, qy, qz, qw = (np.where(small, qi / norm, oi) for qi, oi in zip(q, out, strict=True))
        out = (qx, qy, qz, qw)
    return out


def _normalised(q: _Columns) -> _Columns:
    """:func:`quaternion_normalised` per element (w >= 0)."""
    norm = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    norm = np.where(q[3] < 0.0, -norm, norm)
    return (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)
