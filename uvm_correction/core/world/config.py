"""What a physics world is made of: the arm, the vehicle, the water, the sea, station keeping.

Every quantity is SI (m, kg, s, N, rad). Vectors given "in the body frame" are in the package's
vehicle body frame ``X*Y*Z*`` (right-forward-up, origin C = the vehicle's centre of gravity,
see :mod:`uvm_correction.core.rotation`); world vectors are in the world frame (z up).

The vehicle's own parameters are written per motion, in Fossen's (surge, sway, heave, roll,
pitch, yaw) order, because that is how the sources give them. In the body frame ``X*Y*Z*``
surge runs along +Y* (forward), sway along X* (starboard), heave along +Z*; roll turns about
Y*, pitch about X*, yaw about Z*. :func:`body_axes` makes that mapping once.

Defaults: BlueROV2 Heavy from the validated benchmark of von Benzon et al. (J. Mar. Sci. Eng.
2022, 10(12):1898); thrust limits from the T200 thruster's published curve at 16 V (about
5.25 kgf forward, 4.1 kgf reverse); hull size the maker's published outline (0.457 m long,
0.575 m wide with the Heavy's vertical thruster frames, 0.254 m high). See docs/world.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from uvm_correction.core.arm.description import ArmDescription

FloatArray = NDArray[np.float64]

VEHICLE_KINDS = ("prescribed", "free")
ENGINES = ("builtin", "mujoco")
SPECTRA = ("jonswap", "pierson_moskowitz")
INTEGRATORS = ("rk4", "implicitfast")

SURGE_SWAY_HEAVE_TO_BODY = (1, 0, 2)
"""Body axis index of surge, sway, heave (and of roll, pitch, yaw: about Y*, X*, Z*)."""

WATER_DENSITY = 1025.0
"""[kg/m^3] sea water."""
WATER_VISCOSITY = 1.07e-3
"""[Pa s] sea water at about 20 C."""
GRAVITY = 9.81
"""[m/s^2] as the rest of the package (``WaterProperties.gravity``)."""


def body_axes(per_motion: Sequence[float]) -> FloatArray:
    """Six values in (surge, sway, heave, roll, pitch, yaw) order -> the body axes' (x, y, z, rx, ry, rz)."""
    values = np.asarray(per_motion, dtype=float)
    if values.shape != (6,):
        raise ValueError(f"expected 6 values (surge, sway, heave, roll, pitch, yaw), got {values.shape}")
    out = np.empty(6)
    out[list(SURGE_SWAY_HEAVE_TO_BODY)] = values[:3]
    out[[3 + i for i in SURGE_SWAY_HEAVE_TO_BODY]] = values[3:]
    return out


def _positive(name: str, value: float, *, zero_ok: bool = False) -> None:
    if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not zero_ok):
        raise ValueError(f"{name}: must be finite and {'>= 0' if zero_ok else '> 0'}, got {value!r}")


def _finite_vector(name: str, value: Sequence[float], size: int, *, non_negative: bool = False) -> None:
    array = np.asarray(value, dtype=float)
    if array.shape != (size,) or not np.all(np.isfinite(array)) or (non_negative and np.any(array < 0.0)):
        kind = "finite, >= 0" if non_negative else "finite"
        raise ValueError(f"{name}: expected {size} {kind} values, got {list(value)}")


@dataclass(frozen=True)
class Thruster:
    """One thruster: where it acts and along which unit direction (body frame), its thrust range [N]."""

    position: tuple[float, float, float]
    direction: tuple[float, float, float]
    forward_limit: float = 51.5
    """[N] largest thrust along ``direction`` (T200 at 16 V: 5.25 kgf)."""
    reverse_limit: float = 40.2
    """[N] largest thrust against ``direction`` (T200 at 16 V: 4.1 kgf)."""


