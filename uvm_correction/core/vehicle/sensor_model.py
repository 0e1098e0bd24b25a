"""The vehicle's navigation sensors as a seeded, deterministic model: what NS and H report, when.

Two streams, each sampled at its own rate, stamped at the measurement time and
delivered later:

Position fixes (``nav_rate`` [Hz]), world frame [m]
    ``fix = Pc + white + drift + outlier``:

    * ``position_noise`` [m]: white noise, standard deviation per axis and fix;
    * ``position_drift_walk`` [m/sqrt(s)]: a random walk added to every fix
      (``drift += N(0, walk^2 dt)`` per fix, dt the time since the previous fix),
      the slow error of a DVL-aided INS; it is not in the fix's covariance (the
      source does not know it);
    * ``outlier_probability`` [-] per fix and ``outlier_magnitude`` [m]: an acoustic
      (USBL) fix is, with that probability, off by the magnitude in a uniformly
      random direction (multipath, a wrong reply); the covariance does not say so.

    ``position_fix`` names the kind: ``dvl_ins`` (white noise + drift, no outliers)
    or ``usbl`` (white noise + outliers, no drift: an acoustic fix is absolute).

IMU (``gyro_rate`` [Hz]): orientation, body rates, specific force
    * orientation: the true body-to-world quaternion (eq. 4, ROS order x, y, z, w)
      turned by a white rotation vector in the body frame,
      ``q_meas = q * exp(n)``, ``n ~ N(0, attitude_noise^2 I)``: ``attitude_noise``
      [rad] per body axis (the small-angle equivalent of a per-angle noise);
    * body rates [rad/s]: ``omega + b_g + N(0, rate_noise^2)`` per axis, with the
      gyro bias ``b_g`` = a turn-on part drawn once per axis from ``N(0, gyro_bias^2)``
      [rad/s] plus a random walk ``gyro_bias_walk`` [rad/s/sqrt(s)];
    * specific force [m/s^2]: ``R^T (a - g) + b_a + N(0, acceleration_noise^2)`` per
      body axis, ``g = (0, 0, -gravity)`` (so +gravity on body Z at rest), the
      accelerometer bias ``b_a`` = a turn-on part from ``N(0, accel_bias^2)`` [m/s^2]
      plus a random walk ``accel_bias_walk`` [m/s^2/sqrt(s)].

Timing
    A sample of measurement time ``stamp`` is delivered at
    ``stamp + max(0, latency + N(0, latency_jitter^2))`` [s], and never before the
    previous sample of the same stream (a sensor's link keeps its order; the
    streams are independent, so across streams samples arrive out of stamp
    order whenever their delays differ). ``latency`` [s] applies to both streams
    unless ``nav_latency`` or ``gyro_latency`` [s] sets that stream's own.

Each sample carries the variance its source would report: the white noise's
(``EXACT_VARIANCE`` for a noise-free quantity, since zero would mean "unknown"); for the fixes
``stated_position_noise`` replaces the true figure when set (a wrong or missing figure, 0: none),
which the estimator then has to learn past.

Randomness: every error source has its own ``random.Random`` generator derived from
``seed`` (``numpy.random.SeedSequence``), so switching one source on leaves the others'
draws unchanged, and the per-sample class and the whole-stream function give the
same numbers. :class:`SensorModel` is the per-sample form (plain floats, a few
microseconds a sample: the node's timer callbacks); :func:`sensor_streams` runs it over
a vehicle motion for the offline simulator.

Presets: ``config/sensors/<name>.yaml`` (:func:`load_sensor_preset`).
Stamps are integer nanoseconds; durations float seconds. Nothing here depends on ROS.
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from itertools import repeat
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml

from uvm_correction.core.rotation import (
    Quaternion4,
    angular_velocity_body,
    quaternion_exp,
    quaternion_from_angles,
    quaternion_product,
    rotation_matrix,
)
from uvm_correction.core.vehicle.motion import VehicleMotion
from uvm_correction.paths import config_dir

NS_PER_S = 1_000_000_000

EXACT_VARIANCE = 1e-12
"""Variance reported for a noise-free quantity (the value nav_gyro_sim publishes)."""

POSITION_FIX_KINDS = ("dvl_ins", "usbl")
SENSOR_PRESET_DIR = "sensors"
GRAVITY = 9.81
"""[m/s^2] the default gravity of the specific force (WaterProperties' value)."""

Vector3 = tuple[float, float, float]


class SensorParameterError(ValueError):
    """Sensor parameters that cannot be used; the message names the key."""


@dataclass(frozen=True)
class SensorParameters:
    """Rates, delays and error terms of the navigation fixes and the IMU (units in the module text).

    The defaults are the paper's perfect sensors (``config/sensors/paper.yaml``).
    """

    nav_rate: float = 50.0  # [Hz] position fixes
    gyro_rate: float = 100.0  # [Hz] IMU samples (orientation, body rates, specific force)
    position_noise: float = 0.0  # [m] white, std per axis
    attitude_noise: float = 0.0  # [rad] white rotation vector, std per body axis
    rate_noise: float = 0.0  # [rad/s] white, std per body axis
    acceleration_noise: float = 0.0  # [m/s^2] white, std per body axis of the specific force
    gyro_bias: float = 0.0  # [rad/s] std of the turn-on bias per axis
    gyro_bias_walk: float = 0.0  # [rad/s/sqrt(s)]
    accel_bias: float = 0.0  # [m/s^2] std of the turn-on bias per axis
    accel_bias_walk: float = 0.0  # [m/s^2/sqrt(s)]
    position_fix: str = "dvl_ins"  # dvl_ins | usbl
    position_drift_walk: float = 0.0  # [m/sqrt(s)] dvl_ins only
    outlier_probability: float = 0.0  # [-] per fix, usbl only
    outlier_magnitude: float = 0.0  # [m]
    latency: float = 0.0  # [s] delivery delay of both streams
    nav_latency: float | None = None  # [s] the fixes' own delay (None: latency)
    gyro_latency: float | None = None  # [s] the IMU's own delay (None: latency)
    latency_jitter: float = 0.0  # [s] std of each sample's delay
    seed: int = 1
    stated_position_noise: float | None = None  # [m] the std the fixes report (None: position_noise;
    # 0: none, as a PoseStamped): what an integrator tells the estimator, right or wrong

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "position_fix":
                if value not in POSITION_FIX_KINDS:
                    raise SensorParameterError(
                        f"position_fix: {value!r} is not one of {', '.join(POSITION_FIX_KINDS)}"
                    )
                continue
            if f.name == "seed":
                if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                    raise SensorParameterError(f"seed: expected an integer >= 0, got {value!r}")
                continue
            if value is None and f.name in ("nav_latency", "gyro_latency", "stated_position_noise"):
                continue
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise SensorParameterError(f"{f.name}: expected a finite number, got {value!r}")
            object.__setattr__(self, f.name, float(value))
            if f.name in ("nav_rate", "gyro_rate"):
                if not 0.1 <= value <= 2000.0:
                    raise SensorParameterError(f"{f.name}: must be in [0.1, 2000] Hz, got {value!r}")
            elif value < 0.0:
                raise SensorParameterError(f"{f.name}: must be >= 0, got {value!r}")
        if self.outlier_probability > 1.0:
            raise SensorParameterError(f"outlier_probability: must be <= 1, got {self.outlier_probability}")
        if self.position_fix == "dvl_ins" and self.outlier_probability > 0.0:
            raise SensorParameterError(
                "outlier_probability: a dvl_ins fix has no outliers (set position_fix: usbl)"
            )
        if self.position_fix == "usbl" and self.position_drift_walk > 0.0:
            raise SensorParameterError("position_drift_walk: a usbl fix is absolute and does not drift")

    @property
    def nav_delay(self) -> float:
        """[s] the fixes' delivery delay before jitter."""
        return self.latency if self.nav_latency is None else self.nav_latency

    @property
    def gyro_delay(self) -> float:
        """[s] the IMU samples' delivery delay before jitter."""
        return self.latency if self.gyro_latency is None else self.gyro_latency

    @property
    def nav_period_ns(self) -> int:
        return round(NS_PER_S / self.nav_rate)

    @property
    def gyro_period_ns(self) -> int:
        return round(NS_PER_S / self.gyro_rate)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The parameter names, in declaration order."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(
        cls, mapping: Mapping[str, Any], *, base: SensorParameters | None = None
    ) -> SensorParameters:
        """``base`` (default: perfect sensors) with the given keys replaced; unknown keys refused."""
        if not isinstance(mapping, Mapping):
            raise SensorParameterError(
                f"expected a mapping of sensor parameters, got {type(mapping).__name__}"
            )
        allowed = cls.names()
        for key in mapping:
            if key not in allowed:
                raise SensorParameterError(f"{key}: unknown key (allowed: {', '.join(allowed)})")
        values = asdict(base if base is not None else cls())
        values.update(mapping)
        return cls(**values)

    def to_mapping(self) -> dict[str, Any]:
        """Plain data accepted by :meth:`from_mapping`."""
        return asdict(self)


