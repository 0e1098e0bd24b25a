"""Time-indexed buffer of the vehicle's measurements, sampled at an arbitrary stamp.

The correction of eq. (2) needs Pc and R at the instant of each program point
P(t). The navigation system (NS) and the gyros (H) deliver them as separate
streams, at their own rates, possibly late. :class:`SensorSync` keeps a short
history of both and answers :meth:`SensorSync.sample_at` for a stamp t:

Position (navigation, world frame [m])
    * t equal to a sample's stamp: that sample (:attr:`SampleMode.EXACT`);
    * t bracketed by two samples: linear interpolation (exact for motion that is
      linear in time);
    * t after the newest sample by at most ``max_extrapolation`` [s]: linear
      extrapolation from the newest two samples (one sample is not enough).

Attitude (gyros: quaternion (x, y, z, w) of eq. 4 body-to-world, body rates [rad/s])
    * t bracketed: spherical linear interpolation (slerp, shortest arc) of the
      quaternion, linear interpolation of the angular velocity;
    * t after the newest sample by at most ``max_extrapolation``: the newest
      attitude integrated with the newest body rate held constant,
      ``q(t) = q_n * exp(omega_n (t - t_n) / 2)`` (right product: body rates),
      the rate itself held.

Otherwise the channel gives no value and a :class:`Failure` with a reason:
no samples yet, data older than ``timeout`` relative to t (stale), t before the
oldest kept sample, t beyond the extrapolation bound, or too few samples to
extrapolate. Ages are ``(t - newest stamp)`` in seconds, so a positive age is
how long ago the newest sample was taken; a negative age means data newer
than t exists.

Samples must arrive in strictly increasing stamp order per channel; an older
or equal stamp is refused with a reason (never silently reordered), as are
non-finite values and quaternions whose norm is not within
:data:`QUATERNION_NORM_TOLERANCE` of 1 (zero-norm included). Accepted
quaternions are normalised (:func:`repair_quaternion` is the same rule with
its outcome spelled out, for the nodes' input checks: unit, repaired, or
refused with a reason). The history keeps samples no older than
``history`` [s] before the newest one (at least two, at most ``max_samples``).

Time stamps are integer nanoseconds; durations are float seconds. Nothing here
depends on ROS.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.rotation import integrate_body_rate, matrix_from_quaternion, slerp
from uvm_correction.core.rotation import (  # re-exported: the quaternion helpers' old home
    quaternion_from_rotation_vector as quaternion_from_rotation_vector,
)
from uvm_correction.core.vehicle.pose_at import Policy, Where, bracket
from uvm_correction.core.vehicle.stamp_check import seconds_text

FloatArray = NDArray[np.float64]

NS_PER_S = 1_000_000_000

QUATERNION_NORM_TOLERANCE = 0.01
"""A quaternion is accepted when ``| |q| - 1 |`` is at most this; it is then normalised."""

QUATERNION_UNIT_TOLERANCE = 1e-6
"""Below this ``| |q| - 1 |`` a quaternion counts as unit: rounding (float32 sources), not a repair."""


class SampleMode(Enum):
    """How a value at the requested stamp was obtained."""

    EXACT = "exact"
    INTERPOLATED = "interpolated"
    EXTRAPOLATED = "extrapolated"


class Failure(Enum):
    """Why a channel gave no value at the requested stamp."""

    NO_DATA = "no samples"
    STALE = "newest sample older than the timeout"
    BEFORE_HISTORY = "stamp before the oldest kept sample"
    EXTRAPOLATION_LIMIT = "stamp beyond the extrapolation bound"
    TOO_FEW_SAMPLES = "too few samples to extrapolate"


@dataclass(frozen=True)
class Admission:
    """Result of offering a sample to a buffer: accepted, or refused with a reason."""

    accepted: bool
    reason: str = ""


@dataclass(frozen=True)
class ChannelResult:
    """One channel at one stamp: ``values`` when ok, else a failure and its reason.

    ``values`` is ``(position,)`` for the position channel and
    ``(quaternion, angular_velocity)`` for the attitude channel.
    """

    mode: SampleMode | None
    failure: Failure | None
    reason: str
    age_s: float | None
    values: tuple[FloatArray, ...] = ()

    @property
    def ok(self) -> bool:
        """True when the channel has a value at the stamp."""
        return self.failure is None


@dataclass(frozen=True)
class VehicleEstimate:
    """Measured vehicle state at one stamp: Pc (world) and R (eq. 4) as a quaternion."""

    stamp_ns: int
    position: FloatArray
    quaternion: FloatArray
    angular_velocity: FloatArray
    position_mode: SampleMode
    attitude_mode: SampleMode
    position_age_s: float
    attitude_age_s: float

    def rotation(self) -> FloatArray:
        """Body-to-world rotation matrix R of eq. (4)."""
        return matrix_from_quaternion(self.quaternion)


@dataclass(frozen=True)
class SyncResult:
    """Both channels at one stamp; ``estimate`` is None unless both are ok."""

    stamp_ns: int
    position: ChannelResult
    attitude: ChannelResult
    estimate: VehicleEstimate | None = field(default=None)

    @property
    def ok(self) -> bool:
        """True when both channels gave a value."""
        return self.estimate is not None

    @property
    def reason(self) -> str:
        """Empty when ok, else the failing channels' reasons joined by '; '."""
        channels = (("position", self.position), ("attitude", self.attitude))
        return "; ".join(f"{name}: {c.reason}" for name, c in channels if not c.ok)


