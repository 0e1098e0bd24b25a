"""CMT's correction law: eq. (2) weighted by how well the vehicle state is known ("never worse").

With ``sigma`` the estimate's 3-D std at the target (position std and attitude std times the
lever from C to the target) and ``d`` the size of the full correction ``|R^T (P - Pc) - P|``,
the corrected target is ``P + w (R^T (P - Pc) - P)`` with ``w = d^2 / (d^2 + sigma^2)``: the
weight that minimises the expected squared error of the target (1 to 1e-3 when the estimate
is good). The weight moves by at most :data:`WEIGHT_RATE` per second, so that a jump of the
estimate's std (a re-initialised filter) never turns into a jump of the target, and then
follows through a critically damped second-order filter of time constant
:data:`WEIGHT_SMOOTHING` (both poles at ``-1/WEIGHT_SMOOTHING``), so that neither does a kink: the
std falls at every fix and rises between them, and the rate limit alone turned that into steps
of the target's velocity (0.2 m/s at a 0.1 m correction), which saturated a motor offline with
``usbl``. The filter's impulse response is positive, so it keeps the rate limit. Below
:data:`WEIGHT_WARN` the correction is reported as uncertain.

One law for every runner: ``cmt`` applies it target by target (:meth:`CorrectionLaw.apply`),
the offline simulator and the envelope on a whole run (:func:`weighted_series`), both through
:meth:`CorrectionWeight.update`. Units SI, stamps integer nanoseconds, world frame in, body
frame out (as :func:`~uvm_correction.core.correction.transform.correct`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.correction.transform import correct

NS_PER_S = 1_000_000_000

WEIGHT_RATE = 2.0
"""[1/s] fastest change of the correction weight: from corrected to uncorrected is ~0.1 m of target."""

WEIGHT_WARN = 0.9
"""Below this correction weight (uncertain vehicle state) the correction is reported as uncertain."""

WEIGHT_SMOOTHING = 0.02
"""[s] time constant of the weight's smoothing (module text): a lag of ~0.04 s behind the std (0.05 s
let a cmt test's weight, rising after the start, lag 1 mm of correction at 0.5 s)."""

RAMP_WINDOW = 0.1
"""[s] the weight is ramping (not merely following the noise) when its rate limit held it on every
target of this long a window (a change of 0.2 or more at WEIGHT_RATE; noise moves the unlimited
weight both ways and is clipped now and then, not for a whole window)."""


def uncertainty2(position_std: Sequence[float], attitude_std: Sequence[float], lever: float) -> float:
    """[m^2] sigma^2 of the module text: the position variance plus the attitude's at ``lever`` [m]."""
    p = position_std[0] ** 2 + position_std[1] ** 2 + position_std[2] ** 2
    a = attitude_std[0] ** 2 + attitude_std[1] ** 2 + attitude_std[2] ** 2
    return p + lever * lever * a


def target_weight(d2: float, sigma2: float) -> float:
    """The unlimited weight ``d^2 / (d^2 + sigma^2)`` (1 when there is nothing to correct)."""
    return d2 / (d2 + sigma2) if d2 > 0.0 else 1.0


