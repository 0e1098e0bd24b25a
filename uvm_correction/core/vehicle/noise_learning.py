"""The sensors' white noise learned from the samples themselves, a stated figure only a prior.

Why: a ``PoseStamped`` carries no covariance and the covariances of many ``Odometry`` streams
are placeholders (1e-9 or 1.0 on the diagonal), so the figure an integrator states is often
wrong. Told 5x too low, the filter followed the fixes' noise (7-8x the eps it could reach);
told nothing, it took the fixes as exact and the chain never started (docs/estimator.md).

Method: differences that cancel the motion (not the filter's innovations)
    Position fixes ``z_k = p(t_k) + n_k``, white ``n`` of variance ``R`` per axis. With ``D_k``
    and ``V_k`` the displacement and velocity change the estimator's acceleration (IMU) made
    over ``[t_{k-1}, t_k]`` (taken from the filter's own propagation: the prediction at fix k
    less the state after fix k-1 carried on at its velocity), ``u_k = (z_k - z_{k-1} - D_k) / T_k``
    is the velocity at ``t_{k-1}`` plus ``(n_k - n_{k-1}) / T_k``, and

        e_k = u_{k+1} - u_k - V_k = (n_{k+1} - n_k) / T_{k+1} - (n_k - n_{k-1}) / T_k

    has variance ``R (1/T_{k+1}^2 + (1/T_{k+1} + 1/T_k)^2 + 1/T_k^2)``: each fix gives one
    sample ``e^2 / that`` of ``R`` per axis whose mean is unbiased whatever the filter believes
    (no feedback through a wrong gain, as covariance matching on the innovations has: its
    estimate depends on the gain that the wrong figure set). What is left of the motion is the
    IMU's error integrated over two intervals (0.02 m/s^2 at 200 Hz: ~1e-9 m^2 against the
    4e-6 of a 2 mm fix) and the attitude's share of the acceleration (0.2 mrad: ~1e-10 m^2).
    The IMU's noise the same way on its own samples, per body axis: the rates' and the
    specific force's fourth differences at a steady interval (``x0 - 4 x1 + 6 x2 - 4 x3 + x4``:
    ``70 R``; the motion's own share is ``(omega T)^4`` of its amplitude, 1e-9 rad/s on the paper's
    motion at 100 Hz and 3e-3 rad/s for a 0.1 rad yaw at 20 rad/s, where second differences
    took 0.08 rad/s of motion for noise and the rate tracker, trusting the gyro 3000x less,
    lagged the yaw by 36 mm at the effector), and the orientation's own fourth difference (the
    third difference of the rotation vectors between successive orientations: ``70 R``; not
    against the gyro, which a source may have differenced from the same orientations: a pose-only
    recording's motion then counted as attitude noise, 0.94 mm eps_max where it had 0.16).

Mean, start and outliers
    The first :data:`FIX_START` fix samples per axis start the mean at the second smallest of them
    over that order statistic's median for chi-square(1) samples (0.163): one outlier fix spoils
    the three differences it enters, and the median of five let it set the start (USBL, 3 % of
    1 m outliers at 4 Hz: a start 3x the truth's std, kept because the outliers then stayed below
    DROP_RATIO times it; the estimate's std 66 mm instead of 45); after that
    the mean runs over the last ~:data:`FIX_WINDOW` samples (``m += (x - m) / min(n, window)``).
    A fix sample above :data:`DROP_RATIO` times the mean on any axis (p ~ 6e-7 for Gaussian
    noise) is dropped, unless :data:`DROP_ACCEPT` in a row were (the noise did grow). A gap of
    more than :data:`MAX_FIX_INTERVAL` (or :data:`MAX_IMU_INTERVAL`) restarts the differences.

Prior
    A stated figure (``> 0``; 0 is "unknown") is used until data come and then counts as
    :data:`PRIOR_SAMPLES` samples in a geometric mean with the learned figure; while the two
    disagree by more than :data:`DISAGREEMENT` (in std) the prior is left out: it is not a figure
    of these sensors. That test starts with the first learned figure (:data:`FIX_START` samples,
    a 45 % std of the std: a factor 3 is still told apart), because a figure far too small, kept
    for the 2 s until :data:`SETTLED_FIX_SAMPLES`, let the filter learn a confidently wrong
    accelerometer bias from noise it took for motion (offline, told 1e-12 m^2 for 2 mm fixes:
    gated out and re-initialised every second for the whole run, 35 mm eps_rms).
    With neither: :data:`DEFAULT_FIX_STD` and the IMU defaults until the first samples.

Uncertainty: the learned std's relative std is ``sqrt(c / n) / 2`` with ``c`` =
:data:`FIX_SAMPLE_SPREAD` (the samples are chi-square(1) and correlated: neighbouring ``e`` share
noise, ``1 + 2 (4/9 + 1/36)`` times the independent case's variance of the mean) or 2 for the IMU's.

The state of both learners lives in the estimator's flat state list (at the offsets the
estimator gives), so that its re-runs of late samples re-run the learning too. Plain floats:
the cost is a few microseconds a sample (bench/bench_estimator.py). Units SI, stamps ns.
"""