# --------------------------------------------------------------------------------------------
# Quaternion checks (the interpolation helpers are in rotation.py).
# --------------------------------------------------------------------------------------------


def check_quaternion(quaternion: ArrayLike, tolerance: float = QUATERNION_NORM_TOLERANCE) -> str:
    """Empty string if ``quaternion`` is finite with norm within ``tolerance`` of 1, else a reason."""
    return _quaternion_problem(_floats(quaternion), tolerance)


def _quaternion_problem(values: list[float], tolerance: float) -> str:
    """:func:`check_quaternion` of a quaternion already flattened to plain floats."""
    if len(values) != 4:
        return f"quaternion must have 4 elements, got {len(values)}"
    if not all(map(math.isfinite, values)):
        return f"quaternion is not finite: {values}"
    norm = math.hypot(*values)
    if abs(norm - 1.0) > tolerance:
        return f"quaternion norm {norm:.6g} is not 1 (tolerance {tolerance:g}): {values}"
    return ""


def _floats(value: ArrayLike) -> list[float]:
    """``value`` flattened to plain floats: the per-sample checks on them are cheaper than numpy's."""
    values: list[float] = np.asarray(value, dtype=float).reshape(-1).tolist()
    return values


@dataclass(frozen=True)
class QuaternionRepair:
    """Outcome of :func:`repair_quaternion`: the unit quaternion to use, or None and why not."""

    quaternion: FloatArray | None
    norm: float
    repaired: bool
    """True if the norm was off by more than rounding and the quaternion was normalised."""
    reason: str
    """Why it was refused, or what the repair did; empty for a unit quaternion."""


def repair_quaternion(
    quaternion: ArrayLike, tolerance: float = QUATERNION_NORM_TOLERANCE
) -> QuaternionRepair:
    """Normalise a near-unit quaternion; refuse a non-finite, zero or clearly non-unit one.

    A norm within ``tolerance`` of 1 is a sloppy source (rounded, or renormalised
    too seldom) and its direction is still the rotation it meant; further off, the
    direction cannot be trusted, and a zero quaternion is no rotation at all.
    """
    values = _floats(quaternion)
    if len(values) != 4:
        return QuaternionRepair(None, math.nan, False, f"quaternion must have 4 elements, got {len(values)}")
    if not all(map(math.isfinite, values)):
        return QuaternionRepair(None, math.nan, False, f"quaternion is not finite: {values}")
    norm = math.hypot(*values)
    if norm == 0.0:
        return QuaternionRepair(None, norm, False, "zero quaternion (no rotation)")
    deviation = abs(norm - 1.0)
    if deviation > tolerance:
        return QuaternionRepair(
            None, norm, False, f"quaternion norm {norm:.6g} is not 1 (tolerance {tolerance:g})"
        )
    repaired = deviation > QUATERNION_UNIT_TOLERANCE
    reason = f"quaternion norm {norm:.9g} normalised to 1" if repaired else ""
    return QuaternionRepair(np.array(values) / norm, norm, repaired, reason)


