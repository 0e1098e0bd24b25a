"""Scenario files: one YAML per scenario in ``config/``, checked key by key.

A scenario fixes everything a run needs: the path (eq. 1), the vehicle's
motion, the arm and its mount point, the actuators, the control law, the
measurement quality and the run's length and period. Unknown keys, missing
required keys, wrong types and out-of-range values are refused with a
:class:`ScenarioError` that names the key path (``trajectory.speed``).
YAML is read with ``yaml.safe_load``: no tags, no code.

The ``arm:`` section takes the keys of
:class:`~uvm_correction.core.arm.description.ArmDescription` (``urdf`` relative
to the scenario's folder, ``base_link``, ``tip_link``, ``joints``,
``mount_position``, ``mount_rpy``, ``velocity_limits``, ``acceleration_limits``,
``target_mode``); ``trajectory.orientation_rpy`` [rad] is the tool's fixed
world orientation in ``pose`` mode (roll-pitch-yaw about fixed world axes, as
URDF ``rpy``). Whether the URDF fits these keys is checked when the arm is
built (:func:`~uvm_correction.core.arm.closed_form.arm_from_description`).

The ``actuator:`` section takes the fields of
:class:`~uvm_correction.core.drives.actuator.ActuatorParameters` (``resistance``,
``back_emf_constant``, ``torque_constant``, ``rotor_inertia``, ``gear_ratio``,
``voltage_limit``), each one number for every joint or a list of one per
joint; absent keys keep the paper's motor.

The ``vehicle_bag:`` section (instead of ``vehicle_motion:``) takes the vehicle from a recorded
bag (:class:`VehicleBagSpec`: ``bag`` relative to the scenario's folder, ``pose_topic``,
``imu_topic``, ``world_convention``, ``body_convention``, ``start``, ``duration``). The scenario
then only names it; :func:`uvm_correction.bags.vehicle_bag.with_recording` reads the bag and
attaches the :class:`~uvm_correction.core.vehicle.recorded.RecordedVehicle` the runners use.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from uvm_correction.core.arm.description import TARGET_MODES, ArmDescription, rpy_matrix
from uvm_correction.core.drives.actuator import (
    ACTUATOR_FIELDS,
    ActuatorParameters,
    ActuatorValueError,
    actuators_per_joint,
)
from uvm_correction.core.program.expression import ExpressionError, compile_expression
from uvm_correction.core.program.trajectory import ProgramTrajectory, SpeedProfile
from uvm_correction.core.runners.world_scenario import WorldSection, WorldSectionError, world_section
from uvm_correction.core.vehicle.frame_convention import BODY_CONVENTIONS, WORLD_CONVENTIONS
from uvm_correction.core.vehicle.motion import VehicleMotion
from uvm_correction.core.vehicle.recorded import RecordedMotion, RecordedVehicle
from uvm_correction.core.vehicle.sensor_model import (
    SensorParameterError,
    SensorParameters,
    load_sensor_preset,
)
from uvm_correction.paths import config_dir

PAPER_SCENARIO = "paper_scenario.yaml"
CONTROL_LAWS = ("feedforward", "proportional")


class ScenarioError(ValueError):
    """A scenario file or mapping that cannot be used; the message names the key."""


@dataclass(frozen=True)
class MeasurementModel:
    """Quality of the navigation system and gyros, and how the correction uses them.

    The sensor fields are those of :class:`~uvm_correction.core.vehicle.sensor_model.SensorParameters`
    (same names, units and defaults; see that module).

    ``estimator`` True (the shipped scenario's choice): the correction takes the vehicle's
    pose from :class:`~uvm_correction.core.vehicle.estimator.VehicleEstimator` fed by
    :class:`~uvm_correction.core.vehicle.sensor_model.SensorModel` at the sensors' rates and delays,
    each control tick using only what was delivered by then; ``blend_time`` [s] overrides the
    estimator's output blending (None: its default).

    ``estimator`` False (the default, so that a scenario written before the estimator keeps
    its meaning) is the direct path: the motion sampled at every control tick ``latency``
    late, with white ``position_noise`` and ``attitude_noise`` (per angle) added, fed to
    eq. (2) as measured; the other sensor fields are then unused.

    ``preset``: the name or path of the ``config/sensors`` preset the fields were read from.
    """

    position_noise: float = 0.0
    attitude_noise: float = 0.0
    latency: float = 0.0
    seed: int = 1
    nav_rate: float = 50.0
    gyro_rate: float = 100.0
    rate_noise: float = 0.0
    acceleration_noise: float = 0.0
    gyro_bias: float = 0.0
    gyro_bias_walk: float = 0.0
    accel_bias: float = 0.0
    accel_bias_walk: float = 0.0
    position_fix: str = "dvl_ins"
    position_drift_walk: float = 0.0
    outlier_probability: float = 0.0
    outlier_magnitude: float = 0.0
    nav_latency: float | None = None
    gyro_latency: float | None = None
    latency_jitter: float = 0.0
    stated_position_noise: float | None = None
    preset: str | None = None
    estimator: bool = False
    blend_time: float | None = None

    def sensor_parameters(self) -> SensorParameters:
        """The sensor model's parameters (SensorParameterError if they are inconsistent)."""
        return SensorParameters(**{key: getattr(self, key) for key in SensorParameters.names()})

    @classmethod
    def from_sensors(cls, params: SensorParameters, **changes: Any) -> MeasurementModel:
        """The model of a sensor set (with ``preset``, ``estimator`` or ``blend_time`` in ``changes``)."""
        return cls(**params.to_mapping(), **changes)


DEFAULT_BAG_START = 6.0
"""[s] ``vehicle_bag.start`` by default: the lead-in (1 s) and the sensors' warm-up (5 s) of the
offline simulator fit before the program's t = 0."""


@dataclass(frozen=True)
class VehicleBagSpec:
    """Where a recorded vehicle comes from (the ``vehicle_bag:`` section, module text)."""

    bag: Path
    pose_topic: str  # nav_msgs/Odometry, geometry_msgs/PoseStamped or PoseWithCovarianceStamped
    imu_topic: str = ""  # sensor_msgs/Imu; "" = the attitude from the pose topic
    world_convention: str = "enu"
    body_convention: str = "flu"
    start: float = DEFAULT_BAG_START  # [s] the program's t = 0 after the bag's first message
    duration: float | None = None  # [s] the run's length (None: the scenario's simulation.duration)

    def __post_init__(self) -> None:
        if not self.pose_topic:
            raise ScenarioError("vehicle_bag.pose_topic: required key is missing")
        if self.world_convention not in WORLD_CONVENTIONS:
            raise ScenarioError(
                f"vehicle_bag.world_convention: {self.world_convention!r} is not one of "
                f"{', '.join(WORLD_CONVENTIONS)}"
            )
        if self.body_convention not in BODY_CONVENTIONS:
            raise ScenarioError(
                f"vehicle_bag.body_convention: {self.body_convention!r} is not one of "
                f"{', '.join(BODY_CONVENTIONS)}"
            )
        if not (math.isfinite(self.start) and self.start >= 0.0):
            raise ScenarioError(f"vehicle_bag.start: must be a finite number >= 0, got {self.start!r}")
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0.0):
            raise ScenarioError(f"vehicle_bag.duration: must be a finite number > 0, got {self.duration!r}")


