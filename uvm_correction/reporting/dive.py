"""What the report says about a recorded dive: the vehicle's excursion, velocity and spectrum over the
run's window, what the bag reading skipped, the stated sensor noise and the arm's binding limit."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uvm_correction.core.vehicle.recorded import RecordedVehicle
from uvm_correction.core.vehicle.sensor_model import NS_PER_S

FloatArray = NDArray[np.float64]

SPECTRUM_RATE = 50.0
"""[Hz] the smoothed motion is sampled at this rate for its spectrum (motion of a hovering vehicle
lies far below its 25 Hz Nyquist frequency)."""

ENERGY_FRACTION = 0.9
"""The report gives the frequency below which this fraction of the motion's energy lies."""


@dataclass(frozen=True)
class MotionSpectrum:
    """One-sided power spectral densities of the motion's coordinates (mean and trend removed)."""

    frequency: FloatArray  # (F,) [Hz]
    position: FloatArray  # (F, 3) [m^2/Hz] x, y, z
    attitude: FloatArray  # (F, 3) [rad^2/Hz] alpha (trim), beta (yaw), gamma (roll)

    def peak(self, density: FloatArray) -> float:
        """[Hz] where the summed density of the coordinates is largest (0 Hz excluded)."""
        total = density.sum(axis=1)
        return float(self.frequency[1 + int(np.argmax(total[1:]))]) if len(total) > 1 else 0.0

    def bandwidth(self, density: FloatArray) -> float:
        """[Hz] the frequency below which ENERGY_FRACTION of the summed energy lies."""
        cumulative = np.cumsum(density.sum(axis=1))
        if cumulative[-1] <= 0.0:
            return 0.0
        return float(self.frequency[int(np.searchsorted(cumulative, ENERGY_FRACTION * cumulative[-1]))])


def _psd(values: FloatArray, rate: float) -> FloatArray:
    """Hann-windowed periodogram per column of ``values`` (N, C) after removing a linear trend."""
    n = len(values)
    t = np.arange(n, dtype=float)
    design = np.stack([np.ones(n), t], axis=1)
    coefficients, *_ = np.linalg.lstsq(design, values, rcond=None)
    window = np.hanning(n)[:, None]
    spectrum = np.fft.rfft((values - design @ coefficients) * window, axis=0)
    density = (np.abs(spectrum) ** 2) / (rate * np.sum(window**2))
    density[1:-1] *= 2.0
    return np.asarray(density)


def motion_spectrum(recording: RecordedVehicle, window: tuple[float, float]) -> MotionSpectrum:
    """The spectrum of the smoothed motion over ``window`` [s]."""
    times = np.arange(window[0], window[1] + 0.5 / SPECTRUM_RATE, 1.0 / SPECTRUM_RATE)
    times = times[times <= window[1]]
    samples = recording.motion.sample(times)
    return MotionSpectrum(
        np.asarray(np.fft.rfftfreq(len(times), 1.0 / SPECTRUM_RATE), dtype=np.float64),
        _psd(samples.position, SPECTRUM_RATE),
        _psd(samples.angles, SPECTRUM_RATE),
    )


def dive_lines(recording: RecordedVehicle, window: tuple[float, float]) -> list[str]:
    """The recorded vehicle's lines of the report (module text), over ``window`` [s]."""
    times = np.linspace(window[0], window[1], max(2, round((window[1] - window[0]) * SPECTRUM_RATE) + 1))
    s = recording.motion.sample(times)
    span = np.ptp(s.position, axis=0) * 1e3
    from_mean = float(np.max(np.linalg.norm(s.position - s.position.mean(axis=0), axis=1))) * 1e3
    speed = np.linalg.norm(s.velocity, axis=1) * 1e3
    angles = np.ptp(s.angles, axis=0) * 1e3
    rate = float(np.max(np.linalg.norm(s.angular_velocity_body(), axis=1)))
    spectrum = motion_spectrum(recording, window)
    streams = ", ".join(f"{topic} {hz:.1f} Hz" for topic, hz in recording.rates.items())
    skipped = ", ".join(f"{n} {what}" for what, n in recording.skipped.items()) or "none"
    gaps = (
        ", ".join(
            f"{topic} {count} (longest {longest:.2f} s)"
            for topic, (count, longest) in recording.gaps.items()
            if count
        )
        or "none"
    )
    shown = _fix_scatter(recording, window)
    return [
        f"recorded vehicle: {recording.source}",
        f"  streams over the window: {streams}; skipped: {skipped}; gaps: {gaps}",
        f"  excursion over [{window[0]:g}, {window[1]:g}] s: x {span[0]:.1f}, y {span[1]:.1f}, "
        f"z {span[2]:.1f} mm "
        f"peak to peak, at most {from_mean:.1f} mm from its mean; speed max {np.max(speed):.1f} mm/s, "
        f"RMS {np.sqrt(np.mean(speed**2)):.1f} mm/s",
        f"  attitude: trim {angles[0]:.1f}, yaw {angles[1]:.1f}, roll {angles[2]:.1f} mrad peak to peak; "
        f"body rate max {rate:.3f} rad/s",
        f"  motion energy: position peaks at {spectrum.peak(spectrum.position):.2f} Hz "
        f"({ENERGY_FRACTION:.0%} below {spectrum.bandwidth(spectrum.position):.2f} Hz), attitude at "
        f"{spectrum.peak(spectrum.attitude):.2f} Hz ({ENERGY_FRACTION:.0%} below "
        f"{spectrum.bandwidth(spectrum.attitude):.2f} Hz)",
        f"  stated sensor noise: position {recording.stated_position_std * 1e3:.3f} mm "
        f"({recording.noise_source[0]}), attitude {recording.stated_attitude_std * 1e3:.3f} mrad "
        f"({recording.noise_source[1]})",
        "  learned from the dive: the fixes scatter about the smoothed poses by "
        + (
            "x {:.3f}, y {:.3f}, z {:.3f} mm RMS (their noise as the dive shows it; the smoother follows "
            "them part of the way, which pulls it down)".format(*(shown * 1e3))
            if shown is not None
            else "(fewer than two fixes in the window)"
        ),
    ]


def _fix_scatter(recording: RecordedVehicle, window: tuple[float, float]) -> FloatArray | None:
    """[m] per axis, the RMS of the fixes stamped in ``window`` about the smoothed motion at their
    stamps (None with fewer than two)."""
    fixes = [f for f in recording.navigation.nav if window[0] <= f.stamp_ns / NS_PER_S <= window[1]]
    if len(fixes) < 2:
        return None
    times = np.array([f.stamp_ns / NS_PER_S for f in fixes])
    residual = np.array([f.position for f in fixes]) - recording.motion.sample(times).position
    return np.asarray(np.sqrt(np.mean(residual**2, axis=0)))