def sensor_preset_path(name: str | Path, base_dir: Path | None = None) -> Path:
    """The file of a preset: a bare name is ``config/sensors/<name>.yaml``, anything else a path
    (relative ones against ``base_dir``, default the current directory)."""
    text = str(name)
    if "/" not in text and not text.endswith((".yaml", ".yml")):
        return config_dir() / SENSOR_PRESET_DIR / f"{text}.yaml"
    path = Path(text)
    if not path.is_absolute() and base_dir is not None and not path.exists():
        path = base_dir / path
    return path


def load_sensor_preset(name: str | Path, base_dir: Path | None = None) -> SensorParameters:
    """Read a preset (see :func:`sensor_preset_path`); SensorParameterError naming the file and key."""
    path = sensor_preset_path(name, base_dir)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise SensorParameterError(f"sensor preset {name!r}: cannot read {path}: {error.strerror}") from None
    except yaml.YAMLError as error:
        raise SensorParameterError(f"sensor preset {path}: malformed YAML: {error}") from None
    try:
        return SensorParameters.from_mapping(data if data is not None else {})
    except (SensorParameterError, TypeError) as error:
        raise SensorParameterError(f"sensor preset {path}: {error}") from None


# --------------------------------------------------------------------------------------------
# Samples.
# --------------------------------------------------------------------------------------------