from __future__ import annotations

import math
from typing import NamedTuple

FIX_START = 5
"""Fix samples per axis whose second smallest starts the mean."""
FIX_WINDOW = 100
"""Fix samples the running mean spans (10 s at 10 Hz)."""
IMU_START = 20
"""IMU samples before the learned figure replaces the prior."""
IMU_WINDOW = 2000
"""IMU samples the running mean spans (10 s at 200 Hz)."""
SETTLED_FIX_SAMPLES = 20
"""Fix samples after which the learned figure is taken as settled (a 10 % std of the std)."""
SETTLED_IMU_SAMPLES = 200
"""IMU samples after which its learned figures are settled."""
PRIOR_SAMPLES = 4.0
"""What a consistent stated figure counts for, in samples."""
DISAGREEMENT = 3.0
"""Stated and learned std further apart than this factor: the stated figure is dropped (and ``cmt`` warns)."""
DROP_RATIO = 25.0
"""A fix sample above this many times the mean is an outlier (chi-square(1): p ~ 6e-7)."""
DROP_ACCEPT = 7
"""Consecutive drops after which samples are taken again (the noise grew). One outlier fix spoils the
three differences it enters (coefficients 1, -2, 1), two in a row six: 3 let the third in."""
MAX_FIX_INTERVAL = 2.0
"""[s] a longer interval between fixes restarts the differences."""
MAX_IMU_INTERVAL = 0.1
"""[s] the same for the IMU."""
DEFAULT_FIX_STD = 0.01
"""[m] the fixes' std before any data when nothing is stated (the 1 cm class)."""
DEFAULT_ATTITUDE_STD = 1e-3
"""[rad] the same for the orientation (a MEMS AHRS)."""
DEFAULT_RATE_STD = 1e-3
"""[rad/s] the same for the body rates."""
DEFAULT_FORCE_STD = 0.02
"""[m/s^2] the same for the specific force."""
FIX_SAMPLE_SPREAD = 2.0 * (1.0 + 2.0 * (4.0 / 9.0 + 1.0 / 36.0))
"""Relative variance of one fix sample's contribution to the mean (module text)."""
IMU_SAMPLE_SPREAD = 2.0 * (1.0 + 2.0 * (56.0**2 + 28.0**2 + 8.0**2 + 1.0) / 70.0**2)
"""The same for the IMU's fourth differences (neighbours correlated -0.8, 0.4, -0.11, 0.014)."""
IMU_INTERVAL_TOLERANCE = 0.1
"""Relative change of the IMU interval beyond which its differences restart (a dropped sample)."""
SECOND_OF_FIVE = 0.16327
"""Median of the second smallest of five chi-square(1) samples (2e6 draws)."""
FLOOR_VARIANCE = 1e-24
"""[unit^2] the least learned variance (a perfect sensor's differences are rounding)."""

