"""The vehicle's pose at a time from timed samples: one bracketing rule, the policy an argument.

Three users want a pose (or one of its parts) between or after samples, and
each wants a different answer past the data:

* :attr:`Policy.CLAMP` (the plant's world-side histories): linear extrapolation
  from the newest two samples up to ``max_extrapolation``, the value at that
  bound further out, the oldest sample before the first; slerp for rotations.
* :attr:`Policy.REFUSE` (the sensor sync): the same inside the bound, no value
  past it or before the oldest sample (the caller says why).
* :attr:`Policy.NLERP` (the report's truth at the joint-state stamps, many at
  once): component-wise interpolation of sign-aligned quaternions, normalised,
  inside the samples only (no extrapolation).

Times are any increasing numbers (float seconds or integer nanoseconds, with
``max_extrapolation`` in the same unit). Nothing here depends on ROS.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uvm_correction.core.rotation import slerp

FloatArray = NDArray[np.float64]


class Policy(Enum):
    """What a time past the samples gives, and how rotations are blended."""

    CLAMP = "clamp"
    REFUSE = "refuse"
    NLERP = "nlerp"


class Where(Enum):
    """Where a time falls among the sample times."""

    BEFORE = "before the oldest sample"
    EXACT = "at a sample"
    BETWEEN = "between two samples"
    AFTER = "after the newest sample, within the extrapolation bound (CLAMP: or held at it)"
    BEYOND = "after the newest sample, past the extrapolation bound"


@dataclass(frozen=True)
class Bracket:
    """``value(time) = v[i] + fraction (v[j] - v[i])``; at :attr:`Where.EXACT` ``v[j]`` is the sample.

    Under :attr:`Policy.CLAMP` the fraction is usable everywhere (held before the
    first sample and past the bound); otherwise only for EXACT, BETWEEN and AFTER.
    """

    where: Where
    i: int
    j: int
    fraction: float


def bracket(times: Sequence[float], time: float, max_extrapolation: float, policy: Policy) -> Bracket:
    """Where ``time`` falls among the increasing ``times`` (at least one) and its bracket."""
    n = len(times)
    newest = times[-1]
    if time > newest:
        ahead = time - newest
        beyond = ahead > (0 if policy is Policy.NLERP else max_extrapolation)
        if policy is not Policy.CLAMP and beyond:
            return Bracket(Where.BEYOND, n - 1, n - 1, 0.0)
        if n == 1:
            return Bracket(Where.AFTER, 0, 0, 0.0)
        ahead = min(ahead, max_extrapolation)
        return Bracket(Where.AFTER, n - 2, n - 1, 1.0 + ahead / (newest - times[-2]))
    j = bisect.bisect_left(times, time)
    if times[j] == time:
        if j == 0:
            return Bracket(Where.EXACT, 0, 0, 0.0)
        return Bracket(Where.EXACT, j - 1, j, 1.0)
    if j == 0:
        return Bracket(Where.BEFORE, 0, 0, 0.0)
    return Bracket(Where.BETWEEN, j - 1, j, (time - times[j - 1]) / (times[j] - times[j - 1]))


def blend_quaternions(q0: ArrayLike, q1: ArrayLike, fraction: float, policy: Policy) -> FloatArray:
    """The rotation ``fraction`` of the way from q0 to q1: slerp, or nlerp under :attr:`Policy.NLERP`."""
    if policy is not Policy.NLERP:
        return slerp(q0, q1, fraction)
    a = np.asarray(q0, dtype=float)
    b = np.asarray(q1, dtype=float)
    if float(np.dot(a, b)) < 0.0:
        b = -b
    q = a + fraction * (b - a)
    result: FloatArray = q / np.linalg.norm(q)
    return result


def aligned_quaternions(quaternions: ArrayLike) -> FloatArray:
    """A copy of the (N, 4) series with each sign flipped to its predecessor's hemisphere, so that
    component-wise interpolation between neighbours takes the short way."""
    aligned = np.array(quaternions, dtype=float)
    for k in range(1, len(aligned)):
        if np.dot(aligned[k], aligned[k - 1]) < 0.0:
            aligned[k] = -aligned[k]
    return aligned


def poses_at(
    query: ArrayLike, times: ArrayLike, positions: ArrayLike, quaternions: ArrayLike, policy: Policy
) -> tuple[FloatArray, FloatArray]:
    """(positions (M, 3), unit quaternions (M, 4)) at the ``query`` times, inside the samples.

    Only :attr:`Policy.NLERP` is vectorised (the report's many stamps); a query
    outside ``[times[0], times[-1]]`` is a ``ValueError`` (the caller keeps the
    covered ones), as it is for the other policies, which blend one by one.
    """
    t = np.asarray(query, dtype=float)
    ts = np.asarray(times, dtype=float)
    p = np.asarray(positions, dtype=float)
    if t.size and (t.min() < ts[0] or t.max() > ts[-1]):
        raise ValueError(
            f"query times {t.min():g}..{t.max():g} are not all inside the samples' {ts[0]:g}..{ts[-1]:g}"
        )
    if policy is Policy.NLERP:
        aligned = aligned_quaternions(quaternions)
        q = interpolate_columns(t, ts, aligned)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        return interpolate_columns(t, ts, p), q
    qs = np.asarray(quaternions, dtype=float)
    out_p = np.empty((len(t), p.shape[1]))
    out_q = np.empty((len(t), 4))
    samples = ts.tolist()
    for k, time in enumerate(t.tolist()):
        b = bracket(samples, time, 0.0, policy)
        out_p[k] = p[b.i] + b.fraction * (p[b.j] - p[b.i])
        out_q[k] = (
            qs[b.j].copy()
            if b.where is Where.EXACT
            else blend_quaternions(qs[b.i], qs[b.j], b.fraction, policy)
        )
    return out_p, out_q


def interpolate_columns(query: FloatArray, times: FloatArray, values: FloatArray) -> FloatArray:
    """Column-wise linear interpolation of ``values`` (N, k) at ``query``."""
    return np.stack([np.interp(query, times, values[:, c]) for c in range(values.shape[1])], -1)