@dataclass(frozen=True)
class Scenario:
    """Everything one run needs, validated."""

    name: str
    duration: float
    control_period: float
    torque_period: float
    gx_text: str
    gz_text: str
    y0: float
    speed: float
    ramp_time: float
    vehicle_motion: VehicleMotion | RecordedMotion
    urdf_path: Path
    mount_position: tuple[float, float, float]
    acceleration_limits: tuple[float, ...]
    voltage_limit: float
    control_law: str
    proportional_gain: float
    measurement: MeasurementModel = field(default_factory=MeasurementModel)
    mount_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_link: str = ""
    tip_link: str = ""
    joints: tuple[str, ...] = ()
    velocity_limits: tuple[float, ...] = ()
    target_mode: str = "position"
    orientation_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    actuator: tuple[tuple[str, tuple[float, ...]], ...] = ()
    """The ``actuator:`` section but ``voltage_limit``'s single value: (field, one value or one per joint)."""
    world: WorldSection | None = None
    """The ``world:`` section (:mod:`~uvm_correction.core.runners.world_scenario`); None: builtin plant."""
    vehicle_bag: VehicleBagSpec | None = None
    """The recorded vehicle named by the scenario (read by the bags layer, attached as ``recording``)."""
    recording: RecordedVehicle | None = None
    """The recorded dive; with it ``vehicle_motion`` is its smoothed motion and the navigation
    stream the estimator sees is its recorded messages."""

    def joint_actuators(self, joints: int) -> tuple[ActuatorParameters, ...]:
        """Each joint's motor, gear and drive (module text); ``ScenarioError`` names the key that
        does not fit ``joints``."""
        try:
            return actuators_per_joint(dict(self.actuator), joints, {"voltage_limit": self.voltage_limit})
        except ActuatorValueError as exc:
            raise ScenarioError(f"actuator{'.' + exc.field if exc.field else ''}: {exc}") from None

    def arm_description(self) -> ArmDescription:
        """The ``arm:`` section as the arm loader takes it."""
        return ArmDescription(
            urdf=self.urdf_path,
            mount_position=self.mount_position,
            mount_rpy=self.mount_rpy,
            base_link=self.base_link,
            tip_link=self.tip_link,
            joints=self.joints,
            velocity_limits=self.velocity_limits,
            acceleration_limits=self.acceleration_limits,
            target_mode=self.target_mode,
        )

    def target_rotation(self) -> NDArray[np.float64]:
        """The tool's world rotation in pose mode, from ``orientation_rpy``: ``Rz(y) Ry(p) Rx(r)``."""
        return rpy_matrix(self.orientation_rpy)

    def trajectory(self) -> ProgramTrajectory:
        """The program trajectory of eq. (1) for this scenario."""
        return ProgramTrajectory(
            compile_expression(self.gx_text, "y"),
            compile_expression(self.gz_text, "y"),
            SpeedProfile.ramped(self.speed, self.ramp_time),
            self.y0,
        )

    def with_changes(self, **changes: Any) -> Scenario:
        """A copy with some fields replaced (e.g. ``control_law="proportional"``)."""
        values = {name: getattr(self, name) for name in self.__dataclass_fields__}
        unknown = set(changes) - set(values)
        if unknown:
            raise ScenarioError(f"unknown scenario field(s): {', '.join(sorted(unknown))}")
        values.update(changes)
        return Scenario(**values)