# Fix learner layout (offsets from its base in the state list).
F_STAGE, F_T, F_T1, F_DROP, F_N = 0, 1, 2, 3, 4  # fixes in the chain, last stamp [ns], interval [s]
F_Z, F_PP, F_PV, F_U, F_DV = 5, 8, 11, 14, 17  # last fix; state after it (p, v); u; V
F_MEAN = 20  # mean sample per axis [m^2]
F_FIRST = 23  # the first FIX_START samples, axis after axis
FIX_SIZE = F_FIRST + 3 * FIX_START

# IMU learner layout.
I_STAGE, I_T, I_T1, I_N, I_N4 = 0, 1, 2, 3, 4  # ..., attitude samples, fourth-difference samples
I_W, I_F = 5, 17  # the last four rates and forces, oldest first, 3 axes each
I_Q = 29  # the last orientation
I_RATE, I_FORCE, I_ATT = 33, 36, 39  # mean samples per axis
I_CACHE_N, I_CACHE_STATED, I_CACHE = 42, 43, 52  # imu_variances' last answer: 1 + its I_N, for what
I_R = 61  # the last three rotation vectors between orientations, oldest first
IMU_SIZE = 70
IMU_REUSE = 8
"""IMU samples an answer of :func:`imu_variances` is reused for (the means move by <1/200 per sample
once settled; the exp and log of nine priors were half of the learning's cost)."""


class Learned(NamedTuple):
    """One learned quantity: per axis the std [unit] and its std, the samples it rests on."""

    std: tuple[float, float, float]
    uncertainty: tuple[float, float, float]  # [unit] std of the learned std
    samples: int
    settled: bool


def fix_sample(
    s: list[float], base: int, stamp_ns: int, z: tuple[float, float, float], p: list[float], v: list[float]
) -> None:
    """The fix ``z`` at ``stamp_ns`` with the filter's prediction there (``p``, ``v``, before the
    update): the difference of the module text, one sample per axis into the mean."""
    stage = s[base + F_STAGE]
    interval = (stamp_ns - s[base + F_T]) * 1e-9
    s[base + F_T] = stamp_ns
    if stage == 0.0 or not 0.0 < interval <= MAX_FIX_INTERVAL:
        s[base + F_STAGE] = 1.0
        s[base + F_Z : base + F_Z + 3] = z
        return
    zp, pp, pv = base + F_Z, base + F_PP, base + F_PV
    u0 = (z[0] - s[zp] - (p[0] - s[pp] - s[pv] * interval)) / interval
    u1 = (z[1] - s[zp + 1] - (p[1] - s[pp + 1] - s[pv + 1] * interval)) / interval
    u2 = (z[2] - s[zp + 2] - (p[2] - s[pp + 2] - s[pv + 2] * interval)) / interval
    dv = (v[0] - s[pv], v[1] - s[pv + 1], v[2] - s[pv + 2])
    if stage >= 2.0:
        t1 = s[base + F_T1]
        a, b = 1.0 / interval, 1.0 / t1
        factor = a * a + (a + b) * (a + b) + b * b
        u, d = base + F_U, base + F_DV
        e0, e1, e2 = u0 - s[u] - s[d], u1 - s[u + 1] - s[d + 1], u2 - s[u + 2] - s[d + 2]
        _add_fix_sample(s, base, e0 * e0 / factor, e1 * e1 / factor, e2 * e2 / factor)
    s[base + F_STAGE] = stage + 1.0
    s[base + F_T1] = interval
    s[base + F_Z : base + F_Z + 3] = z
    s[base + F_U : base + F_U + 3] = (u0, u1, u2)
    s[base + F_DV : base + F_DV + 3] = dv