class PositionFix(NamedTuple):
    """One navigation fix: C's position in the world frame as the NS reports it."""

    stamp_ns: int  # measurement time
    delivery_ns: int  # when it reaches its reader
    position: Vector3  # [m]
    variance: Vector3  # [m^2] reported, per axis
    outlier: bool  # an outlier was added (truth for tests; a real source does not know)


class ImuSample(NamedTuple):
    """One IMU sample: orientation, body rates and specific force at ``stamp_ns``."""

    stamp_ns: int
    delivery_ns: int
    quaternion: Quaternion4  # body to world, (x, y, z, w)
    angular_velocity: Vector3  # [rad/s] body frame
    specific_force: Vector3  # [m/s^2] body frame
    orientation_variance: Vector3  # [rad^2] per body axis
    rate_variance: Vector3  # [(rad/s)^2]
    force_variance: Vector3  # [(m/s^2)^2]


def _variance(std: float) -> Vector3:
    v = std * std if std > 0.0 else EXACT_VARIANCE
    return (v, v, v)


_STREAMS = (
    "nav_noise",
    "nav_drift",
    "nav_outlier",
    "nav_delay",
    "attitude",
    "rate",
    "force",
    "gyro_bias",
    "accel_bias",
    "imu_delay",
)


class SensorModel:
    """The sensors fed the true state one stamp at a time (plain floats; see the module text).

    :meth:`nav` and :meth:`imu` must each be called with non-decreasing stamps (the bias and
    drift walks advance by the time since the previous call of the same stream).
    """

    def __init__(self, params: SensorParameters) -> None:
        self.params = params
        children = np.random.SeedSequence(params.seed).spawn(len(_STREAMS))
        self._rng = {
            name: random.Random(int(child.generate_state(1)[0]))
            for name, child in zip(_STREAMS, children, strict=True)
        }
        p = params
        if p.stated_position_noise is None:  # the truth
            self._position_variance = _variance(p.position_noise)
        else:  # what an integrator states: 0 is nothing (a PoseStamped), the estimator learns it
            stated = p.stated_position_noise * p.stated_position_noise
            self._position_variance = (stated, stated, stated)
        self._orientation_variance = _variance(p.attitude_noise)
        self._rate_variance = _variance(p.rate_noise)
        self._force_variance = _variance(p.acceleration_noise)
        self._gyro_bias = self._turn_on("gyro_bias", p.gyro_bias)
        self._accel_bias = self._turn_on("accel_bias", p.accel_bias)
        self._drift = [0.0, 0.0, 0.0]
        self._last_nav_ns: int | None = None
        self._last_imu_ns: int | None = None
        self._last_nav_delivery = -(2**62)
        self._last_imu_delivery = -(2**62)

    def _turn_on(self, stream: str, std: float) -> list[float]:
        gauss = self._rng[stream].gauss
        return [gauss(0.0, std) for _ in range(3)] if std > 0.0 else [0.0, 0.0, 0.0]

    @property
    def gyro_bias(self) -> Vector3:
        """[rad/s] the gyro bias now (after the last :meth:`imu`)."""
        b = self._gyro_bias
        return (b[0], b[1], b[2])

    @property
    def accel_bias(self) -> Vector3:
        """[m/s^2] the accelerometer bias now."""
        b = self._accel_bias
        return (b[0], b[1], b[2])

    @property
    def drift(self) -> Vector3:
        """[m] the fixes' drift now (after the last :meth:`nav`)."""
        d = self._drift
        return (d[0], d[1], d[2])

    def _delivery(self, stream: str, stamp_ns: int, delay: float, last: int) -> int:
        jitter = self.params.latency_jitter
        if jitter > 0.0:
            delay = max(0.0, delay + self._rng[stream].gauss(0.0, jitter))
        return max(stamp_ns + round(delay * NS_PER_S), last)

    @staticmethod
    def _walk(rng: random.Random, values: list[float], walk: float, dt: float) -> None:
        if walk > 0.0 and dt > 0.0:
            std = walk * math.sqrt(dt)
            gauss = rng.gauss
            values[0] += gauss(0.0, std)
            values[1] += gauss(0.0, std)
            values[2] += gauss(0.0, std)

    def nav(self, stamp_ns: int, position: Vector3) -> PositionFix:
        """The fix of measurement time ``stamp_ns`` of the true position ``position`` [m]."""
        p = self.params
        dt = 0.0 if self._last_nav_ns is None else (stamp_ns - self._last_nav_ns) / NS_PER_S
        self._last_nav_ns = stamp_ns
        x, y, z = position
        if p.position_noise > 0.0:
            gauss, s = self._rng["nav_noise"].gauss, p.position_noise
            x, y, z = x + gauss(0.0, s), y + gauss(0.0, s), z + gauss(0.0, s)
        drift = self._drift
        self._walk(self._rng["nav_drift"], drift, p.position_drift_walk, dt)
        x, y, z = x + drift[0], y + drift[1], z + drift[2]
        outlier = False
        if p.outlier_probability > 0.0:
            rng = self._rng["nav_outlier"]
            if rng.random() < p.outlier_probability:
                outlier = True
                ux, uy, uz = rng.gauss(0.0, 1.0), rng.gauss(0.0, 1.0), rng.gauss(0.0, 1.0)
                scale = p.outlier_magnitude / max(math.sqrt(ux * ux + uy * uy + uz * uz), 1e-12)
                x, y, z = x + scale * ux, y + scale * uy, z + scale * uz
        delivery = self._delivery("nav_delay", stamp_ns, p.nav_delay, self._last_nav_delivery)
        self._last_nav_delivery = delivery
        return PositionFix(stamp_ns, delivery, (x, y, z), self._position_variance, outlier)

    def imu(
        self, stamp_ns: int, quaternion: Quaternion4, angular_velocity: Vector3, specific_force: Vector3
    ) -> ImuSample:
        """The IMU sample of measurement time ``stamp_ns`` of the true orientation (x, y, z, w),
        body rates [rad/s] and specific force [m/s^2] (body frame)."""
        p = self.params
        dt = 0.0 if self._last_imu_ns is None else (stamp_ns - self._last_imu_ns) / NS_PER_S
        self._last_imu_ns = stamp_ns
        q = quaternion
        if p.attitude_noise > 0.0:
            gauss, s = self._rng["attitude"].gauss, p.attitude_noise
            q = quaternion_product(q, quaternion_exp(gauss(0.0, s), gauss(0.0, s), gauss(0.0, s)))
        bg, ba = self._gyro_bias, self._accel_bias
        self._walk(self._rng["gyro_bias"], bg, p.gyro_bias_walk, dt)
        self._walk(self._rng["accel_bias"], ba, p.accel_bias_walk, dt)
        wx, wy, wz = angular_velocity
        wx, wy, wz = wx + bg[0], wy + bg[1], wz + bg[2]
        if p.rate_noise > 0.0:
            gauss, s = self._rng["rate"].gauss, p.rate_noise
            wx, wy, wz = wx + gauss(0.0, s), wy + gauss(0.0, s), wz + gauss(0.0, s)
        fx, fy, fz = specific_force
        fx, fy, fz = fx + ba[0], fy + ba[1], fz + ba[2]
        if p.acceleration_noise > 0.0:
            gauss, s = self._rng["force"].gauss, p.acceleration_noise
            fx, fy, fz = fx + gauss(0.0, s), fy + gauss(0.0, s), fz + gauss(0.0, s)
        delivery = self._delivery("imu_delay", stamp_ns, p.gyro_delay, self._last_imu_delivery)
        self._last_imu_delivery = delivery
        return ImuSample(
            stamp_ns,
            delivery,
            q,
            (wx, wy, wz),
            (fx, fy, fz),
            self._orientation_variance,
            self._rate_variance,
            self._force_variance,
        )


