"""A non-causal smoother of recorded coordinates: each one's value, rate and acceleration at any time.

Model, per scalar coordinate (a position axis [m] or an attitude angle [rad]): white jerk of
power spectral density ``q``, state ``(x, x', x'', b)``; at each sample time any of the value
``x``, the rate ``x'`` and the acceleration as an accelerometer gives it, ``x'' + b``, may be
measured, each with the variance it states (``b`` is the accelerometer's bias, a slow random
walk that the values pin down: an IMU's acceleration is trusted for its shape, not its offset).
A Kalman filter forward and a Rauch-Tung-Striebel pass backward give the state at every sample
given all of them (the best estimate of what the vehicle did, in the model's sense); between two
samples the smoothed mean is the quintic that matches both ends' (x, x', x'') (the conditional
mean of a white-jerk process given its two ends), so the value is C2 and the acceleration
continuous.

``q`` is chosen per coordinate by maximum likelihood (the filter's innovations) over a log grid,
so the smoothing follows the data: exact samples of a smooth motion are interpolated (to the
micrometre at 50 Hz), noisy ones are averaged over as many samples as their noise asks for.
Channels (coordinates x grid values) run together on numpy arrays. Nothing here depends on ROS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

JERK_PSD_GRID: FloatArray = 10.0 ** np.arange(-6.0, 8.01, 0.5)
"""[unit^2/s^5] the white-jerk densities tried per coordinate."""

PRIOR_RATE_STD = 1.0
"""[unit/s] the first sample's rate prior (diffuse against hover rates of cm/s)."""
PRIOR_ACCELERATION_STD = 10.0
"""[unit/s^2] its acceleration prior."""
PRIOR_BIAS_STD = 0.1
"""[unit/s^2] the accelerometer bias prior (a MEMS turn-on bias is ~0.01 m/s^2)."""
BIAS_WALK = 1e-3
"""[unit/s^2/sqrt(s)] the bias's random walk (a MEMS bias instability's order, a little above it)."""

VALUE, RATE, ACCELERATION = 0, 1, 2
"""The kinds of measurement (the last axis of :func:`smooth`'s values)."""
_H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0]])


def _transition(tau: FloatArray) -> FloatArray:
    """(K, 4, 4) state transitions over the steps ``tau`` [s]."""
    f = np.zeros((len(tau), 4, 4))
    f[:, 0, 0] = f[:, 1, 1] = f[:, 2, 2] = f[:, 3, 3] = 1.0
    f[:, 0, 1] = f[:, 1, 2] = tau
    f[:, 0, 2] = 0.5 * tau * tau
    return f


def _process_shape(tau: FloatArray) -> FloatArray:
    """(K, 4, 4) the process noise of white jerk of unit density over ``tau`` (the bias's is apart)."""
    t1, t2, t3 = tau, tau**2, tau**3
    t4, t5 = t2 * t2, t2 * t3
    q = np.zeros((len(tau), 4, 4))
    q[:, 0, 0], q[:, 0, 1], q[:, 0, 2] = t5 / 20.0, t4 / 8.0, t3 / 6.0
    q[:, 1, 1], q[:, 1, 2], q[:, 2, 2] = t3 / 3.0, t2 / 2.0, t1
    q[:, 1, 0], q[:, 2, 0], q[:, 2, 1] = q[:, 0, 1], q[:, 0, 2], q[:, 1, 2]
    return q


def _filter(
    times: FloatArray, values: FloatArray, variances: FloatArray, psd: FloatArray, keep: bool
) -> tuple[FloatArray, list[FloatArray], list[FloatArray], list[FloatArray], list[FloatArray]]:
    """The forward filter over C channels: values and variances (N, C, 3) (NaN: not measured; the
    first sample measures every value), psd (C,).

    Returns the log-likelihood per channel and, with ``keep``, the priors and posteriors
    (means (C, 4) and covariances (C, 4, 4)) of every sample, for the backward pass.
    """
    count, channels, _ = values.shape
    tau = np.diff(times)
    transitions = _transition(tau)
    shapes = _process_shape(tau)
    walks = BIAS_WALK**2 * tau
    x = np.zeros((channels, 4))
    x[:, 0] = values[0, :, VALUE]
    p = np.zeros((channels, 4, 4))
    p[:, 0, 0] = variances[0, :, VALUE]
    p[:, 1, 1] = PRIOR_RATE_STD**2
    p[:, 2, 2] = PRIOR_ACCELERATION_STD**2
    p[:, 3, 3] = PRIOR_BIAS_STD**2
    x, p, _ = _update(x, p, values[0], variances[0], first=True)
    likelihood = np.zeros(channels)
    priors_x: list[FloatArray] = []
    priors_p: list[FloatArray] = []
    posts_x: list[FloatArray] = [x.copy()] if keep else []
    posts_p: list[FloatArray] = [p.copy()] if keep else []
    for k in range(1, count):
        f = transitions[k - 1]
        x = x @ f.T
        p = f @ p @ f.T + psd[:, None, None] * shapes[k - 1]
        p[:, 3, 3] += walks[k - 1]
        if keep:
            priors_x.append(x.copy())
            priors_p.append(p.copy())
        x, p, step = _update(x, p, values[k], variances[k])
        likelihood += step
        if keep:
            posts_x.append(x.copy())
            posts_p.append(p.copy())
    return likelihood, priors_x, priors_p, posts_x, posts_p