def _add_fix_sample(s: list[float], base: int, x0: float, x1: float, x2: float) -> None:
    n = s[base + F_N]
    m = base + F_MEAN
    if n < FIX_START:
        i = int(n)
        first = base + F_FIRST
        s[first + i], s[first + FIX_START + i], s[first + 2 * FIX_START + i] = x0, x1, x2
        n += 1.0
        s[base + F_N] = n
        if n == FIX_START:
            for axis in (0, 1, 2):
                values = sorted(s[first + axis * FIX_START : first + (axis + 1) * FIX_START])
                s[m + axis] = max(values[1] / SECOND_OF_FIVE, FLOOR_VARIANCE)
        return
    m0, m1, m2 = s[m], s[m + 1], s[m + 2]
    if x0 > DROP_RATIO * m0 or x1 > DROP_RATIO * m1 or x2 > DROP_RATIO * m2:
        drops = s[base + F_DROP] + 1.0
        s[base + F_DROP] = drops
        if drops < DROP_ACCEPT:
            return
    s[base + F_DROP] = 0.0
    n += 1.0
    s[base + F_N] = n
    k = 1.0 / (n if n < FIX_WINDOW else FIX_WINDOW)
    s[m : m + 3] = (
        max(m0 + (x0 - m0) * k, FLOOR_VARIANCE),
        max(m1 + (x1 - m1) * k, FLOOR_VARIANCE),
        max(m2 + (x2 - m2) * k, FLOOR_VARIANCE),
    )


def fix_posterior(s: list[float], base: int, p: list[float], v: list[float]) -> None:
    """Keep the filter's position and velocity after a fix (the next difference starts there)."""
    s[base + F_PP : base + F_PP + 3] = p
    s[base + F_PV : base + F_PV + 3] = v


def restart(s: list[float], base: int) -> None:
    """A filter started again: the differences restart (the learned means stay)."""
    s[base] = 0.0