# --------------------------------------------------------------------------------------------
# Whole streams for the offline simulator.
# --------------------------------------------------------------------------------------------


class TrueImu(NamedTuple):
    """The noise-free IMU quantities at a series of times."""

    quaternion: np.ndarray  # (N, 4) (x, y, z, w)
    angular_velocity: np.ndarray  # (N, 3) [rad/s] body
    specific_force: np.ndarray  # (N, 3) [m/s^2] body


def true_imu(motion: VehicleMotion, times: np.ndarray, gravity: float = GRAVITY) -> TrueImu:
    """Orientation, body rates and specific force ``R^T (a - g)`` of the motion at ``times`` [s]."""
    s = motion.sample(times)
    a, b, g = s.angles[:, 0], s.angles[:, 1], s.angles[:, 2]
    rotation = rotation_matrix(a, b, g)
    lifted = s.acceleration + np.array([0.0, 0.0, gravity])
    return TrueImu(
        quaternion_from_angles(a, b, g),
        angular_velocity_body(s.angles, s.angle_rates),
        np.einsum("nji,nj->ni", rotation, lifted),
    )


class SensorStreams(NamedTuple):
    """Both streams of one run, each in stamp order, and everything in delivery order."""

    nav: list[PositionFix]
    imu: list[ImuSample]

    def deliveries(self) -> list[PositionFix | ImuSample]:
        """All samples in delivery order (ties: by stamp, then IMU samples before fixes)."""
        tagged = [(s.delivery_ns, s.stamp_ns, 0, i) for i, s in enumerate(self.imu)]
        tagged += [(s.delivery_ns, s.stamp_ns, 1, i) for i, s in enumerate(self.nav)]
        tagged.sort()
        return [self.imu[i] if kind == 0 else self.nav[i] for _, _, kind, i in tagged]


