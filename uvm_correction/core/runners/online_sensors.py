"""The sensor model and the vehicle-state estimator run alongside a free vehicle, tick by tick.

On a prescribed vehicle the sensor streams are drawn from the motion law for the whole run at
once (:func:`~uvm_correction.core.vehicle.sensor_model.sensor_streams`); a free vehicle's
motion exists only as the engine makes it, so here each fix and IMU sample is measured at its
stamp from the engine's state at that tick (the same :class:`SensorModel`, the same order of
draws per stream), queued, and handed to the :class:`VehicleEstimator` once its delivery time
(stamp + delay + jitter) has come, in delivery order (ties: stamp, then IMU before fixes, as
:meth:`SensorStreams.deliveries`). The estimator's smoothed pose at the tick is what the
correction reads.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from uvm_correction.core.rotation import canonical_quaternion, matrix_from_quaternion
from uvm_correction.core.vehicle.estimator import (
    EstimatorConfig,
    VehicleEstimator,
    loop_safe_angular_jerk_psd,
)
from uvm_correction.core.vehicle.sensor_model import (
    ImuSample,
    PositionFix,
    SensorModel,
    SensorParameters,
)

FloatArray = NDArray[np.float64]


def quaternion_xyzw(rotation: FloatArray) -> tuple[float, float, float, float]:
    """The (x, y, z, w), w >= 0, of a body-to-world rotation matrix."""
    r = rotation
    w = 0.5 * np.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2]))
    if w > 1e-6:
        q = np.array(
            [(r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w), w]
        )
    else:  # a half turn: from the largest diagonal entry
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(max(0.0, 1.0 + r[i, i] - r[j, j] - r[k, k]))
        q = np.zeros(4)
        q[i], q[j], q[k], q[3] = (
            0.25 * s,
            (r[j, i] + r[i, j]) / s,
            (r[k, i] + r[i, k]) / s,
            (r[k, j] - r[j, k]) / s,
        )
    c = canonical_quaternion(q / np.linalg.norm(q))
    return (float(c[0]), float(c[1]), float(c[2]), float(c[3]))


@dataclass
class OnlineSensors:
    """Sensors and estimator on the engine's truth (module text)."""

    params: SensorParameters
    gravity: float
    blend_time: float | None = None
    model: SensorModel = field(init=False)
    estimator: VehicleEstimator = field(init=False)

    def __post_init__(self) -> None:
        self.model = SensorModel(self.params)
        changes: dict[str, float] = {} if self.blend_time is None else {"blend_time": self.blend_time}
        changes["angular_jerk_psd"] = loop_safe_angular_jerk_psd(
            self.params, EstimatorConfig().angular_jerk_psd
        )
        self.estimator = VehicleEstimator(
            EstimatorConfig.for_sensors(self.params, gravity=self.gravity, **changes)
        )
        self._queue: list[tuple[int, int, int, int, PositionFix | ImuSample]] = []
        self._count = 0
        self._next_nav: int | None = None
        self._next_imu: int | None = None

    def _first(self, period_ns: int, tick_ns: int) -> int:
        return -((-tick_ns) // period_ns) * period_ns

    def measure(
        self,
        tick_ns: int,
        position: FloatArray,
        rotation: FloatArray,
        rate_body: FloatArray,
        force_body: FloatArray,
    ) -> None:
        """The samples whose stamp is this tick, from the engine's state at it."""
        p = self.params
        if self._next_nav is None or self._next_imu is None:
            self._next_nav, self._next_imu = (
                self._first(p.nav_period_ns, tick_ns),
                self._first(p.gyro_period_ns, tick_ns),
            )
        while self._next_imu <= tick_ns:
            sample = self.model.imu(
                self._next_imu,
                quaternion_xyzw(rotation),
                (float(rate_body[0]), float(rate_body[1]), float(rate_body[2])),
                (float(force_body[0]), float(force_body[1]), float(force_body[2])),
            )
            self._push(sample, 0)
            self._next_imu += p.gyro_period_ns
        while self._next_nav <= tick_ns:
            fix = self.model.nav(self._next_nav, (float(position[0]), float(position[1]), float(position[2])))
            self._push(fix, 1)
            self._next_nav += p.nav_period_ns

    def _push(self, sample: PositionFix | ImuSample, kind: int) -> None:
        heapq.heappush(self._queue, (sample.delivery_ns, sample.stamp_ns, kind, self._count, sample))
        self._count += 1

    def pose(self, tick_ns: int) -> tuple[FloatArray, FloatArray] | None:
        """Hand over what has been delivered by ``tick_ns``; the estimate at it (None before any)."""
        while self._queue and self._queue[0][0] <= tick_ns:
            self.estimator.add(heapq.heappop(self._queue)[4])
        state = self.estimator.output(tick_ns)
        if state is None:
            return None
        return np.array(state.position, dtype=float), matrix_from_quaternion(np.array(state.quaternion))