def _seconds(ns: int) -> str:
    return seconds_text(ns)


# --------------------------------------------------------------------------------------------
# Buffers.
# --------------------------------------------------------------------------------------------


class _Channel:
    """Stamps and value rows of one stream, strictly increasing in stamp."""

    def __init__(self, name: str, history: float, max_samples: int) -> None:
        if not (history > 0.0 and math.isfinite(history)):
            raise ValueError(f"history must be a positive number of seconds, got {history!r}")
        if max_samples < 2:
            raise ValueError(f"max_samples must be at least 2, got {max_samples!r}")
        self.name = name
        self.history_ns = round(history * NS_PER_S)
        self.max_samples = int(max_samples)
        self.stamps: list[int] = []
        self.rows: list[tuple[FloatArray, ...]] = []

    def __len__(self) -> int:
        return len(self.stamps)

    @property
    def newest_stamp_ns(self) -> int | None:
        return self.stamps[-1] if self.stamps else None

    def age_s(self, stamp_ns: int) -> float | None:
        newest = self.newest_stamp_ns
        return None if newest is None else (int(stamp_ns) - newest) / NS_PER_S

    def admit(self, stamp_ns: int, row: tuple[FloatArray, ...]) -> Admission:
        stamp_ns = int(stamp_ns)
        newest = self.newest_stamp_ns
        if newest is not None and stamp_ns <= newest:
            what = "duplicate" if stamp_ns == newest else "out of order"
            return Admission(
                False,
                f"{self.name} sample at {_seconds(stamp_ns)} refused ({what}): "
                f"not newer than the newest kept sample at {_seconds(newest)}",
            )
        self.stamps.append(stamp_ns)
        self.rows.append(row)
        self._prune()
        return Admission(True)

    def _prune(self) -> None:
        oldest_kept = self.stamps[-1] - self.history_ns
        drop = bisect.bisect_left(self.stamps, oldest_kept)
        drop = max(drop, len(self.stamps) - self.max_samples)
        drop = min(drop, len(self.stamps) - 2)
        if drop > 0:
            del self.stamps[:drop]
            del self.rows[:drop]

    def clear(self) -> None:
        self.stamps.clear()
        self.rows.clear()

    def locate(
        self, stamp_ns: int, max_extrapolation_ns: int, timeout_ns: int | None
    ) -> tuple[str, int, ChannelResult | None]:
        """Where ``stamp_ns`` falls: ("exact"|"between"|"after", index, None) or a failure result."""
        age = self.age_s(stamp_ns)
        if not self.stamps:
            return "", -1, ChannelResult(None, Failure.NO_DATA, f"no {self.name} samples yet", None)
        newest = self.stamps[-1]
        if timeout_ns is not None and stamp_ns - newest > timeout_ns:
            return (
                "",
                -1,
                ChannelResult(
                    None,
                    Failure.STALE,
                    f"newest {self.name} sample is {age:.3f} s older than the stamp "
                    f"(timeout {timeout_ns / NS_PER_S:g} s)",
                    age,
                ),
            )
        found = bracket(self.stamps, stamp_ns, max_extrapolation_ns, Policy.REFUSE)
        if found.where is Where.BEFORE:
            return (
                "",
                -1,
                ChannelResult(
                    None,
                    Failure.BEFORE_HISTORY,
                    f"stamp {_seconds(stamp_ns)} is before the oldest kept {self.name} sample "
                    f"at {_seconds(self.stamps[0])}",
                    age,
                ),
            )
        if found.where is Where.BEYOND:
            return (
                "",
                -1,
                ChannelResult(
                    None,
                    Failure.EXTRAPOLATION_LIMIT,
                    f"newest {self.name} sample is {age:.3f} s older than the stamp "
                    f"(extrapolation limited to {max_extrapolation_ns / NS_PER_S:g} s)",
                    age,
                ),
            )
        where = {Where.EXACT: "exact", Where.BETWEEN: "between", Where.AFTER: "after"}[found.where]
        return where, found.j, None


