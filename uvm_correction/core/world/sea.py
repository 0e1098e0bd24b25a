"""The water's velocity and acceleration at a point: a current plus a seeded sum of linear waves.

Each component i (deep-water Airy wave, amplitude ``a_i``, frequency ``omega_i``, wavenumber
``k_i = omega_i^2 / g``, random phase ``phi_i``) travelling along the unit vector ``e`` (world
horizontal) gives at horizontal position ``x`` and depth ``d`` below the surface::

    theta = omega_i t - k_i (e . x) + phi_i
    u_horizontal = a_i omega_i exp(-k_i d) cos(theta) e
    u_vertical   = a_i omega_i exp(-k_i d) sin(theta)

Amplitudes from the spectrum ``S(omega)`` over equal bins: ``a_i = sqrt(2 S(omega_i) d_omega)``,
so that ``Hs = 4 sqrt(sum a_i^2 / 2)`` (checked in the tests). Spectra: Pierson-Moskowitz in
its ITTC form parameterised by (Hs, Tp), and JONSWAP as PM times ``gamma^r`` renormalised to
the same Hs. The frequency band is [0.5, 3] times the peak frequency (over 99 % of the energy).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from uvm_correction.core.world.config import GRAVITY, SeaState

FloatArray = NDArray[np.float64]

BAND = (0.5, 3.0)
"""Frequency band of the components, in units of the peak frequency."""


def spectrum(state: SeaState, omega: FloatArray) -> FloatArray:
    """S(omega) [m^2 s/rad] of ``state`` at the frequencies ``omega`` [rad/s]."""
    hs, wp = state.significant_height, 2.0 * math.pi / state.peak_period
    pm = 5.0 / 16.0 * hs**2 * wp**4 / omega**5 * np.exp(-1.25 * (wp / omega) ** 4)
    if state.spectrum == "pierson_moskowitz":
        return np.asarray(pm)
    sigma = np.where(omega <= wp, 0.07, 0.09)
    peak = state.gamma ** np.exp(-((omega - wp) ** 2) / (2.0 * sigma**2 * wp**2))
    shaped = pm * peak
    # Renormalise to the stated Hs (JONSWAP's energy differs from PM's by the peak factor).
    fine = np.linspace(BAND[0] * wp, BAND[1] * wp, 4000)
    fine_pm = 5.0 / 16.0 * hs**2 * wp**4 / fine**5 * np.exp(-1.25 * (wp / fine) ** 4)
    fine_sigma = np.where(fine <= wp, 0.07, 0.09)
    fine_peak = state.gamma ** np.exp(-((fine - wp) ** 2) / (2.0 * fine_sigma**2 * wp**2))
    ratio = np.trapezoid(fine_pm, fine) / np.trapezoid(fine_pm * fine_peak, fine)
    return np.asarray(shaped * ratio)


class Sea:
    """The water's velocity and acceleration (world frame) at a world point and time."""

    def __init__(self, state: SeaState, gravity: float = GRAVITY, surface_z: float | None = None) -> None:
        self.state = state
        self.current = np.array(state.current, dtype=float)
        self.surface_z = state.depth if surface_z is None else surface_z
        """World z of the still surface: the vehicle starts at z = 0, ``depth`` below it."""
        self.calm = state.significant_height == 0.0
        count = state.components
        wp = 2.0 * math.pi / state.peak_period
        edges = np.linspace(BAND[0] * wp, BAND[1] * wp, count + 1)
        self.omega = 0.5 * (edges[1:] + edges[:-1])
        d_omega = float(edges[1] - edges[0])
        self.amplitude = (
            np.sqrt(2.0 * spectrum(state, self.omega) * d_omega) if not self.calm else np.zeros(count)
        )
        if not self.calm and not gravity > 0.0:
            raise ValueError("sea: waves need gravity > 0 (deep-water dispersion k = omega^2 / g)")
        self.wavenumber = self.omega**2 / gravity if gravity > 0.0 else np.zeros(count)
        self.phase = np.random.default_rng(state.seed).uniform(0.0, 2.0 * math.pi, count)
        self.direction = np.array([math.cos(state.heading), math.sin(state.heading)])
        self._speed = self.amplitude * self.omega

    def significant_height(self) -> float:
        """Hs of the components as drawn: ``4 sqrt(variance of the elevation)``."""
        return float(4.0 * math.sqrt(float(np.sum(self.amplitude**2)) / 2.0))

    def water_motion(self, point: FloatArray, time: float) -> tuple[FloatArray, FloatArray]:
        """(velocity [m/s], acceleration [m/s^2]) of the water at ``point`` (world) at ``time``."""
        if self.calm:
            return self.current.copy(), np.zeros(3)
        depth = max(self.surface_z - float(point[2]), 0.0)
        along = self.direction[0] * float(point[0]) + self.direction[1] * float(point[1])
        # exp(i theta): u cos(theta) is its real part and u sin(theta) its imaginary part; d/dt
        # brings i omega. Two sums give the four (one complex exp instead of cos, sin apart).
        phasor = np.exp(1j * (self.omega * time - self.wavenumber * along + self.phase))
        weight = self._speed * np.exp(-self.wavenumber * depth)
        s0 = complex(weight @ phasor)
        s1 = complex((weight * self.omega) @ phasor)
        horizontal, vertical, d_h, d_v = s0.real, s0.imag, -s1.imag, s1.real
        e = self.direction
        velocity = self.current + np.array([horizontal * e[0], horizontal * e[1], vertical])
        acceleration = np.array([d_h * e[0], d_h * e[1], d_v])
        return velocity, acceleration
