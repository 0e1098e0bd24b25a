"""Scenario files: one YAML per scenario in ``config/``, checked key by key.

A scenario fixes everything a run needs: the path (eq. 1), the vehicle's
motion, the arm and its mount point, the actuators, the control law, the
measurement quality and the run's length and period. Unknown keys, missing
required keys, wrong types and out-of-range values are refused with a
:class:`ScenarioError` that names the key path (``trajectory.speed``).
YAML is read with ``yaml.safe_load``: no tags, no code.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uvm_correction.core.expression import ExpressionError, compile_expression
from uvm_correction.core.trajectory import ProgramTrajectory, SpeedProfile
from uvm_correction.core.vehicle_motion import VehicleMotion
from uvm_correction.paths import config_dir

PAPER_SCENARIO = "paper_scenario.yaml"
CONTROL_LAWS = ("feedforward", "proportional")


class ScenarioError(ValueError):
    """A scenario file or mapping that cannot be used; the message names the key."""


@dataclass(frozen=True)
class MeasurementModel:
    """Quality of the navigation system and gyros."""

    position_noise: float = 0.0
    attitude_noise: float = 0.0
    latency: float = 0.0
    seed: int = 1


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
    vehicle_motion: VehicleMotion
    urdf_path: Path
    mount_position: tuple[float, float, float]
    acceleration_limits: tuple[float, float, float]
    voltage_limit: float
    control_law: str
    proportional_gain: float
    measurement: MeasurementModel = field(default_factory=MeasurementModel)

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
    "": {"name", "simulation", "trajectory", "vehicle_motion", "arm", "actuator", "control", "measurement"},
    "simulation": {"duration", "control_period", "torque_period"},
    "trajectory": {"gx", "gz", "y0", "speed", "ramp_time"},
    "arm": {"urdf", "mount_position", "acceleration_limits"},
    "actuator": {"voltage_limit"},
    "control": {"law", "proportional_gain"},
    "measurement": {"position_noise", "attitude_noise", "latency", "seed"},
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

    urdf_name = arm.get("urdf", "puma3.urdf")
    if not isinstance(urdf_name, str):
        raise ScenarioError(f"arm.urdf: expected a file name, got {urdf_name!r}")
    folder = base_dir if base_dir is not None else config_dir()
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
    limits = (
        _vector(arm, "arm", "acceleration_limits") if "acceleration_limits" in arm else (20.0, 20.0, 20.0)
    )
    if min(limits) <= 0.0:
        raise ScenarioError(f"arm.acceleration_limits: must be > 0, got {list(limits)}")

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
        voltage_limit=_number(actuator, "actuator", "voltage_limit", positive=True)
        if "voltage_limit" in actuator
        else 48.0,
        control_law=str(law),
        proportional_gain=_number(control, "control", "proportional_gain", positive=True)
        if "proportional_gain" in control
        else 10.0,
        measurement=MeasurementModel(
            position_noise=_number(measurement, "measurement", "position_noise", minimum=0.0)
            if "position_noise" in measurement
            else 0.0,
            attitude_noise=_number(measurement, "measurement", "attitude_noise", minimum=0.0)
            if "attitude_noise" in measurement
            else 0.0,
            latency=_number(measurement, "measurement", "latency", minimum=0.0)
            if "latency" in measurement
            else 0.0,
            seed=seed,
        ),
    )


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
