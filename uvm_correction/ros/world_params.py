"""``arm_plant``'s parameters of the physics world (``engine: mujoco``) and the world they describe.

The names mirror the scenario's ``world:`` section (:class:`~uvm_correction.core.world.config.WorldConfig`
and its parts): ``world.<key>`` for the world's own scalars, ``world.sea.<key>``,
``world.station_keeping.<key>``, ``world.vehicle_model.<key>``; the drive's servo as
``world.servo_<key>`` (``servo_rate`` and ``servo_bandwidth`` are the scenario's keys too; mode,
interpolation and torque limits are the node's own). Defaults are the dataclasses' own (the
BlueROV2 Heavy, calm water, station keeping on), so a node and a scenario that leave a key out
mean the same world. Vectors given per motion are in Fossen's (surge, sway, heave, roll, pitch,
yaw) order, as the sources give them; ``world.station_keeping.set_position`` / ``set_rpy`` empty
= where the vehicle starts.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

from uvm_correction.core.arm.description import ArmDescription
from uvm_correction.core.drives.engine_plant import DRIVES
from uvm_correction.core.drives.servo import (
    ALPHA_COMMAND_RATE,
    DEFAULT_BANDWIDTH,
    INTERPOLATIONS,
    SERVO_MODES,
    ServoParameters,
)
from uvm_correction.core.world.config import (
    ENGINES,
    INTEGRATORS,
    SPECTRA,
    VEHICLE_KINDS,
    JointDrive,
    SeaState,
    StationKeeping,
    VehicleModel,
    WorldConfig,
)
from uvm_correction.ros.params import ParameterError, ParameterSpec, ParameterValues

_SEA: dict[str, tuple[str, float | None, float | None]] = {
    "significant_height": ("[m] significant wave height Hs of the sea's spectrum; 0 = calm water", 0.0, 20.0),
    "peak_period": ("[s] peak period Tp of the spectrum", 0.5, 30.0),
    "spectrum": ("[-] jonswap or pierson_moskowitz", None, None),
    "gamma": ("[-] JONSWAP peak enhancement factor", 1.0, 10.0),
    "components": ("[-] number of wave components (random phases)", 1, 1000),
    "heading": ("[rad] direction the waves travel in the world frame, from +x counter-clockwise", -7.0, 7.0),
    "seed": ("[-] seed of the wave phases: the same seed, the same sea", 0, 2**31 - 1),
    "depth": ("[m] depth of the vehicle's centre C below the surface at the start", 0.0, 1000.0),
    "current": ("[m/s] the water's steady velocity, world frame (x, y, z)", -5.0, 5.0),
}
_STATION_KEEPING: dict[str, tuple[str, float | None, float | None]] = {
    "enabled": ("[bool] thrusters hold the set pose (ArduSub-style position hold on a DVL)", None, None),
    "position_bandwidth": ("[rad/s] closed-loop natural frequency of surge, sway, heave", 0.01, 50.0),
    "attitude_bandwidth": ("[rad/s] closed-loop natural frequency of roll, pitch, yaw", 0.01, 100.0),
    "integral_ratio": ("[-] the integral's corner sits this factor below the bandwidth", 1.0, 1000.0),
    "set_position": ("[m] the pose held, world frame; empty = where the vehicle starts", -1e4, 1e4),
    "set_rpy": ("[rad] the attitude held, roll-pitch-yaw about fixed axes; empty = the start's", -7.0, 7.0),
    "saturation_warning": ("[s] thrust at a limit for longer than this is a WARN status", 0.01, 60.0),
}
_VEHICLE_MODEL: dict[str, tuple[str, float | None, float | None]] = {
    "mass": ("[kg] the vehicle's dry mass (rigid body)", 0.01, 1e5),
    "volume": ("[m^3] displaced volume (buoyancy rho g V)", 0.0, 100.0),
    "inertia": ("[kg m^2] about roll, pitch, yaw at the centre of gravity", 0.0, 1e5),
    "centre_of_buoyancy": ("[m] from the centre of gravity, body frame (above it: restoring)", -10.0, 10.0),
    "added_mass": ("[kg, kg m^2] per motion (surge, sway, heave, roll, pitch, yaw)", 0.0, 1e5),
    "linear_damping": ("[N s/m, N m s] per motion (surge ... yaw)", 0.0, 1e5),
    "quadratic_damping": ("[N s^2/m^2, N m s^2] per motion (surge ... yaw)", 0.0, 1e5),
    "hull_size": (
        "[m] the hull's box (width x*, length y*, height z*) on C: an arm inside is refused",
        0.0,
        100.0,
    ),
}
_WORLD: dict[str, tuple[str, float | None, float | None]] = {
    "integrator": ("[-] the free vehicle's integrator: rk4 (momentum kept) or implicitfast", None, None),
    "water_density": ("[kg/m^3] 0 = no water (no buoyancy, no fluid forces)", 0.0, 2000.0),
    "water_viscosity": ("[Pa s] the water's viscosity", 0.0, 1.0),
    "fluid_forces": (
        "[bool] the links' drag (MuJoCo's ellipsoid model), the vehicle's damping and added mass",
        None,
        None,
    ),
    "arm_buoyancy": ("[-] displaced mass over mass of every arm link: 1 = neutrally buoyant", 0.0, 10.0),
}
SECTIONS: dict[str, tuple[type, dict[str, tuple[str, float | None, float | None]]]] = {
    "world.sea.": (SeaState, _SEA),
    "world.station_keeping.": (StationKeeping, _STATION_KEEPING),
    "world.vehicle_model.": (VehicleModel, _VEHICLE_MODEL),
}
"""Parameter prefix -> (the world's dataclass, {field: (description, minimum, maximum)})."""
NOT_PARAMETERS = {"thrusters"}
"""Fields of those dataclasses left at their defaults (the BlueROV2 Heavy's eight thrusters)."""


def _spec(name: str, default: object, text: str, low: float | None, high: float | None) -> ParameterSpec:
    if default is None:  # an optional vector: empty = None
        return ParameterSpec(name, [], text, minimum=low, maximum=high, read_only=True, list_type="float")
    if isinstance(default, tuple):
        return ParameterSpec(
            name, [float(v) for v in default], text, minimum=low, maximum=high, read_only=True
        )
    if isinstance(default, str):
        choices = (
            SPECTRA if name.endswith("spectrum") else INTEGRATORS if name.endswith("integrator") else None
        )
        return ParameterSpec(name, default, text, choices=choices, read_only=True)
    if isinstance(default, bool):
        return ParameterSpec(name, default, text, read_only=True)
    return ParameterSpec(name, default, text, minimum=low, maximum=high, read_only=True)  # type: ignore[arg-type]


def _section_specs() -> list[ParameterSpec]:
    specs = []
    for key, (text, low, high) in _WORLD.items():
        specs.append(_spec(f"world.{key}", getattr(WorldConfig, key), text, low, high))
    for prefix, (cls, table) in SECTIONS.items():
        defaults = cls()
        for field in dataclasses.fields(cls):
            if field.name in NOT_PARAMETERS:
                continue
            text, low, high = table[field.name]
            specs.append(_spec(prefix + field.name, getattr(defaults, field.name), text, low, high))
    return specs


WORLD_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec(
        "engine",
        "builtin",
        "builtin (the package's own decoupled joints, the paper's reference) or mujoco (the arm from its "
        "URDF by MuJoCo's parser on a vehicle body, in water) [-]",
        choices=ENGINES,
        read_only=True,
    ),
    ParameterSpec(
        "vehicle",
        "prescribed",
        "engine mujoco: prescribed (the vehicle body follows truth/vehicle_pose) or free (Fossen's vehicle "
        "in the sea with station keeping; this node then publishes truth/vehicle_pose and truth/imu) [-]",
        choices=VEHICLE_KINDS,
        read_only=True,
    ),
    ParameterSpec(
        "drive",
        "paper",
        "engine mujoco: paper (the CS and W(s) motor as joint torque) or servo (the arm's firmware position "
        "servo taking the commands at world.servo_rate) [-]",
        choices=DRIVES,
        read_only=True,
    ),
    ParameterSpec(
        "world.servo_rate",
        ALPHA_COMMAND_RATE,
        "[Hz] rate at which the servo takes the newest command (100 Alpha-class, 400-500 Bravo-class)",
        minimum=1.0,
        maximum=10000.0,
        read_only=True,
    ),
    ParameterSpec(
        "world.servo_bandwidth",
        DEFAULT_BANDWIDTH,
        "[rad/s] the servo loop's triple pole; gains from each joint's inertia",
        minimum=0.1,
        maximum=1000.0,
        read_only=True,
    ),
    ParameterSpec(
        "world.servo_mode",
        "position",
        "position or velocity commands [-]",
        choices=SERVO_MODES,
        read_only=True,
    ),
    ParameterSpec(
        "world.servo_interpolation",
        "extrapolate",
        "hold (staircase of the samples) or extrapolate (first-order hold of the samples) [-]",
        choices=INTERPOLATIONS,
        read_only=True,
    ),
    ParameterSpec(
        "world.servo_torque_limits",
        [],
        "[N m] the servo's torque limit, 1 value or 1 per joint; empty = the URDF's effort limits",
        minimum=0.0,
        read_only=True,
        list_type="float",
    ),
    *_section_specs(),
)
"""Every parameter of this module, in the order of the parameter table."""