def imu_sample(
    s: list[float],
    base: int,
    stamp_ns: int,
    q: tuple[float, float, float, float],
    w: tuple[float, float, float],
    f: tuple[float, float, float],
) -> None:
    """One IMU sample (orientation, body rates, specific force) into the differences and means."""
    stage = s[base + I_STAGE]
    interval = (stamp_ns - s[base + I_T]) * 1e-9
    s[base + I_T] = stamp_ns
    t1 = s[base + I_T1]
    s[base + I_T1] = interval
    iw, iff, iq = base + I_W, base + I_F, base + I_Q
    if stage == 0.0 or not 0.0 < interval <= MAX_IMU_INTERVAL:
        s[base + I_STAGE] = 1.0
        s[iw + 9 : iw + 12] = w
        s[iff + 9 : iff + 12] = f
        s[iq : iq + 4] = q
        return
    if abs(interval - t1) > IMU_INTERVAL_TOLERANCE * t1:
        stage = 1.0  # a dropped sample: the differences restart
    # the orientation's own fourth difference: the third difference of the rotation vectors between
    # successive orientations (70 R), not the gyro's rotation, which a source may have differenced
    # from the same orientations (a pose-only recording: that took the motion for noise)
    tx, ty, tz = _relative_log(s[iq], s[iq + 1], s[iq + 2], s[iq + 3], q)
    s[base + I_N] += 1.0
    ir = base + I_R
    if stage >= 5.0:  # fourth differences at a steady interval: 70 R (the motion's is ~(w T)^4 of it)
        n4 = s[base + I_N4] + 1.0
        s[base + I_N4] = n4
        k = 1.0 / (70.0 * (n4 if n4 < IMU_WINDOW else IMU_WINDOW))
        r, fo = base + I_RATE, base + I_FORCE
        kk = 1.0 / (n4 if n4 < IMU_WINDOW else IMU_WINDOW)
        h = s[iw : iw + 12]
        e0 = h[0] - 4.0 * h[3] + 6.0 * h[6] - 4.0 * h[9] + w[0]
        e1 = h[1] - 4.0 * h[4] + 6.0 * h[7] - 4.0 * h[10] + w[1]
        e2 = h[2] - 4.0 * h[5] + 6.0 * h[8] - 4.0 * h[11] + w[2]
        s[r] += e0 * e0 * k - s[r] * kk
        s[r + 1] += e1 * e1 * k - s[r + 1] * kk
        s[r + 2] += e2 * e2 * k - s[r + 2] * kk
        h = s[iff : iff + 12]
        e0 = h[0] - 4.0 * h[3] + 6.0 * h[6] - 4.0 * h[9] + f[0]
        e1 = h[1] - 4.0 * h[4] + 6.0 * h[7] - 4.0 * h[10] + f[1]
        e2 = h[2] - 4.0 * h[5] + 6.0 * h[8] - 4.0 * h[11] + f[2]
        s[fo] += e0 * e0 * k - s[fo] * kk
        s[fo + 1] += e1 * e1 * k - s[fo + 1] * kk
        s[fo + 2] += e2 * e2 * k - s[fo + 2] * kk
        h = s[ir : ir + 9]
        e0 = tx - 3.0 * h[6] + 3.0 * h[3] - h[0]
        e1 = ty - 3.0 * h[7] + 3.0 * h[4] - h[1]
        e2 = tz - 3.0 * h[8] + 3.0 * h[5] - h[2]
        at = base + I_ATT
        s[at] += e0 * e0 * k - s[at] * kk
        s[at + 1] += e1 * e1 * k - s[at + 1] * kk
        s[at + 2] += e2 * e2 * k - s[at + 2] * kk
    s[base + I_STAGE] = stage + 1.0
    s[iw : iw + 9] = s[iw + 3 : iw + 12]
    s[iw + 9 : iw + 12] = w
    s[iff : iff + 9] = s[iff + 3 : iff + 12]
    s[iff + 9 : iff + 12] = f
    s[iq : iq + 4] = q
    s[ir : ir + 6] = s[ir + 3 : ir + 9]
    s[ir + 6 : ir + 9] = (tx, ty, tz)


def _relative_log(
    ax: float, ay: float, az: float, aw: float, b: tuple[float, float, float, float]
) -> tuple[float, float, float]:
    """Rotation vector from ``a`` to ``b`` in ``a``'s axes (small angles: 2 x the vector part)."""
    bx, by, bz, bw = b
    x = aw * bx - ax * bw - ay * bz + az * by
    y = aw * by + ax * bz - ay * bw - az * bx
    z = aw * bz - ax * by + ay * bx - az * bw
    c = aw * bw + ax * bx + ay * by + az * bz
    if c < 0.0:
        x, y, z, c = -x, -y, -z, -c
    sn = math.sqrt(x * x + y * y + z * z)
    k = 2.0 * math.atan2(sn, c) / sn if sn > 1e-8 else 2.0
    return (k * x, k * y, k * z)


def combined(stated: float, learned: float, samples: float, settled_at: float) -> float:
    """The variance to use: the stated one (> 0; 0: unknown) as a prior of PRIOR_SAMPLES samples in a
    geometric mean with the learned mean of ``samples`` samples, the prior dropped once ``settled_at``
    samples are in and the two disagree by more than DISAGREEMENT in std."""
    if stated <= 0.0:
        return learned
    if samples >= settled_at and not (learned * _D2_LOW <= stated <= learned * _D2_HIGH):
        return learned
    return learned * (stated / learned) ** (PRIOR_SAMPLES / (PRIOR_SAMPLES + samples))


_D2_HIGH = DISAGREEMENT * DISAGREEMENT
_D2_LOW = 1.0 / _D2_HIGH