_SCHEMA: dict[str, set[str]] = {
    "": {
        "name",
        "simulation",
        "trajectory",
        "vehicle_motion",
        "vehicle_bag",
        "arm",
        "actuator",
        "control",
        "measurement",
        "world",
    },
    "vehicle_bag": {f.name for f in fields(VehicleBagSpec)},
    "simulation": {"duration", "control_period", "torque_period"},
    "trajectory": {"gx", "gz", "y0", "speed", "ramp_time", "orientation_rpy"},
    "arm": {f.name for f in fields(ArmDescription)},
    "actuator": set(ACTUATOR_FIELDS),
    "control": {"law", "proportional_gain"},
    "measurement": {*SensorParameters.names(), "preset", "estimator", "blend_time"},
}


def _section(data: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{key}: expected a mapping, got {type(value).__name__}")
    unknown = set(value) - _SCHEMA[key]
    if unknown:
        raise ScenarioError(
            f"{key}.{sorted(map(str, unknown))[0]}: unknown key (allowed: {', '.join(sorted(_SCHEMA[key]))})"
        )
    return value


def _number(
    section: Mapping[str, Any], path: str, key: str, *, minimum: float | None = None, positive: bool = False
) -> float:
    if key not in section:
        raise ScenarioError(f"{path}.{key}: required key is missing")
    value = section[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{path}.{key}: expected a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ScenarioError(f"{path}.{key}: must be finite, got {value!r}")
    if positive and number <= 0.0:
        raise ScenarioError(f"{path}.{key}: must be > 0, got {value!r}")
    if minimum is not None and number < minimum:
        raise ScenarioError(f"{path}.{key}: must be >= {minimum}, got {value!r}")
    return number


def _vector(section: Mapping[str, Any], path: str, key: str) -> tuple[float, float, float]:
    value = section.get(key)
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ScenarioError(f"{path}.{key}: expected a list of 3 numbers, got {value!r}")
    numbers = [_number({key: item}, path, key) for item in value]
    return (numbers[0], numbers[1], numbers[2])


def _numbers(section: Mapping[str, Any], path: str, key: str) -> tuple[float, ...]:
    """An optional list of numbers (one per joint, or one for all), each > 0; () when absent."""
    value = section.get(key, [])
    if isinstance(value, int | float) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, list | tuple):
        raise ScenarioError(f"{path}.{key}: expected a list of numbers, got {value!r}")
    numbers = tuple(_number({key: item}, path, key) for item in value)
    if any(n <= 0.0 for n in numbers):
        raise ScenarioError(f"{path}.{key}: must be > 0, got {list(numbers)}")
    return numbers


def _first(section: Mapping[str, Any], path: str, key: str, default: float) -> float:
    """The first of :func:`_numbers` (``default`` when the key is absent)."""
    if key not in section:
        return default
    numbers = _numbers(section, path, key)
    if not numbers:
        raise ScenarioError(f"{path}.{key}: expected a number or a list of numbers, got []")
    return numbers[0]


def _name(section: Mapping[str, Any], path: str, key: str) -> str:
    value = section.get(key, "")
    if not isinstance(value, str):
        raise ScenarioError(f"{path}.{key}: expected a name, got {value!r}")
    return value


def _names(section: Mapping[str, Any], path: str, key: str) -> tuple[str, ...]:
    value = section.get(key, [])
    if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
        raise ScenarioError(f"{path}.{key}: expected a list of joint names, got {value!r}")
    return tuple(value)


def _text(section: Mapping[str, Any], path: str, key: str) -> str:
    value = section.get(key)
    if not isinstance(value, str | int | float) or isinstance(value, bool):
        raise ScenarioError(f"{path}.{key}: expected an expression string, got {value!r}")
    return str(value)


def scenario_from_mapping(data: Mapping[str, Any], *, base_dir: Path | None = None) -> Scenario:
    """Validate a parsed scenario mapping and build the :class:`Scenario`."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"scenario: expected a mapping at the top level, got {type(data).__name__}")
    unknown = set(data) - _SCHEMA[""]
    if unknown:
        raise ScenarioError(
            f"{sorted(map(str, unknown))[0]}: unknown key (allowed: {', '.join(sorted(_SCHEMA['']))})"
        )
    simulation = _section(data, "simulation")
    trajectory = _section(data, "trajectory")
    arm = _section(data, "arm")
    actuator = _section(data, "actuator")
    control = _section(data, "control")
    measurement = _section(data, "measurement")

    gx_text, gz_text = _text(trajectory, "trajectory", "gx"), _text(trajectory, "trajectory", "gz")
    for key, text in (("gx", gx_text), ("gz", gz_text)):
        try:
            compile_expression(text, "y")
        except ExpressionError as error:
            raise ScenarioError(f"trajectory.{key}: {error}") from None

    motion_config = data.get("vehicle_motion", {})
    try:
        motion = VehicleMotion.from_config(motion_config if motion_config is not None else {})
    except (TypeError, ValueError) as error:
        raise ScenarioError(f"vehicle_motion: {error}") from None

    folder = base_dir if base_dir is not None else config_dir()
    bag_spec = _vehicle_bag(data, folder) if "vehicle_bag" in data else None

    urdf_name = arm.get("urdf", "puma3.urdf")
    if not isinstance(urdf_name, str):
        raise ScenarioError(f"arm.urdf: expected a file name, got {urdf_name!r}")
    urdf_path = Path(urdf_name) if Path(urdf_name).is_absolute() else folder / urdf_name
    if not urdf_path.is_file():
        raise ScenarioError(f"arm.urdf: no such file {urdf_path}")

    law = control.get("law", "feedforward")
    if law not in CONTROL_LAWS:
        raise ScenarioError(f"control.law: {law!r} is not one of {', '.join(CONTROL_LAWS)}")

    period = _number(simulation, "simulation", "control_period", positive=True)
    duration = _number(simulation, "simulation", "duration", positive=True)
    if period > duration:
        raise ScenarioError(f"simulation.control_period: {period} is longer than the duration {duration}")
    seed = measurement.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ScenarioError(f"measurement.seed: expected an integer, got {seed!r}")
    measurement_model = _measurement(measurement, folder)
    limits = _numbers(arm, "arm", "acceleration_limits")
    target_mode = arm.get("target_mode", "position")
    if target_mode not in TARGET_MODES:
        raise ScenarioError(f"arm.target_mode: {target_mode!r} is not one of {', '.join(TARGET_MODES)}")
    zeros = (0.0, 0.0, 0.0)
    try:
        world = world_section(data.get("world"))
    except WorldSectionError as error:
        raise ScenarioError(str(error)) from None

    return Scenario(
        name=str(data.get("name", "scenario")),
        duration=duration,
        control_period=period,
        torque_period=_number(simulation, "simulation", "torque_period", positive=True)
        if "torque_period" in simulation
        else 0.01,
        gx_text=gx_text,
        gz_text=gz_text,
        y0=_number(trajectory, "trajectory", "y0") if "y0" in trajectory else 0.0,
        speed=_number(trajectory, "trajectory", "speed", minimum=0.0),
        ramp_time=_number(trajectory, "trajectory", "ramp_time", minimum=0.0)
        if "ramp_time" in trajectory
        else 0.0,
        vehicle_motion=motion,
        urdf_path=urdf_path,
        mount_position=_vector(arm, "arm", "mount_position"),
        acceleration_limits=limits,
        mount_rpy=_vector(arm, "arm", "mount_rpy") if "mount_rpy" in arm else zeros,
        base_link=_name(arm, "arm", "base_link"),
        tip_link=_name(arm, "arm", "tip_link"),
        joints=_names(arm, "arm", "joints"),
        velocity_limits=_numbers(arm, "arm", "velocity_limits"),
        target_mode=str(target_mode),
        orientation_rpy=_vector(trajectory, "trajectory", "orientation_rpy")
        if "orientation_rpy" in trajectory
        else zeros,
        voltage_limit=_first(actuator, "actuator", "voltage_limit", 48.0),
        actuator=tuple(
            (name, _numbers(actuator, "actuator", name))
            for name in sorted(actuator)
            if name != "voltage_limit" or len(_numbers(actuator, "actuator", name)) > 1
        ),
        control_law=str(law),
        proportional_gain=_number(control, "control", "proportional_gain", positive=True)
        if "proportional_gain" in control
        else 10.0,
        measurement=measurement_model,
        world=world,
        vehicle_bag=bag_spec,
    )


def _vehicle_bag(data: Mapping[str, Any], folder: Path) -> VehicleBagSpec:
    """The ``vehicle_bag`` section (refused beside a ``vehicle_motion`` section)."""
    if "vehicle_motion" in data:
        raise ScenarioError("vehicle_bag: give either vehicle_motion or vehicle_bag, not both")
    section = _section(data, "vehicle_bag")
    bag = section.get("bag")
    if not isinstance(bag, str) or not bag:
        raise ScenarioError(f"vehicle_bag.bag: expected a bag path, got {bag!r}")
    path = "vehicle_bag"
    for key in ("pose_topic", "imu_topic", "world_convention", "body_convention"):
        if key in section and not isinstance(section[key], str):
            raise ScenarioError(f"vehicle_bag.{key}: expected a name, got {section[key]!r}")
    return VehicleBagSpec(
        bag=Path(bag) if Path(bag).is_absolute() else folder / bag,
        pose_topic=str(section.get("pose_topic", "")),
        imu_topic=str(section.get("imu_topic", "")),
        world_convention=str(section.get("world_convention", "enu")),
        body_convention=str(section.get("body_convention", "flu")),
        start=_number(section, path, "start", minimum=0.0) if "start" in section else DEFAULT_BAG_START,
        duration=_number(section, path, "duration", positive=True) if "duration" in section else None,
    )


def _measurement(section: Mapping[str, Any], base_dir: Path) -> MeasurementModel:
    """The ``measurement`` section: the preset's sensor values, then the section's own keys."""
    preset = section.get("preset")
    if preset is not None and not isinstance(preset, str):
        raise ScenarioError(f"measurement.preset: expected a preset name or path, got {preset!r}")
    for key in ("position_noise", "attitude_noise", "latency"):
        if key in section:
            _number(section, "measurement", key, minimum=0.0)
    estimator = section.get("estimator", False)
    if not isinstance(estimator, bool):
        raise ScenarioError(f"measurement.estimator: expected true or false, got {estimator!r}")
    blend = section.get("blend_time")
    if blend is not None:
        blend = _number(section, "measurement", "blend_time", minimum=0.0)
    try:
        base = load_sensor_preset(preset, base_dir) if preset is not None else SensorParameters()
    except SensorParameterError as error:
        raise ScenarioError(f"measurement.preset: {error}") from None
    own = {key: value for key, value in section.items() if key in SensorParameters.names()}
    try:
        sensors = SensorParameters.from_mapping(own, base=base)
    except SensorParameterError as error:
        raise ScenarioError(f"measurement.{error}") from None
    return MeasurementModel.from_sensors(sensors, preset=preset, estimator=estimator, blend_time=blend)


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Read and validate a scenario YAML (default: the paper's scenario)."""
    file = Path(path) if path is not None else config_dir() / PAPER_SCENARIO
    if not file.is_absolute() and not file.exists() and (config_dir() / file).exists():
        file = config_dir() / file
    try:
        text = file.read_text(encoding="utf-8")
    except OSError as error:
        raise ScenarioError(f"cannot read scenario file {file}: {error.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ScenarioError(f"{file}: malformed YAML: {error}") from None
    if data is None:
        raise ScenarioError(f"{file}: the file is empty")
    try:
        return scenario_from_mapping(data, base_dir=file.parent)
    except ScenarioError as error:
        raise ScenarioError(f"{file}: {error}") from None


def measurement_rng(scenario: Scenario) -> np.random.Generator:
    """The seeded generator of a scenario's measurement noise."""
    return np.random.default_rng(scenario.measurement.seed)