def _heavy_thrusters() -> tuple[Thruster, ...]:
    """The BlueROV2 Heavy's eight T200s in the body frame X*Y*Z* (right-forward-up).

    Four horizontal vectored thrusters at the corners, 45 degrees to the hull's axis
    (surge, sway, yaw); four vertical ones at the corners (heave, roll, pitch). Positions
    from the frame's published drawing, rounded to the centimetre.
    """
    s = math.sqrt(0.5)
    horizontal = [
        ((0.10, 0.16, -0.02), (-s, s, 0.0)),  # front right
        ((-0.10, 0.16, -0.02), (s, s, 0.0)),  # front left
        ((0.10, -0.16, -0.02), (s, s, 0.0)),  # rear right
        ((-0.10, -0.16, -0.02), (-s, s, 0.0)),  # rear left
    ]
    vertical = [
        ((0.22, 0.12, 0.0), (0.0, 0.0, 1.0)),
        ((-0.22, 0.12, 0.0), (0.0, 0.0, 1.0)),
        ((0.22, -0.12, 0.0), (0.0, 0.0, 1.0)),
        ((-0.22, -0.12, 0.0), (0.0, 0.0, 1.0)),
    ]
    return tuple(Thruster(p, d) for p, d in horizontal + vertical)


@dataclass(frozen=True)
class VehicleModel:
    """Fossen's model of the vehicle (defaults: BlueROV2 Heavy, see the module text)."""

    mass: float = 13.5
    """[kg] dry mass, the rigid body's."""
    volume: float = 0.0134
    """[m^3] displaced volume (buoyancy rho g V)."""
    inertia: tuple[float, float, float] = (0.26, 0.23, 0.37)
    """[kg m^2] about roll, pitch, yaw (at the centre of gravity)."""
    centre_of_buoyancy: tuple[float, float, float] = (0.0, 0.0, 0.01)
    """[m] body frame, from the centre of gravity C (above it: roll and pitch come back)."""
    added_mass: tuple[float, float, float, float, float, float] = (6.36, 7.12, 18.68, 0.189, 0.135, 0.222)
    """[kg, kg m^2] (surge, sway, heave, roll, pitch, yaw)."""
    linear_damping: tuple[float, float, float, float, float, float] = (13.7, 0.0, 33.0, 0.0, 0.8, 0.0)
    """[N s/m, N m s] (surge ... yaw)."""
    quadratic_damping: tuple[float, float, float, float, float, float] = (
        141.0,
        217.0,
        190.0,
        1.19,
        0.47,
        1.5,
    )
    """[N s^2/m^2, N m s^2] (surge ... yaw)."""
    hull_size: tuple[float, float, float] = (0.575, 0.457, 0.254)
    """[m] the hull's box (x* width, y* length, z* height), centred on C: an arm mounted inside is refused."""
    thrusters: tuple[Thruster, ...] = field(default_factory=_heavy_thrusters)

    def __post_init__(self) -> None:
        _positive("vehicle.mass", self.mass)
        _positive("vehicle.volume", self.volume, zero_ok=True)
        _finite_vector("vehicle.inertia", self.inertia, 3, non_negative=True)
        if min(self.inertia) <= 0.0:
            raise ValueError(f"vehicle.inertia: every value must be > 0, got {list(self.inertia)}")
        _finite_vector("vehicle.centre_of_buoyancy", self.centre_of_buoyancy, 3)
        for key in ("added_mass", "linear_damping", "quadratic_damping"):
            _finite_vector(f"vehicle.{key}", getattr(self, key), 6, non_negative=True)
        _finite_vector("vehicle.hull_size", self.hull_size, 3, non_negative=True)
        for i, thruster in enumerate(self.thrusters):
            _finite_vector(f"vehicle.thrusters[{i}].position", thruster.position, 3)
            _finite_vector(f"vehicle.thrusters[{i}].direction", thruster.direction, 3)
            if not abs(np.linalg.norm(thruster.direction) - 1.0) < 1e-6:
                raise ValueError(f"vehicle.thrusters[{i}].direction: must be a unit vector")
            _positive(f"vehicle.thrusters[{i}].forward_limit", thruster.forward_limit, zero_ok=True)
            _positive(f"vehicle.thrusters[{i}].reverse_limit", thruster.reverse_limit, zero_ok=True)