def fix_variance(s: list[float], base: int, stated: tuple[float, float, float]) -> tuple[float, float, float]:
    """The fixes' variance per axis [m^2] the filter uses (the prior until FIX_START samples are in;
    when nothing is stated DEFAULT_FIX_STD)."""
    n = s[base + F_N]
    if n < FIX_START:
        s0, s1, s2 = stated
        if s0 > 0.0 and s1 > 0.0 and s2 > 0.0:
            return stated
        d = DEFAULT_FIX_STD * DEFAULT_FIX_STD
        return (s0 if s0 > 0.0 else d, s1 if s1 > 0.0 else d, s2 if s2 > 0.0 else d)
    m = base + F_MEAN
    return (
        combined(stated[0], s[m], n, FIX_START),
        combined(stated[1], s[m + 1], n, FIX_START),
        combined(stated[2], s[m + 2], n, FIX_START),
    )


def imu_variances(
    s: list[float],
    base: int,
    orientation: tuple[float, float, float],
    rate: tuple[float, float, float],
    force: tuple[float, float, float],
) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]:
    """(orientation [rad^2], rate [rad^2/s^2], force [m^2/s^4]) variances per axis the filter fuses
    with, pooled (:func:`pooled`) and floored (recomputed every IMU_REUSE samples or when a stated
    figure changes; kept in the state, so a re-run gives the same answers)."""
    n = s[base + I_N]
    c, cs = base + I_CACHE, base + I_CACHE_STATED
    at = s[base + I_CACHE_N]  # 1 + the I_N of the answer kept; 0: none
    if (
        at > 0.0
        and n + 1.0 - at < IMU_REUSE
        and s[cs] == orientation[0]
        and s[cs + 1] == orientation[1]
        and s[cs + 2] == orientation[2]
        and s[cs + 3] == rate[0]
        and s[cs + 4] == rate[1]
        and s[cs + 5] == rate[2]
        and s[cs + 6] == force[0]
        and s[cs + 7] == force[1]
        and s[cs + 8] == force[2]
    ):
        return (s[c], s[c + 1], s[c + 2]), (s[c + 3], s[c + 4], s[c + 5]), (s[c + 6], s[c + 7], s[c + 8])
    o, r, f = (_fused(v) for v in _imu_variances(s, base, orientation, rate, force))
    s[base + I_CACHE_N] = n + 1.0 if n >= IMU_START else 0.0  # the prior's answers are not reused
    s[cs : cs + 9] = (*orientation, *rate, *force)
    s[c : c + 9] = (*o, *r, *f)
    return o, r, f


def _imu_variances(
    s: list[float],
    base: int,
    orientation: tuple[float, float, float],
    rate: tuple[float, float, float],
    force: tuple[float, float, float],
) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]:
    out = []
    for stated, offset, default, count in (
        (orientation, I_ATT, DEFAULT_ATTITUDE_STD, I_N4),
        (rate, I_RATE, DEFAULT_RATE_STD, I_N4),
        (force, I_FORCE, DEFAULT_FORCE_STD, I_N4),
    ):
        n = s[base + count]
        if n < IMU_START:
            d = default * default
            out.append(tuple(v if v > 0.0 else d for v in stated))
            continue
        m = base + offset
        out.append(tuple(combined(stated[i], max(s[m + i], FLOOR_VARIANCE), n, IMU_START) for i in (0, 1, 2)))
    o, r, f = out
    return (o[0], o[1], o[2]), (r[0], r[1], r[2]), (f[0], f[1], f[2])


FUSED_FLOOR = 1e-12
"""[unit^2] the least variance the filter fuses with (sensor_model.EXACT_VARIANCE)."""


def _fused(values: tuple[float, float, float]) -> tuple[float, float, float]:
    """What the filter fuses with: :func:`pooled`, at least FUSED_FLOOR."""
    a, b, c = pooled(values)
    return (max(a, FUSED_FLOOR), max(b, FUSED_FLOOR), max(c, FUSED_FLOOR))


