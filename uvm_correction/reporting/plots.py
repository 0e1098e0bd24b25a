"""Figures like the paper's Fig. 5 and Fig. 6, written as PNG files (matplotlib, no screen)."""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

MM = 1000.0


def plot_effector(
    times: ArrayLike, effector: ArrayLike, desired: ArrayLike, error: ArrayLike, path: Path, *, title: str
) -> Path:
    """Fig. 5: effector coordinates x_k, y_k, z_k against P(t), and eps(t), over time."""
    t, pk, p, eps = (np.asarray(a, dtype=float) for a in (times, effector, desired, error))
    figure, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9), constrained_layout=True)
    for axis, index, name in zip(axes[:3], (1, 0, 2), ("y", "x", "z"), strict=True):
        axis.plot(t, p[:, index], color="0.6", lw=2.5, label=f"{name}(t) desired")
        axis.plot(t, pk[:, index], color="C0", lw=1.0, label=f"{name}_k(t) effector")
        axis.set_ylabel(f"{name} [m]")
        axis.legend(loc="upper right", fontsize=8)
        axis.grid(alpha=0.3)
    axes[3].plot(t, eps * MM, color="C3", lw=1.0)
    axes[3].set_ylabel("eps [mm]")
    axes[3].set_xlabel("t [s]")
    axes[3].grid(alpha=0.3)
    figure.suptitle(title)
    return _save(figure, path)


class EffectorRun(Protocol):
    """A run with its effector track: a bag's run (report) or an offline result."""

    @property
    def times(self) -> ArrayLike: ...
    @property
    def effector(self) -> ArrayLike: ...
    @property
    def desired(self) -> ArrayLike: ...
    @property
    def point_error(self) -> ArrayLike: ...


def plot_run(run: EffectorRun, path: Path, *, title: str) -> Path:
    """:func:`plot_effector` of a run's times, effector, desired point and eps."""
    return plot_effector(run.times, run.effector, run.desired, run.point_error, path, title=title)


def plot_deviation_comparison(
    series: list[tuple[str, ArrayLike, ArrayLike]], path: Path, *, title: str
) -> Path:
    """Fig. 6 and its comparison: eps(t) of several runs, linear and log scale."""
    figure, (linear, logarithmic) = plt.subplots(2, 1, sharex=True, figsize=(8, 6.5), constrained_layout=True)
    for label, times, error in series:
        t, eps = np.asarray(times, dtype=float), np.asarray(error, dtype=float) * MM
        linear.plot(t, eps, lw=1.0, label=label)
        logarithmic.semilogy(t, np.maximum(eps, 1e-6), lw=1.0, label=label)
    linear.set_ylabel("eps [mm]")
    logarithmic.set_ylabel("eps [mm], log")
    logarithmic.set_xlabel("t [s]")
    for axis in (linear, logarithmic):
        axis.grid(alpha=0.3, which="both")
        axis.legend(loc="upper right", fontsize=8)
    figure.suptitle(title)
    return _save(figure, path)


def plot_joints(
    times: ArrayLike,
    positions: ArrayLike,
    names: list[str],
    lower: ArrayLike,
    upper: ArrayLike,
    velocity_limits: ArrayLike,
    path: Path,
    *,
    title: str,
) -> Path:
    """Each joint's position and velocity (finite differences) against its limits (dashed)."""
    t, q = np.asarray(times, dtype=float), np.asarray(positions, dtype=float)
    lo, hi, vmax = (np.asarray(a, dtype=float) for a in (lower, upper, velocity_limits))
    rates = np.gradient(q, t, axis=0)
    figure, axes = plt.subplots(len(names), 2, sharex=True, figsize=(10, 2.2 * len(names) + 1), squeeze=False)
    for i, name in enumerate(names):
        position, velocity = axes[i]
        position.plot(t, q[:, i], color="C0", lw=1.0)
        for bound in (lo[i], hi[i]):
            if np.isfinite(bound):
                position.axhline(bound, color="C3", ls="--", lw=0.8)
        position.set_ylabel(f"{name} [rad]")
        velocity.plot(t, rates[:, i], color="C1", lw=1.0)
        for bound in (-vmax[i], vmax[i]):
            velocity.axhline(bound, color="C3", ls="--", lw=0.8)
        velocity.set_ylabel(f"{name}' [rad/s]")
        for axis in axes[i]:
            axis.grid(alpha=0.3)
    for axis in axes[-1]:
        axis.set_xlabel("t [s]")
    figure.suptitle(f"{title} (dashed: limits)")
    figure.tight_layout()
    return _save(figure, path)


def plot_vehicle_estimate(
    times: ArrayLike,
    estimated: ArrayLike,
    true: ArrayLike,
    attitude_error: ArrayLike,
    path: Path,
    *,
    title: str,
) -> Path:
    """The vehicle position the correction used against the truth (x, y, z), and the errors."""
    t, est, tru = (np.asarray(a, dtype=float) for a in (times, estimated, true))
    figure, axes = plt.subplots(5, 1, sharex=True, figsize=(8, 10), constrained_layout=True)
    for axis, index, name in zip(axes[:3], range(3), "xyz", strict=True):
        axis.plot(t, tru[:, index], color="0.6", lw=2.5, label=f"{name}_C true")
        axis.plot(t, est[:, index], color="C0", lw=1.0, label=f"{name}_C used by the correction")
        axis.set_ylabel(f"{name} [m]")
        axis.legend(loc="upper right", fontsize=8)
        axis.grid(alpha=0.3)
    axes[3].plot(t, np.linalg.norm(est - tru, axis=1) * MM, color="C3", lw=1.0)
    axes[3].set_ylabel("|C error| [mm]")
    axes[4].plot(t, np.asarray(attitude_error, dtype=float) * 1e3, color="C4", lw=1.0)
    axes[4].set_ylabel("attitude error [mrad]")
    axes[4].set_xlabel("t [s]")
    for axis in axes[3:]:
        axis.grid(alpha=0.3)
    figure.suptitle(title)
    return _save(figure, path)


def plot_vehicle_spectrum(
    frequency: ArrayLike, position: ArrayLike, attitude: ArrayLike, path: Path, *, title: str
) -> Path:
    """Power spectral densities of the vehicle's position (x, y, z) and attitude (trim, yaw, roll)."""
    f = np.asarray(frequency, dtype=float)
    figure, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6), constrained_layout=True)
    for axis, density, names, unit, scale in (
        (axes[0], position, ("x", "y", "z"), "mm^2/Hz", MM * MM),
        (axes[1], attitude, ("trim", "yaw", "roll"), "mrad^2/Hz", 1e6),
    ):
        values = np.asarray(density, dtype=float) * scale
        for index, name in enumerate(names):
            axis.semilogy(f[1:], np.maximum(values[1:, index], 1e-12), lw=1.0, label=name)
        axis.set_ylabel(f"PSD [{unit}]")
        axis.legend(loc="upper right", fontsize=8)
        axis.grid(alpha=0.3, which="both")
    axes[1].set_xlabel("frequency [Hz]")
    axes[1].set_xlim(0.0, min(float(f[-1]), 5.0) if len(f) else 5.0)
    figure.suptitle(title)
    return _save(figure, path)


def _save(figure: Figure, path: Path) -> Path:
    """Write ``figure`` to ``path`` (its folder made if needed) and free it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