def servo_parameters(values: ParameterValues) -> ServoParameters:
    return ServoParameters(
        command_rate=values.float("world.servo_rate"),
        mode=values.str("world.servo_mode"),  # type: ignore[arg-type]
        interpolation=values.str("world.servo_interpolation"),  # type: ignore[arg-type]
        bandwidth=values.float("world.servo_bandwidth"),
    )


def per_joint_values(values: ParameterValues, name: str, defaults: Sequence[float]) -> list[float]:
    """A list parameter of one value or one per joint (empty: ``defaults``); ParameterError names it."""
    given = values.floats(name)
    joints = len(defaults)
    if not given:
        return [float(v) for v in defaults]
    if len(given) not in (1, joints):
        raise ParameterError(f"parameter '{name}' = {given}: expected 1 value or 1 per joint ({joints})")
    if any(v <= 0.0 for v in given):
        raise ParameterError(f"parameter '{name}' = {given}: every value must be > 0")
    return given * joints if len(given) == 1 else given


def _section(values: ParameterValues, prefix: str, cls: type) -> object:
    kwargs: dict[str, object] = {}
    for field in dataclasses.fields(cls):
        if field.name in NOT_PARAMETERS:
            continue
        value = values[prefix + field.name]
        if isinstance(value, list):
            value = tuple(float(v) for v in value) if value else None
        kwargs[field.name] = value
    if cls is not StationKeeping:  # only station keeping has optional vectors
        kwargs = {k: v for k, v in kwargs.items() if v is not None}
    try:
        return cls(**kwargs)
    except ValueError as exc:
        raise ParameterError(f"parameters '{prefix}*': {exc}") from None


def world_config(
    values: ParameterValues, arm: ArmDescription, *, timestep: float, drive: JointDrive
) -> WorldConfig:
    """The :class:`WorldConfig` of the validated parameters (a ParameterError names the one that fits not)."""
    sections: Mapping[str, object] = {
        "sea": _section(values, "world.sea.", SeaState),
        "station_keeping": _section(values, "world.station_keeping.", StationKeeping),
        "vehicle_model": _section(values, "world.vehicle_model.", VehicleModel),
    }
    try:
        return WorldConfig(
            arm=arm,
            vehicle=values.str("vehicle"),
            timestep=timestep,
            integrator=values.str("world.integrator"),
            water_density=values.float("world.water_density"),
            water_viscosity=values.float("world.water_viscosity"),
            fluid_forces=values.bool("world.fluid_forces"),
            arm_buoyancy=values.float("world.arm_buoyancy"),
            drive=drive,
            **sections,  # type: ignore[arg-type]
        )
    except ValueError as exc:
        raise ParameterError(f"world parameters: {exc}") from None