def _update(
    x: FloatArray, p: FloatArray, values: FloatArray, variances: FloatArray, first: bool = False
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Scalar updates of (C, 4) means and (C, 4, 4) covariances by the (C, 3) measurements present;
    the log-likelihood of each channel's innovations. ``first``: the value only sets the prior."""
    likelihood = np.zeros(len(x))
    for kind in (RATE, ACCELERATION) if first else (VALUE, RATE, ACCELERATION):
        z = values[:, kind]
        present = np.isfinite(z)
        if not present.any():
            continue
        h = _H[kind]
        ph = p @ h
        s = np.where(present, ph @ h + np.where(present, variances[:, kind], 1.0), 1.0)
        innovation = np.where(present, z - x @ h, 0.0)
        gain = np.where(present[:, None], ph / s[:, None], 0.0)
        x = x + gain * innovation[:, None]
        p = p - gain[:, :, None] * ph[:, None, :]
        p = 0.5 * (p + np.swapaxes(p, 1, 2))
        likelihood -= np.where(present, 0.5 * (np.log(s) + innovation * innovation / s), 0.0)
    return x, p, likelihood


def _rts(
    times: FloatArray,
    priors_x: list[FloatArray],
    priors_p: list[FloatArray],
    posts_x: list[FloatArray],
    posts_p: list[FloatArray],
) -> FloatArray:
    """(N, C, 4) smoothed states by the Rauch-Tung-Striebel recursion."""
    count = len(posts_x)
    transitions = _transition(np.diff(times))
    smoothed = np.empty((count, *posts_x[0].shape))
    x_s, p_s = posts_x[-1], posts_p[-1]
    smoothed[-1] = x_s
    for k in range(count - 2, -1, -1):
        f = transitions[k]
        prior_p = priors_p[k]
        gain = np.linalg.solve(prior_p, f @ posts_p[k]).transpose(0, 2, 1)  # P_k F^T P_prior^-1
        x_s = posts_x[k] + np.einsum("cij,cj->ci", gain, x_s - priors_x[k])
        p_s = posts_p[k] + gain @ (p_s - prior_p) @ gain.transpose(0, 2, 1)
        smoothed[k] = x_s
    return smoothed


@dataclass(frozen=True, eq=False)
class SmoothedSeries:
    """Coordinates smoothed at their sample times: ``states`` (N, C, 4) = value, rate, acceleration,
    accelerometer bias."""

    times: FloatArray  # (N,) [s], increasing
    states: FloatArray  # (N, C, 4)
    jerk_psd: FloatArray  # (C,) the density chosen per coordinate

    def evaluate(self, query: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(value, rate, acceleration), each (M, C), at ``query`` [s] within ``[times[0], times[-1]]``."""
        t = np.asarray(query, dtype=float)
        first, last = float(self.times[0]), float(self.times[-1])
        if t.size and not (np.all(np.isfinite(t)) and t.min() >= first and t.max() <= last):
            raise ValueError(
                f"times outside the recording [{first:.3f}, {last:.3f}] s: [{t.min():.3f}, {t.max():.3f}] s"
            )
        k = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2)
        h = (self.times[k + 1] - self.times[k])[:, None]
        s = (t - self.times[k])[:, None] / h
        x0, x1 = self.states[k], self.states[k + 1]
        p0, v0, a0 = x0[..., 0], x0[..., 1] * h, x0[..., 2] * h * h
        p1, v1, a1 = x1[..., 0], x1[..., 1] * h, x1[..., 2] * h * h
        d = p1 - p0
        c3 = 10.0 * d - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1
        c4 = -15.0 * d + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1
        c5 = 6.0 * d - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1
        c2 = 0.5 * a0
        value = p0 + s * (v0 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
        rate = v0 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))
        acceleration = 2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))
        return value, rate / h, acceleration / (h * h)


def smooth(times: FloatArray, values: FloatArray, variances: FloatArray) -> SmoothedSeries:
    """Smooth C coordinates measured at ``times`` (N,) [s], strictly increasing, N >= 2: ``values``
    and their stated ``variances`` (N, C) of the values alone, or (N, C, 3) of the value, the rate and
    the accelerometer's acceleration, NaN where not measured; the first time measures every value.
    Each variance of a measurement is > 0."""
    t = np.asarray(times, dtype=float)
    y = np.asarray(values, dtype=float)
    r = np.asarray(variances, dtype=float)
    if y.ndim == 2:
        y = np.concatenate([y[..., None], np.full((*y.shape, 2), np.nan)], axis=2)
        r = np.concatenate([r[..., None], np.full((*r.shape, 2), np.nan)], axis=2)
    if t.ndim != 1 or len(t) < 2 or not np.all(np.diff(t) > 0.0):
        raise ValueError("smooth: times must be 1-D, strictly increasing, at least 2")
    if y.ndim != 3 or y.shape[0] != len(t) or y.shape[2] != 3 or r.shape != y.shape:
        raise ValueError(f"smooth: values and variances must be ({len(t)}, C[, 3]), got {y.shape}, {r.shape}")
    measured = np.isfinite(y)
    if not (np.all(measured[0, :, VALUE]) and np.all(np.isfinite(r[measured])) and np.all(r[measured] > 0.0)):
        raise ValueError("smooth: the first time must measure every value; stated variances finite and > 0")
    channels = y.shape[1]
    grid = JERK_PSD_GRID
    tried = np.repeat(y, len(grid), axis=1), np.repeat(r, len(grid), axis=1)
    likelihood = _filter(t, tried[0], tried[1], np.tile(grid, channels), keep=False)[0]
    psd = grid[np.argmax(likelihood.reshape(channels, len(grid)), axis=1)]
    _, priors_x, priors_p, posts_x, posts_p = _filter(t, y, r, psd, keep=True)
    return SmoothedSeries(t, _rts(t, priors_x, priors_p, posts_x, posts_p), psd)