def stream_stamps(period_ns: int, start_ns: int, end_ns: int) -> list[int]:
    """The stamps ``k * period_ns`` in ``[start_ns, end_ns]`` (a stream's clock is aligned to 0)."""
    first = -((-start_ns) // period_ns)
    last = end_ns // period_ns
    return [k * period_ns for k in range(first, last + 1)]


def sensor_streams(
    params: SensorParameters, motion: VehicleMotion, start: float, end: float, gravity: float = GRAVITY
) -> SensorStreams:
    """Every fix and IMU sample of ``motion`` measured in ``[start, end]`` [s], by :class:`SensorModel`.

    A stream that draws nothing per sample (no white noise, walk, outlier or jitter: the paper's
    perfect sensors) is the truth plus the model's constant biases, delivered its delay later, and is
    built on whole arrays: the same numbers (IEEE sums either way), at a third of the cost."""
    model = SensorModel(params)
    p = params
    start_ns, end_ns = round(start * NS_PER_S), round(end * NS_PER_S)
    nav_stamps = stream_stamps(p.nav_period_ns, start_ns, end_ns)
    imu_stamps = stream_stamps(p.gyro_period_ns, start_ns, end_ns)
    positions = motion.sample(np.array(nav_stamps) / NS_PER_S).position
    truth = true_imu(motion, np.array(imu_stamps) / NS_PER_S, gravity)
    if p.position_noise == p.position_drift_walk == p.outlier_probability == p.latency_jitter == 0.0:
        delay = round(p.nav_delay * NS_PER_S)  # stamps increase: max(stamp + delay, last) is stamp + delay
        fixes = zip(
            nav_stamps,
            [stamp + delay for stamp in nav_stamps],
            _rows(positions + np.array(model.drift)),
            repeat(model._position_variance),
            repeat(False),
        )
        nav = list(map(PositionFix._make, fixes))
    else:
        nav = [model.nav(stamp, x) for stamp, x in zip(nav_stamps, _rows(positions), strict=True)]
    quaternions = _rows(truth.quaternion)
    if p.attitude_noise == p.rate_noise == p.acceleration_noise == 0.0 and (
        p.gyro_bias_walk == p.accel_bias_walk == p.latency_jitter == 0.0
    ):
        delay = round(p.gyro_delay * NS_PER_S)
        samples = zip(
            imu_stamps,
            [stamp + delay for stamp in imu_stamps],
            quaternions,
            _rows(truth.angular_velocity + np.array(model.gyro_bias)),
            _rows(truth.specific_force + np.array(model.accel_bias)),
            repeat(model._orientation_variance),
            repeat(model._rate_variance),
            repeat(model._force_variance),
        )
        imu = list(map(ImuSample._make, samples))
    else:
        imu = [
            model.imu(stamp, q, w, f)
            for stamp, q, w, f in zip(
                imu_stamps,
                quaternions,
                _rows(truth.angular_velocity),
                _rows(truth.specific_force),
                strict=True,
            )
        ]
    return SensorStreams(nav, imu)


def _rows(values: np.ndarray) -> list[Any]:
    """The rows of an (N, k) array as tuples of floats."""
    return list(zip(*values.T.tolist(), strict=True))