class CorrectionWeight:
    """The rate-limited, smoothed weight of one stream of targets (non-decreasing stamps)."""

    def __init__(self, rate: float = WEIGHT_RATE, smoothing: float = WEIGHT_SMOOTHING) -> None:
        if not (rate > 0.0 and smoothing >= 0.0):
            raise ValueError(
                f"weight rate must be > 0 [1/s] and smoothing >= 0 [s], got {rate!r}, {smoothing!r}"
            )
        self.rate = rate
        self._w = 1.0 / smoothing if smoothing > 0.0 else 0.0
        self.weight = 1.0
        """The weight applied to the last target."""
        self.target = 1.0
        """The unlimited weight of the last target."""
        self.limited = 1.0
        """The rate-limited weight of the last target (the smoothing's input)."""
        self._rate = 0.0  # [1/s] the smoothed weight's rate
        self.stamp_ns: int | None = None
        self.limited_since_ns: int | None = None
        """Stamp from which the rate limit held every target back (None: it did not hold the last)."""

    def update(self, stamp_ns: int, d2: float, sigma2: float) -> float:
        """The weight for a target at ``stamp_ns`` with correction ``d2`` and uncertainty ``sigma2`` [m^2]."""
        wanted = target_weight(d2, sigma2)
        limited = wanted
        weight, rate = wanted, 0.0
        if self.stamp_ns is not None:
            dt = max(0.0, (stamp_ns - self.stamp_ns) / NS_PER_S)
            step_max = self.rate * dt
            limited = min(max(wanted, self.limited - step_max), self.limited + step_max)
            weight, rate = limited, 0.0
            w = self._w
            if w > 0.0:  # the critically damped follower of ``limited`` over dt (exact for a held input)
                e0, v0 = self.weight - limited, self._rate
                c = v0 + w * e0
                decay = math.exp(-w * dt)
                weight = limited + (e0 + c * dt) * decay
                rate = (v0 - w * c * dt) * decay
        if limited != wanted:
            if self.limited_since_ns is None:
                self.limited_since_ns = stamp_ns
        else:
            self.limited_since_ns = None
        self.stamp_ns, self.target, self.limited = stamp_ns, wanted, limited
        self.weight, self._rate = weight, rate
        return weight

    def ramping(self, window: float = RAMP_WINDOW) -> bool:
        """True while the rate limit has held every target for ``window`` [s]: the weight is on
        its way to a new level (a jump of the std), not following the noise around its level."""
        since, last = self.limited_since_ns, self.stamp_ns
        return since is not None and last is not None and (last - since) >= window * NS_PER_S


class Weighted(NamedTuple):
    """One corrected target and the numbers behind it."""

    target: NDArray[np.float64]  # [m] body frame, the weighted P*
    weight: float  # [-] applied
    target_weight: float  # [-] unlimited
    sigma: float  # [m] the estimate's 3-D std at the target
    correction: float  # [m] |R^T (P - Pc) - P|, the full correction's size

    @property
    def uncertain(self) -> bool:
        """True when the weight is below :data:`WEIGHT_WARN`."""
        return self.weight < WEIGHT_WARN


class CorrectionLaw:
    """The module's law for one stream of targets (``cmt``)."""

    def __init__(self, rate: float = WEIGHT_RATE) -> None:
        self.weight = CorrectionWeight(rate)

    def apply(
        self,
        stamp_ns: int,
        target: NDArray[np.float64],
        position: NDArray[np.float64],
        rotation: NDArray[np.float64],
        position_std: Sequence[float],
        attitude_std: Sequence[float],
    ) -> Weighted:
        """The weighted P* for the world target ``target`` and the vehicle estimate (C's
        ``position``, body-to-world ``rotation``, their std per axis [m], [rad])."""
        full = correct(target, position, rotation)
        offset = target - position
        lever = math.sqrt(float(offset @ offset))
        sigma2 = uncertainty2(position_std, attitude_std, lever)
        step = full - target
        d2 = float(step @ step)
        weight = self.weight.update(stamp_ns, d2, sigma2)
        return Weighted(target + weight * step, weight, self.weight.target, math.sqrt(sigma2), math.sqrt(d2))


def weighted_series(
    stamps_ns: ArrayLike,
    target: ArrayLike,
    position: ArrayLike,
    rotation: ArrayLike,
    position_std: ArrayLike,
    attitude_std: ArrayLike,
    rate: float = WEIGHT_RATE,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(weighted P* (N, 3) [m], weight (N,)) of a whole run: :meth:`CorrectionLaw.apply` tick by
    tick (the weight's recursion on plain floats, the rest on whole arrays)."""
    p = np.asarray(target, dtype=float)
    c = np.asarray(position, dtype=float)
    full = correct(p, c, rotation)
    offset = p - c
    lever2 = np.sum(offset * offset, axis=1)
    ps, at = np.asarray(position_std, dtype=float), np.asarray(attitude_std, dtype=float)
    sigma2 = np.sum(ps * ps, axis=1) + lever2 * np.sum(at * at, axis=1)
    step = full - p
    d2 = np.sum(step * step, axis=1)
    law = CorrectionWeight(rate)
    update = law.update
    weights = np.array(
        [
            update(stamp, d, s)
            for stamp, d, s in zip(
                np.asarray(stamps_ns, dtype=np.int64).tolist(), d2.tolist(), sigma2.tolist(), strict=True
            )
        ]
    )
    return p + weights[:, None] * step, weights
