"""The scenario's ``world:`` section: run the scenario on the physics engine (docs/world.md).

Keys (every one optional; unknown keys are refused, naming them)::

    world:
      engine: mujoco              # builtin (the decoupled W(s) plant, no engine) or mujoco
      vehicle: prescribed         # prescribed (follows vehicle_motion) or free (Fossen's model)
      drive: paper                # paper (W(s) motor + the scenario's CS) or servo (the arm's firmware)
      load_feedforward: drag      # paper drive: the arm's load from the package's model added to the CS
                                  # (none; rigid: links' inertia, Coriolis, base motion, net weight;
                                  # drag: and the package's strip-theory drag; water: and its added mass)
      cs_integral: true           # paper drive: the feedforward CS with an integral, its three poles at the
                                  # CS's bandwidth (false: the paper's PD CS)
      servo_rate: 100.0           # [Hz] the servo's command rate (Alpha class 100, Bravo class 400)
      servo_bandwidth: 30.0       # [rad/s] the servo's closed-loop triple pole
      timestep: 0.001             # [s] physics step
      integrator: rk4             # the free vehicle's (rk4 or implicitfast)
      arm_buoyancy: 1.0           # displaced mass over mass of the arm's links
      vehicle_model: {...}        # VehicleModel fields (core/world/config.py): mass, volume, ...
      sea: {...}                  # SeaState fields: significant_height, peak_period, seed, depth, current ...
      station_keeping: {...}      # StationKeeping fields: enabled, position_bandwidth, ...

Lists become tuples; numbers are checked by the world's own dataclasses, whose messages name
the key.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from uvm_correction.core.world.config import ENGINES, VEHICLE_KINDS, SeaState, StationKeeping, VehicleModel

DRIVES = ("paper", "servo")
LOAD_FEEDFORWARDS = ("none", "rigid", "drag", "water")
KEYS = {
    "load_feedforward",
    "cs_integral",
    "engine",
    "vehicle",
    "drive",
    "servo_rate",
    "servo_bandwidth",
    "timestep",
    "integrator",
    "arm_buoyancy",
    "vehicle_model",
    "sea",
    "station_keeping",
}


class WorldSectionError(ValueError):
    """A ``world:`` section that cannot be used; the message names the key."""


@dataclass(frozen=True)
class WorldSection:
    """The parsed ``world:`` section (module text)."""

    engine: str = "mujoco"
    """``builtin`` (the decoupled W(s) plant, no engine) or ``mujoco``."""
    vehicle: str = "prescribed"
    """``prescribed`` (follows ``vehicle_motion``) or ``free`` (Fossen's model in the sea)."""
    drive: str = "paper"
    """``paper`` (W(s) motor as joint torque with the scenario's CS) or ``servo`` (the arm's firmware)."""
    load_feedforward: str = "drag"
    """The paper drive's load feedforward (core/drives/load_feedforward.py): ``none``, ``rigid`` (the
    links' inertia, Coriolis terms, the base's motion, net weight), ``drag`` (and the package's
    strip-theory drag: the terms the engine's water has) or ``water`` (and its added mass too)."""
    cs_integral: bool = True
    """The paper drive's feedforward CS with an integral on the engine, the loop's three poles at the
    CS's bandwidth (core/drives/load_feedforward.py); false: the paper's PD CS."""
    servo_rate: float = 100.0
    """[Hz] the servo's command rate (Alpha class 100, Bravo class 400)."""
    servo_bandwidth: float = 30.0
    """[rad/s] the servo's closed-loop triple pole."""
    timestep: float = 1e-3
    """[s] physics step; must equal ``simulation.control_period``."""
    integrator: str = "rk4"
    """The free vehicle's integrator: ``rk4`` or ``implicitfast``."""
    arm_buoyancy: float = 1.0
    """Displaced mass over mass of every arm link (1: neutrally buoyant)."""
    vehicle_model: VehicleModel = field(default_factory=VehicleModel)
    """The vehicle (keys: the ``world.vehicle_model`` table)."""
    sea: SeaState = field(default_factory=SeaState)
    """The current and the waves (keys: the ``world.sea`` table)."""
    station_keeping: StationKeeping = field(default_factory=StationKeeping)
    """The station-keeping controller (keys: the ``world.station_keeping`` table)."""

    def with_sea(self, significant_height: float, peak_period: float) -> WorldSection:
        """The same world in another sea state (the envelope's sweep)."""
        sea = dataclasses.replace(self.sea, significant_height=significant_height, peak_period=peak_period)
        return dataclasses.replace(self, sea=sea)


def _tupled(value: object) -> object:
    if isinstance(value, list):
        return tuple(_tupled(v) for v in value)
    return value


def _dataclass_section(kind: type, data: object, key: str) -> Any:
    if data is None:
        return kind()
    if not isinstance(data, Mapping):
        raise WorldSectionError(f"world.{key}: expected a mapping, got {type(data).__name__}")
    names = {f.name for f in dataclasses.fields(kind) if f.name != "thrusters"}
    unknown = sorted(set(map(str, data)) - names)
    if unknown:
        raise WorldSectionError(
            f"world.{key}.{unknown[0]}: unknown key (allowed: {', '.join(sorted(names))})"
        )
    try:
        return kind(**{name: _tupled(value) for name, value in data.items()})
    except (TypeError, ValueError) as error:
        raise WorldSectionError(f"world.{key}: {error}") from None


def world_section(data: object) -> WorldSection | None:
    """The section of a scenario mapping's ``world`` value (None when absent)."""
    if data is None:
        return None
    if not isinstance(data, Mapping):
        raise WorldSectionError(f"world: expected a mapping, got {type(data).__name__}")
    unknown = sorted(set(map(str, data)) - KEYS)
    if unknown:
        raise WorldSectionError(f"world.{unknown[0]}: unknown key (allowed: {', '.join(sorted(KEYS))})")
    engine = data.get("engine", "mujoco")
    if engine not in ENGINES:
        raise WorldSectionError(f"world.engine: {engine!r} is not one of {', '.join(ENGINES)}")
    vehicle = data.get("vehicle", "prescribed")
    if vehicle not in VEHICLE_KINDS:
        raise WorldSectionError(f"world.vehicle: {vehicle!r} is not one of {', '.join(VEHICLE_KINDS)}")
    drive = data.get("drive", "paper")
    if drive not in DRIVES:
        raise WorldSectionError(f"world.drive: {drive!r} is not one of {', '.join(DRIVES)}")
    load_feedforward = data.get("load_feedforward", "drag")
    if load_feedforward not in LOAD_FEEDFORWARDS:
        raise WorldSectionError(
            f"world.load_feedforward: {load_feedforward!r} is not one of {', '.join(LOAD_FEEDFORWARDS)}"
        )
    cs_integral = data.get("cs_integral", True)
    if not isinstance(cs_integral, bool):
        raise WorldSectionError(f"world.cs_integral: expected true or false, got {cs_integral!r}")
    plain = {}
    for key in (
        "vehicle",
        "servo_rate",
        "servo_bandwidth",
        "timestep",
        "integrator",
        "arm_buoyancy",
    ):
        if key in data:
            plain[key] = data[key]
    for key in ("servo_rate", "servo_bandwidth", "timestep", "arm_buoyancy"):
        value = plain.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
            raise WorldSectionError(f"world.{key}: expected a number, got {value!r}")
    return WorldSection(
        engine=str(engine),
        drive=str(drive),
        load_feedforward=str(load_feedforward),
        cs_integral=cs_integral,
        vehicle_model=_dataclass_section(VehicleModel, data.get("vehicle_model"), "vehicle_model"),
        sea=_dataclass_section(SeaState, data.get("sea"), "sea"),
        station_keeping=_dataclass_section(StationKeeping, data.get("station_keeping"), "station_keeping"),
        **plain,
    )