def pooled(values: tuple[float, float, float]) -> tuple[float, float, float]:
    """Equal axes (the mean) when the three are within a factor 2 of each other: the filter then keeps
    its one-axis shortcut; axes that really differ keep their own."""
    a, b, c = values
    lo, hi = min(a, b, c), max(a, b, c)
    if hi > 2.0 * lo:
        return values
    m = (a + b + c) / 3.0
    return (m, m, m)


def _learned(means: list[float], n: float, spread: float, settled: bool) -> Learned:
    rel = 0.5 * math.sqrt(spread / n) if n > 0 else math.inf
    std = (math.sqrt(means[0]), math.sqrt(means[1]), math.sqrt(means[2]))
    return Learned(std, (std[0] * rel, std[1] * rel, std[2] * rel), int(n), settled)


def fix_learned(s: list[float], base: int) -> Learned | None:
    """The fixes' learned std per axis [m] (None before FIX_START samples)."""
    n = s[base + F_N]
    if n < FIX_START:
        return None
    m = base + F_MEAN
    window = min(n, FIX_WINDOW)
    return _learned(s[m : m + 3], window, FIX_SAMPLE_SPREAD, n >= SETTLED_FIX_SAMPLES)


def imu_learned(s: list[float], base: int) -> tuple[Learned, Learned, Learned] | None:
    """(orientation [rad], rate [rad/s], force [m/s^2]) learned std per axis (None before IMU_START)."""
    n4 = s[base + I_N4]
    if n4 < IMU_START:
        return None
    window4 = min(n4, IMU_WINDOW)
    settled = n4 >= SETTLED_IMU_SAMPLES
    return (
        _learned(s[base + I_ATT : base + I_ATT + 3], window4, IMU_SAMPLE_SPREAD, settled),
        _learned(s[base + I_RATE : base + I_RATE + 3], window4, IMU_SAMPLE_SPREAD, settled),
        _learned(s[base + I_FORCE : base + I_FORCE + 3], window4, IMU_SAMPLE_SPREAD, settled),
    )


def disagreement(stated_variance: float, learned_std: float, resolution: float) -> float:
    """How many times the stated std is off the learned one (>= 1, either way); 1 when nothing is
    stated or both are below ``resolution`` (a perfect sensor's figure against rounding)."""
    if stated_variance <= 0.0 or learned_std <= 0.0:
        return 1.0
    stated = math.sqrt(stated_variance)
    if max(stated, learned_std) < resolution:
        return 1.0
    ratio = stated / learned_std
    return ratio if ratio >= 1.0 else 1.0 / ratio


WARN_AFTER = 3.0
"""[s] a disagreement beyond DISAGREEMENT held this long is warned about (once per figure)."""


class DisagreementWatch:
    """Which stated figures disagree with the learned ones: each for more than :data:`WARN_AFTER`
    seconds by more than :data:`DISAGREEMENT` is reported once (the caller names the parameter
    or topic field the figure came from)."""

    def __init__(self, warn_after: float = WARN_AFTER) -> None:
        self.warn_after_ns = round(warn_after * 1e9)
        self._since: dict[str, int] = {}
        self.warned: set[str] = set()

    def check(
        self, name: str, stated_variance: float, learned: Learned | None, resolution: float, now_ns: int
    ) -> float:
        """The ratio of ``name``'s stated std to the learned one (pooled over the axes) when it is time
        to warn about it (once), else 0.0."""
        if learned is None or not learned.settled or name in self.warned:
            return 0.0
        std = math.sqrt(sum(v * v for v in learned.std) / 3.0)
        ratio = disagreement(stated_variance, std, resolution)
        if ratio <= DISAGREEMENT:
            self._since.pop(name, None)
            return 0.0
        since = self._since.setdefault(name, now_ns)
        if now_ns - since < self.warn_after_ns:
            return 0.0
        self.warned.add(name)
        return ratio