@dataclass(frozen=True)
class SeaState:
    """The water's motion: a current and a seeded spectrum of linear (Airy) waves.

    The waves travel along ``heading`` (world frame, from +x counter-clockwise); their
    orbital velocity decays as ``exp(-k d)`` with the depth d of the point below the surface
    (deep water, ``k = omega^2 / g``). ``significant_height`` 0 = calm water.
    """

    significant_height: float = 0.0
    """[m] Hs of the spectrum."""
    peak_period: float = 5.0
    """[s] Tp."""
    spectrum: str = "jonswap"
    """``jonswap`` (peak enhancement ``gamma``) or ``pierson_moskowitz``."""
    gamma: float = 3.3
    """JONSWAP peak enhancement factor (3.3: the mean North Sea value)."""
    components: int = 64
    """Number of wave components (random phases, equal frequency bins)."""
    heading: float = 0.0
    """[rad] direction the waves travel, world frame."""
    seed: int = 1
    """Phases' random seed: the same seed, the same sea."""
    depth: float = 3.0
    """[m] depth of the vehicle's centre C below the surface at the start (world z = 0 there)."""
    current: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """[m/s] the water's steady velocity, world frame."""

    def __post_init__(self) -> None:
        _positive("sea.significant_height", self.significant_height, zero_ok=True)
        _positive("sea.peak_period", self.peak_period)
        if self.spectrum not in SPECTRA:
            raise ValueError(f"sea.spectrum: must be one of {SPECTRA}, got {self.spectrum!r}")
        _positive("sea.gamma", self.gamma)
        if self.components < 1:
            raise ValueError(f"sea.components: must be >= 1, got {self.components}")
        _positive("sea.depth", self.depth, zero_ok=True)
        _finite_vector("sea.current", self.current, 3)
        if not math.isfinite(self.heading):
            raise ValueError(f"sea.heading: must be finite, got {self.heading!r}")


@dataclass(frozen=True)
class StationKeeping:
    """The station-keeping controller: a PID per motion holding the set pose (see docs/world.md).

    Gains are written as a closed loop's natural frequency per motion: for motion i with
    effective inertia ``m_i`` (rigid body + added mass) the loop is made critically damped
    at ``omega_i``: ``Kp = m_i omega_i^2``, ``Kd = 2 m_i omega_i - linear damping``,
    ``Ki = Kp omega_i / integral_ratio``.
    """

    enabled: bool = True
    """Thrusters on, holding the set pose (false: no thrust at all)."""
    position_bandwidth: float = 1.0
    """[rad/s] surge, sway, heave: a DVL-fed position loop (ArduSub's position hold is of this order)."""
    attitude_bandwidth: float = 4.0
    """[rad/s] roll, pitch, yaw: IMU-fed, faster than position."""
    integral_ratio: float = 10.0
    """The integral's corner sits this factor below the bandwidth."""
    set_position: tuple[float, float, float] | None = None
    """[m] world frame; None = where the vehicle starts."""
    set_rpy: tuple[float, float, float] | None = None
    """[rad] attitude (roll, pitch, yaw about the world's fixed axes); None = the start attitude."""
    saturation_warning: float = 1.0
    """[s] thrust held at a limit for longer than this is reported (``thrust_saturated_for``)."""

    def __post_init__(self) -> None:
        _positive("station_keeping.position_bandwidth", self.position_bandwidth)
        _positive("station_keeping.attitude_bandwidth", self.attitude_bandwidth)
        _positive("station_keeping.integral_ratio", self.integral_ratio)
        _positive("station_keeping.saturation_warning", self.saturation_warning)
        if self.set_position is not None:
            _finite_vector("station_keeping.set_position", self.set_position, 3)
        if self.set_rpy is not None:
            _finite_vector("station_keeping.set_rpy", self.set_rpy, 3)


