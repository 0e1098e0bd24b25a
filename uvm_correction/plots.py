"""Figures like the paper's Fig. 5 and Fig. 6, written as PNG files (matplotlib, no screen)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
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
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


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
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
