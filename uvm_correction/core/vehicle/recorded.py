"""A recorded dive as the runners use it: the smoothed motion (the truth) and the navigation stream.

Built from plain arrays (the bag reading that makes them is :mod:`uvm_correction.bags.vehicle_bag`),
already in the z-up frames (:mod:`uvm_correction.core.vehicle.frame_convention`) and on the
program's time base (t = 0 where the program starts; stamps in integer nanoseconds).

* :class:`RecordedMotion` stands where a :class:`~uvm_correction.core.vehicle.motion.VehicleMotion`
  stands: ``sample(times)`` gives the position of C, the angles (alpha, beta, gamma) of
  :mod:`uvm_correction.core.rotation` and their first two derivatives, from the non-causal
  smoother (:mod:`uvm_correction.core.vehicle.smoother`) of the recorded poses: the best estimate
  of what the vehicle did.
* :func:`navigation_streams` turns the recorded messages themselves into the estimator's samples,
  with their own stamps, covariances and arrival (log) times: a position fix per pose message and
  an IMU sample per IMU message. Without an IMU stream the pose messages stand for it, as ``cmt``'s
  ``vehicle_input: odometry`` does: orientation, the twist's body rates, and the change of the
  world velocity for the accelerometer (Odometry has none); a pose without twist gets its rates
  and velocity by differencing consecutive messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.rotation import (
    angles_from_quaternion,
    matrix_from_quaternion,
    quaternion_log,
    quaternion_product,
    quaternion_rotate,
    quaternion_rotate_inverse,
)
from uvm_correction.core.vehicle.motion import VehicleSamples
from uvm_correction.core.vehicle.sensor_model import (
    EXACT_VARIANCE,
    GRAVITY,
    NS_PER_S,
    ImuSample,
    PositionFix,
    SensorStreams,
)
from uvm_correction.core.vehicle.smoother import ACCELERATION, RATE, VALUE, SmoothedSeries, smooth

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

FIRST_FORCE_VARIANCE = 1.0
"""[m^2/s^4] the acceleration variance of a pose sample with no previous one to difference (cmt's)."""

DIFFERENCE_TIMEOUT = 0.2
"""[s] a longer interval is not differenced (cmt's ``sensor_timeout``): the next sample starts afresh."""


@dataclass(frozen=True, eq=False)
class PoseRecord:
    """Pose messages (Odometry or PoseStamped) in the z-up frames, stamp order, N >= 2."""

    stamps_ns: IntArray  # (N,) measurement time on the program's time base
    delivery_ns: IntArray  # (N,) arrival (the bag's log time), >= the stamp
    position: FloatArray  # (N, 3) [m] of C, world
    quaternion: FloatArray  # (N, 4) body to world (x, y, z, w)
    position_variance: FloatArray  # (N, 3) [m^2] per axis, > 0
    orientation_variance: FloatArray  # (N, 3) [rad^2] per body axis, > 0
    linear_velocity: FloatArray | None = None  # (N, 3) [m/s] body (Odometry's twist)
    angular_velocity: FloatArray | None = None  # (N, 3) [rad/s] body
    linear_velocity_variance: FloatArray | None = None  # (N, 3) [m^2/s^2]
    angular_velocity_variance: FloatArray | None = None  # (N, 3) [rad^2/s^2]


@dataclass(frozen=True, eq=False)
class ImuRecord:
    """IMU messages in the z-up body frame, stamp order."""

    stamps_ns: IntArray
    delivery_ns: IntArray
    quaternion: FloatArray  # (N, 4) body to world
    orientation_variance: FloatArray  # (N, 3) [rad^2]
    angular_velocity: FloatArray  # (N, 3) [rad/s] body
    rate_variance: FloatArray  # (N, 3)
    specific_force: FloatArray  # (N, 3) [m/s^2] body (linear_acceleration)
    force_variance: FloatArray  # (N, 3)


@dataclass(frozen=True, eq=False)
class RecordedMotion:
    """The smoothed recorded motion; ``sample`` as :meth:`VehicleMotion.sample` (compared by identity)."""

    position: SmoothedSeries  # 3 coordinates, world [m]
    attitude: SmoothedSeries  # alpha, beta, gamma (unwrapped) [rad]

    @property
    def span(self) -> tuple[float, float]:
        """[s] the times it covers (both series)."""
        return (
            max(float(self.position.times[0]), float(self.attitude.times[0])),
            min(float(self.position.times[-1]), float(self.attitude.times[-1])),
        )

    def sample(self, times: ArrayLike) -> VehicleSamples:
        ta = np.atleast_1d(np.asarray(times, dtype=float))
        p, v, a = self.position.evaluate(ta)
        angles, rates, accelerations = self.attitude.evaluate(ta)
        return VehicleSamples(ta, p, v, a, angles, rates, accelerations)


def unwrapped_angles(quaternion: FloatArray) -> FloatArray:
    """(N, 3) (alpha, beta, gamma) of body-to-world quaternions, beta and gamma unwrapped."""
    alpha, beta, gamma = angles_from_quaternion(quaternion)
    return np.stack([alpha, np.unwrap(beta), np.unwrap(gamma)], axis=1)


Measurements = tuple[IntArray, FloatArray, FloatArray]
"""(stamps [ns] (N,), values (N, 3), variances (N, 3)) of one kind of measurement of the 3 coordinates."""


def _merged(
    value: Measurements, others: dict[int, Measurements]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(times [s] (M,), values and variances (M, 3, 3)) of the values and the other kinds (RATE,
    ACCELERATION) measured from the first value's time on, NaN where a kind is not measured."""
    first = int(value[0][0])
    kept = {kind: m for kind, m in others.items()}
    kept[VALUE] = value
    stamps = np.unique(np.concatenate([m[0][m[0] >= first] for m in kept.values()]))
    values = np.full((len(stamps), 3, 3), np.nan)
    variances = np.full((len(stamps), 3, 3), np.nan)
    for kind, (at, v, r) in kept.items():
        keep = at >= first
        rows = np.searchsorted(stamps, at[keep])
        values[rows, :, kind], variances[rows, :, kind] = v[keep], r[keep]
    return stamps / NS_PER_S, values, variances


def recorded_motion(
    position: Measurements,
    attitude: tuple[IntArray, FloatArray, FloatArray],
    velocity: Measurements | None = None,
    acceleration: Measurements | None = None,
) -> RecordedMotion:
    """The smoothed motion from the recorded positions (world), orientations (stamps, quaternions
    (N, 4), variances per body axis) and, where the recording has them, world velocities (a stated
    twist) and world accelerations (an IMU's, ``R f + g``); each in stamp order."""
    others = {kind: m for kind, m in ((RATE, velocity), (ACCELERATION, acceleration)) if m is not None}
    position_series = smooth(*_merged(position, others))
    stamps, quaternion, variance = attitude
    attitude_series = smooth(np.asarray(stamps) / NS_PER_S, unwrapped_angles(quaternion), variance)
    return RecordedMotion(position_series, attitude_series)


def world_acceleration(imu: ImuRecord, gravity: float = GRAVITY) -> Measurements:
    """The IMU's acceleration of C in the world frame, ``R f - g e_z``, and its variance per axis."""
    rotation = matrix_from_quaternion(imu.quaternion)
    acceleration = np.einsum("nij,nj->ni", rotation, imu.specific_force) - np.array([0.0, 0.0, gravity])
    variance = np.repeat(np.max(imu.force_variance, axis=1, keepdims=True), 3, axis=1)
    return imu.stamps_ns, acceleration, variance


def world_velocity(pose: PoseRecord) -> Measurements | None:
    """The twist's velocity of C in the world frame and its variance per axis (None without a twist)."""
    if pose.linear_velocity is None or pose.linear_velocity_variance is None:
        return None
    rotation = matrix_from_quaternion(pose.quaternion)
    velocity = np.einsum("nij,nj->ni", rotation, pose.linear_velocity)
    variance = np.repeat(np.max(pose.linear_velocity_variance, axis=1, keepdims=True), 3, axis=1)
    return pose.stamps_ns, velocity, variance


def _row(values: FloatArray, k: int) -> tuple[float, float, float]:
    x, y, z = values[k].tolist()
    return (x, y, z)


def _quaternion(values: FloatArray, k: int) -> tuple[float, float, float, float]:
    x, y, z, w = values[k].tolist()
    return (x, y, z, w)


def _imu_from_poses(pose: PoseRecord, gravity: float) -> list[ImuSample]:
    """IMU samples standing in for a missing IMU stream (module text)."""
    samples: list[ImuSample] = []
    previous: tuple[int, tuple[float, float, float], tuple[float, float, float, float]] | None = None
    previous_velocity: tuple[float, float, float] | None = None
    for k in range(len(pose.stamps_ns)):
        stamp = int(pose.stamps_ns[k])
        q, p = _quaternion(pose.quaternion, k), _row(pose.position, k)
        dt = math.inf if previous is None else (stamp - previous[0]) / NS_PER_S
        fresh = not 0.0 < dt <= DIFFERENCE_TIMEOUT
        if pose.angular_velocity is not None and pose.angular_velocity_variance is not None:
            rates, rate_variance = _row(pose.angular_velocity, k), _row(pose.angular_velocity_variance, k)
        elif previous is None or fresh:
            rates, rate_variance = (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)
        else:
            turn = quaternion_log(
                quaternion_product((-previous[2][0], -previous[2][1], -previous[2][2], previous[2][3]), q)
            )
            rates = (turn[0] / dt, turn[1] / dt, turn[2] / dt)
            rate_variance = _difference_variance(pose.orientation_variance[k], dt)
        if pose.linear_velocity is not None and pose.linear_velocity_variance is not None:
            velocity: tuple[float, float, float] | None = quaternion_rotate(q, _row(pose.linear_velocity, k))
            velocity_variance = float(np.max(pose.linear_velocity_variance[k]))
        elif previous is None or fresh:
            velocity, velocity_variance = None, math.inf
        else:
            velocity = tuple((p[i] - previous[1][i]) / dt for i in range(3))  # type: ignore[assignment]
            velocity_variance = float(np.max(_difference_variance(pose.position_variance[k], dt)))
        if velocity is None or previous_velocity is None or fresh:
            acceleration, force_variance = (0.0, 0.0, 0.0), FIRST_FORCE_VARIANCE
        else:
            acceleration = tuple((velocity[i] - previous_velocity[i]) / dt for i in range(3))  # type: ignore[assignment]
            force_variance = max(2.0 * velocity_variance / (dt * dt), EXACT_VARIANCE)
        force = quaternion_rotate_inverse(q, (acceleration[0], acceleration[1], acceleration[2] + gravity))
        samples.append(
            ImuSample(
                stamp,
                int(pose.delivery_ns[k]),
                q,
                rates,
                force,
                _row(pose.orientation_variance, k),
                _positive(rate_variance),
                (force_variance, force_variance, force_variance),
            )
        )
        previous, previous_velocity = (stamp, p, q), velocity
    return samples


def _difference_variance(variance: FloatArray | tuple[float, ...], dt: float) -> tuple[float, float, float]:
    """The variance of a difference of two samples of ``variance`` over ``dt``."""
    x, y, z = (2.0 * float(v) / (dt * dt) for v in variance)
    return (x, y, z)


def _positive(values: tuple[float, float, float]) -> tuple[float, float, float]:
    x, y, z = (max(float(v), EXACT_VARIANCE) for v in values)
    return (x, y, z)


def navigation_streams(pose: PoseRecord, imu: ImuRecord | None, gravity: float = GRAVITY) -> SensorStreams:
    """The recorded messages as the estimator's samples (module text), each stream in stamp order."""
    nav = [
        PositionFix(
            int(pose.stamps_ns[k]),
            int(pose.delivery_ns[k]),
            _row(pose.position, k),
            _row(pose.position_variance, k),
            False,
        )
        for k in range(len(pose.stamps_ns))
    ]
    if imu is None:
        return SensorStreams(nav, _imu_from_poses(pose, gravity))
    samples = [
        ImuSample(
            int(imu.stamps_ns[k]),
            int(imu.delivery_ns[k]),
            _quaternion(imu.quaternion, k),
            _row(imu.angular_velocity, k),
            _row(imu.specific_force, k),
            _row(imu.orientation_variance, k),
            _row(imu.rate_variance, k),
            _row(imu.force_variance, k),
        )
        for k in range(len(imu.stamps_ns))
    ]
    return SensorStreams(nav, samples)


@dataclass(frozen=True, eq=False)
class RecordedVehicle:
    """A recorded dive: the truth, the navigation stream and what the reading found (compared by identity)."""

    motion: RecordedMotion
    navigation: SensorStreams
    source: str  # the bag and its topics, for the report
    skipped: dict[str, int] = field(default_factory=dict)  # e.g. {"/odom non-finite": 3}
    gaps: dict[str, tuple[int, float]] = field(default_factory=dict)  # topic: (count, longest [s])
    rates: dict[str, float] = field(default_factory=dict)  # topic: mean rate [Hz] over the window
    stated_position_std: float = 0.0  # [m] the median of the fixes' stated std (per axis)
    stated_attitude_std: float = 0.0  # [rad] the same of the attitude samples
    noise_source: tuple[str, str] = ("", "")  # where the stated position and attitude noise come from

    def direct(self, times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(Pc, quaternion) the correction reads without an estimator: at each time the newest fix
        and attitude sample delivered by then (the first ones before any)."""
        ticks = np.round(np.asarray(times) * NS_PER_S).astype(np.int64)
        nav, imu = self.navigation.nav, self.navigation.imu
        fixes = _newest(np.array([s.delivery_ns for s in nav]), ticks)
        attitudes = _newest(np.array([s.delivery_ns for s in imu]), ticks)
        position = np.array([nav[i].position for i in fixes])
        quaternion = np.array([imu[i].quaternion for i in attitudes])
        return position, quaternion


def _newest(delivery_ns: IntArray, ticks: IntArray) -> NDArray[np.intp]:
    """Per tick, the index of the newest sample delivered by then (deliveries in arrival order)."""
    order = np.argsort(delivery_ns, kind="stable")
    index = np.searchsorted(delivery_ns[order], ticks, side="right") - 1
    return np.asarray(order[np.clip(index, 0, len(order) - 1)])