@dataclass(frozen=True)
class JointDrive:
    """What a joint's drive puts into the engine besides its torque: reflected inertia and damping.

    A geared motor of gear ratio N adds its rotor's inertia ``N^2 J`` to the joint
    (``armature``) and, driven by a voltage, the back-EMF damping ``N^2 km kw / Ra``
    (``damping``); a servo drive adds its own. Both are one value per joint or one for all.
    """

    armature: tuple[float, ...] = (0.0,)
    """[kg m^2] per joint (or one for every joint)."""
    damping: tuple[float, ...] = (0.0,)
    """[N m s/rad] per joint (or one for every joint)."""

    def per_joint(self, joints: int) -> tuple[FloatArray, FloatArray]:
        values = []
        for key in ("armature", "damping"):
            array = np.asarray(getattr(self, key), dtype=float).reshape(-1)
            if array.size not in (1, joints) or not np.all(np.isfinite(array)) or np.any(array < 0.0):
                raise ValueError(f"drive.{key}: expected 1 or {joints} finite values >= 0, got {list(array)}")
            values.append(np.broadcast_to(array, (joints,)).copy())
        return values[0], values[1]


@dataclass(frozen=True)
class WorldConfig:
    """One physics world: the arm on the vehicle, in water (see the module text for frames)."""

    arm: ArmDescription
    vehicle: str = "prescribed"
    """``prescribed``: the vehicle follows :meth:`MujocoWorld.set_vehicle_state`; ``free``: Fossen's model."""
    timestep: float = 1e-3
    """[s] physics step."""
    integrator: str = "rk4"
    """The free vehicle's: ``rk4`` (momentum kept to 1e-9 m at 1 ms, first-order ones drift 1e-5 m
    per second of arm swing) or ``implicitfast``; the prescribed vehicle always steps with
    ``implicitfast`` (its base force is set between the engine's two half-steps)."""
    water_density: float = WATER_DENSITY
    """[kg/m^3]; 0 = no water (no buoyancy, no fluid forces)."""
    water_viscosity: float = WATER_VISCOSITY
    """[Pa s]."""
    gravity: float = GRAVITY
    """[m/s^2]."""
    fluid_forces: bool = True
    """The links' drag (MuJoCo's ellipsoid model) and the vehicle's damping and added mass."""
    arm_buoyancy: float = 1.0
    """Displaced mass over mass of every arm link: 1 = neutrally buoyant (the paper's arm)."""
    vehicle_model: VehicleModel = field(default_factory=VehicleModel)
    sea: SeaState = field(default_factory=SeaState)
    station_keeping: StationKeeping = field(default_factory=StationKeeping)
    drive: JointDrive = field(default_factory=JointDrive)
    neutral_vehicle: bool = False
    """Buoyancy set equal to the vehicle's weight (the momentum test), whatever ``vehicle_model.volume``."""

    def __post_init__(self) -> None:
        if self.vehicle not in VEHICLE_KINDS:
            raise ValueError(f"world.vehicle: must be one of {VEHICLE_KINDS}, got {self.vehicle!r}")
        _positive("world.timestep", self.timestep)
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"world.integrator: must be one of {INTEGRATORS}, got {self.integrator!r}")
        if self.timestep > 0.01:
            raise ValueError(f"world.timestep: {self.timestep} s is too coarse for the arm (at most 0.01 s)")
        _positive("world.water_density", self.water_density, zero_ok=True)
        _positive("world.water_viscosity", self.water_viscosity, zero_ok=True)
        _positive("world.gravity", self.gravity, zero_ok=True)
        _positive("world.arm_buoyancy", self.arm_buoyancy, zero_ok=True)