class SensorSync:
    """Navigation positions and gyro attitudes, sampled together at any stamp.

    ``max_extrapolation`` [s]: how far past the newest sample a channel may be
    extrapolated. ``timeout`` [s] (or None): a channel whose newest sample is
    older than this relative to the requested stamp is stale. ``history`` [s]:
    how much data is kept behind the newest sample.
    """

    def __init__(
        self,
        *,
        max_extrapolation: float = 0.05,
        timeout: float | None = None,
        history: float = 2.0,
        max_samples: int = 10_000,
    ) -> None:
        self._position = _Channel("position", history, max_samples)
        self._attitude = _Channel("attitude", history, max_samples)
        self.max_extrapolation = max_extrapolation
        self.timeout = timeout

    # -- settings -----------------------------------------------------------------------------

    @property
    def max_extrapolation(self) -> float:
        """Extrapolation bound [s]."""
        return self._max_extrapolation_ns / NS_PER_S

    @max_extrapolation.setter
    def max_extrapolation(self, seconds: float) -> None:
        if not (seconds >= 0.0 and math.isfinite(seconds)):
            raise ValueError(f"max_extrapolation must be >= 0 s, got {seconds!r}")
        self._max_extrapolation_ns = round(seconds * NS_PER_S)

    @property
    def timeout(self) -> float | None:
        """Staleness timeout [s] or None (no timeout)."""
        return None if self._timeout_ns is None else self._timeout_ns / NS_PER_S

    @timeout.setter
    def timeout(self, seconds: float | None) -> None:
        if seconds is not None and not (seconds > 0.0 and math.isfinite(seconds)):
            raise ValueError(f"timeout must be > 0 s or None, got {seconds!r}")
        self._timeout_ns = None if seconds is None else round(seconds * NS_PER_S)

    # -- input --------------------------------------------------------------------------------

    def add_position(self, stamp_ns: int, position: ArrayLike) -> Admission:
        """Offer a navigation sample: Pc [m] in the world frame at ``stamp_ns``."""
        p = _floats(position)
        if len(p) != 3:
            return Admission(False, f"position must have 3 elements, got {len(p)}")
        if not all(map(math.isfinite, p)):
            return Admission(False, f"position is not finite: {p}")
        return self._position.admit(stamp_ns, (np.array(p),))

    def add_attitude(self, stamp_ns: int, quaternion: ArrayLike, angular_velocity: ArrayLike) -> Admission:
        """Offer a gyro sample: R of eq. (4) as (x, y, z, w) and body rates [rad/s]."""
        q = _floats(quaternion)
        reason = _quaternion_problem(q, QUATERNION_NORM_TOLERANCE)
        if reason:
            return Admission(False, reason)
        w = _floats(angular_velocity)
        if len(w) != 3:
            return Admission(False, f"angular velocity must have 3 elements, got {len(w)}")
        if not all(map(math.isfinite, w)):
            return Admission(False, f"angular velocity is not finite: {w}")
        scale = (1.0 if q[3] >= 0.0 else -1.0) / math.hypot(*q)  # unit, w >= 0 (canonical)
        return self._attitude.admit(stamp_ns, (np.array(q) * scale, np.array(w)))

    def clear(self) -> None:
        """Forget all samples (e.g. after the clock jumped back)."""
        self._position.clear()
        self._attitude.clear()

    # -- state --------------------------------------------------------------------------------

    @property
    def position_count(self) -> int:
        """Number of kept navigation samples."""
        return len(self._position)

    @property
    def attitude_count(self) -> int:
        """Number of kept gyro samples."""
        return len(self._attitude)

    @property
    def newest_position_stamp_ns(self) -> int | None:
        """Stamp of the newest navigation sample, or None."""
        return self._position.newest_stamp_ns

    @property
    def newest_attitude_stamp_ns(self) -> int | None:
        """Stamp of the newest gyro sample, or None."""
        return self._attitude.newest_stamp_ns

    def ages(self, stamp_ns: int) -> dict[str, float | None]:
        """``{"position": age, "attitude": age}`` [s] relative to ``stamp_ns`` (None: no data)."""
        return {"position": self._position.age_s(stamp_ns), "attitude": self._attitude.age_s(stamp_ns)}

    # -- output -------------------------------------------------------------------------------

    def _locate(self, ch: _Channel, stamp_ns: int) -> tuple[str, int, float, ChannelResult | None]:
        """:meth:`_Channel.locate` with this buffer's bounds, and the age [s] of the newest sample."""
        where, i, failure = ch.locate(int(stamp_ns), self._max_extrapolation_ns, self._timeout_ns)
        age = ch.age_s(stamp_ns)
        return where, i, math.nan if age is None else age, failure

    def position_at(self, stamp_ns: int) -> ChannelResult:
        """Pc at ``stamp_ns``: exact, interpolated, extrapolated, or a failure."""
        ch = self._position
        where, i, age, failure = self._locate(ch, stamp_ns)
        if failure is not None:
            return failure
        if where == "exact":
            return ChannelResult(SampleMode.EXACT, None, "", age, (ch.rows[i][0].copy(),))
        if where == "between":
            t0, t1 = ch.stamps[i - 1], ch.stamps[i]
            fraction = (stamp_ns - t0) / (t1 - t0)
            p0, p1 = ch.rows[i - 1][0], ch.rows[i][0]
            return ChannelResult(SampleMode.INTERPOLATED, None, "", age, (p0 + fraction * (p1 - p0),))
        if len(ch) < 2:
            return ChannelResult(
                None, Failure.TOO_FEW_SAMPLES, "one position sample: two are needed to extrapolate", age
            )
        t0, t1 = ch.stamps[-2], ch.stamps[-1]
        p0, p1 = ch.rows[-2][0], ch.rows[-1][0]
        velocity = (p1 - p0) / ((t1 - t0) / NS_PER_S)
        return ChannelResult(SampleMode.EXTRAPOLATED, None, "", age, (p1 + velocity * age,))

    def attitude_at(self, stamp_ns: int) -> ChannelResult:
        """(quaternion, body rate) at ``stamp_ns``: exact, slerp, integrated, or a failure."""
        ch = self._attitude
        where, i, age, failure = self._locate(ch, stamp_ns)
        if failure is not None:
            return failure
        if where == "exact":
            q, w = ch.rows[i]
            return ChannelResult(SampleMode.EXACT, None, "", age, (q.copy(), w.copy()))
        if where == "between":
            t0, t1 = ch.stamps[i - 1], ch.stamps[i]
            fraction = (stamp_ns - t0) / (t1 - t0)
            (q0, w0), (q1, w1) = ch.rows[i - 1], ch.rows[i]
            return ChannelResult(
                SampleMode.INTERPOLATED, None, "", age, (slerp(q0, q1, fraction), w0 + fraction * (w1 - w0))
            )
        q, w = ch.rows[-1]
        return ChannelResult(
            SampleMode.EXTRAPOLATED, None, "", age, (integrate_body_rate(q, w, age), w.copy())
        )

    def sample_at(self, stamp_ns: int) -> SyncResult:
        """Both channels at ``stamp_ns``; ``result.estimate`` is None (with reasons) unless both are ok."""
        stamp_ns = int(stamp_ns)
        position = self.position_at(stamp_ns)
        attitude = self.attitude_at(stamp_ns)
        if not (position.ok and attitude.ok):
            return SyncResult(stamp_ns, position, attitude)
        assert position.mode is not None and attitude.mode is not None
        assert position.age_s is not None and attitude.age_s is not None
        estimate = VehicleEstimate(
            stamp_ns=stamp_ns,
            position=position.values[0],
            quaternion=attitude.values[0],
            angular_velocity=attitude.values[1],
            position_mode=position.mode,
            attitude_mode=attitude.mode,
            position_age_s=position.age_s,
            attitude_age_s=attitude.age_s,
        )
        return SyncResult(stamp_ns, position, attitude, estimate)
