"""Accuracy metrics of the effector's deviation eps_n(t) (paper section 4, Figs. 5-6).

``point_deviation`` is the distance [m] from the effector Pk to the desired
point P at every sample; ``summarize`` reduces a deviation series to its
maximum and RMS over a time window; ``accuracy_ratio`` is the paper's "times
increase of accuracy", the ratio of the maxima without and with correction.

RMS is over samples, ``sqrt(mean(e_i^2))``, not a time integral: with the
fixed-period samples used throughout the two are the same up to the end
points, and it does not weight irregular samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class ErrorSummary:
    """Maximum and RMS [m] of a deviation over ``window`` [s] of ``samples`` samples."""

    maximum: float
    rms: float
    window: tuple[float, float]
    samples: int


def point_deviation(effector: ArrayLike, desired: ArrayLike) -> NDArray[np.float64]:
    """``|P_k - P|`` per sample [m]: (N, 3), (N, 3) -> (N,)."""
    pk = np.asarray(effector, dtype=float)
    p = np.asarray(desired, dtype=float)
    if pk.ndim != 2 or pk.shape[1] != 3 or pk.shape != p.shape:
        raise ValueError(f"effector and desired must both have shape (N, 3), got {pk.shape} and {p.shape}")
    result: NDArray[np.float64] = np.linalg.norm(pk - p, axis=1)
    return result


def summarize(times: ArrayLike, errors: ArrayLike, window: tuple[float, float] | None = None) -> ErrorSummary:
    """Maximum and RMS of ``errors`` over the samples with ``window[0] <= t <= window[1]``.

    ``window=None`` takes every sample, and the reported window is then
    ``(min(times), max(times))``. Errors are used as given (pass distances, or
    absolute values of signed errors). A window holding no sample raises
    ``ValueError`` naming it.
    """
    t = np.asarray(times, dtype=float).reshape(-1)
    e = np.asarray(errors, dtype=float).reshape(-1)
    if t.shape != e.shape:
        raise ValueError(f"times and errors must have the same length, got {t.size} and {e.size}")
    if window is None:
        if t.size == 0:
            raise ValueError("no samples to summarize (window None, empty series)")
        window = (float(np.min(t)), float(np.max(t)))
    start, end = float(window[0]), float(window[1])
    mask = (t >= start) & (t <= end)
    count = int(np.count_nonzero(mask))
    if count == 0:
        raise ValueError(f"no samples in the window [{start}, {end}] s ({t.size} samples given)")
    selected = e[mask]
    if not np.all(np.isfinite(selected)):
        raise ValueError(f"non-finite errors in the window [{start}, {end}] s")
    return ErrorSummary(
        maximum=float(np.max(selected)),
        rms=float(np.sqrt(np.mean(selected * selected))),
        window=(start, end),
        samples=count,
    )


def accuracy_ratio(without: ErrorSummary, with_: ErrorSummary) -> float:
    """``without.maximum / with_.maximum``: how many times the correction improves accuracy.

    ``inf`` if ``with_.maximum`` is 0 and ``without.maximum`` is not; 1.0 if
    both are 0 (nothing to improve).
    """
    if with_.maximum == 0.0:
        return 1.0 if without.maximum == 0.0 else math.inf
    return without.maximum / with_.maximum
