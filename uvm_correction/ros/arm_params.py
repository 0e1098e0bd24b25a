"""The arm parameters that ``ipk`` and ``arm_plant`` share, and the arm they describe.

Names and meanings are those of :class:`~uvm_correction.core.arm.description.ArmDescription`
(the scenario's ``arm:`` keys); acceleration limits stay with each node's own
parameter (``ipk`` ``max_joint_acceleration``, ``arm_plant`` ``acceleration_limit``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from rclpy.node import Node

from uvm_correction.core.arm.closed_form import arm_from_description, default_urdf_path
from uvm_correction.core.arm.description import TARGET_MODES, ArmDescription, ArmDescriptionError
from uvm_correction.core.arm.serial_arm import SerialArm
from uvm_correction.params_file import load_params_file, node_values
from uvm_correction.paths import config_file
from uvm_correction.ros.params import ParameterError, ParameterSpec, ParameterValues, rpy_spec, validate

DEFAULT_MOUNT_POSITION = [0.1, -0.2, 0.6]

ARM_PARAMETERS = (
    ParameterSpec(
        "urdf",
        "",
        "arm description [path]; relative: in the package's config/ if there, else from the working "
        "directory; empty = config/puma3.urdf",
        read_only=True,
    ),
    ParameterSpec("base_link", "", "the arm's root link; empty = the URDF's root [-]", read_only=True),
    ParameterSpec(
        "tip_link", "", "the tool point, a link of the URDF; empty = 'effector' [-]", read_only=True
    ),
    ParameterSpec(
        "joints",
        [],
        "the controlled joints, base to tip; empty = every movable joint between base and tip [-]",
        read_only=True,
        list_type="str",
    ),
    ParameterSpec(
        "mount_position",
        list(DEFAULT_MOUNT_POSITION),
        "position of base_link in the body frame, origin C [m]",
        minimum=-10.0,
        maximum=10.0,
        read_only=True,
    ),
    rpy_spec(
        "mount_rpy", "orientation of base_link in the body frame, roll-pitch-yaw about fixed axes [rad]"
    ),
    ParameterSpec(
        "velocity_limits",
        [],
        "joint velocity limits overriding the URDF's, 1 value or 1 per joint; empty = the URDF's [rad/s]",
        minimum=0.0,
        read_only=True,
        list_type="float",
    ),
    ParameterSpec(
        "target_mode",
        "position",
        "position (a 3-D point, 3+ joints) or pose (point and tool orientation, 6+ joints) [-]",
        choices=TARGET_MODES,
        read_only=True,
    ),
)


def arm_values_in_file(path: Path, node: str) -> tuple[dict[str, object], dict[str, object]]:
    """``node``'s section of a graph params file (over ``/**``, as rcl reads it) and its arm
    parameters checked, the defaults for those it leaves out; ParamsFileError, ParameterError."""
    section = node_values(load_params_file(path), node)
    names = {spec.name for spec in ARM_PARAMETERS}
    return section, validate(ARM_PARAMETERS, {k: v for k, v in section.items() if k in names})


def arm_from_parameters(parameters: Mapping[str, object]) -> SerialArm:
    """The arm of validated ``ARM_PARAMETERS`` values; a description that does not fit is a ParameterError."""
    description = arm_description(parameters)
    try:
        return arm_from_description(description)
    except (ArmDescriptionError, OSError, RuntimeError) as exc:
        raise ParameterError(
            f"parameter 'urdf' = {str(description.urdf)!r}: cannot load the arm: {exc}"
        ) from None


def arm_description(parameters: Mapping[str, object]) -> ArmDescription:
    """The :class:`ArmDescription` of validated ``ARM_PARAMETERS`` values (the file not read yet)."""
    values = ParameterValues(parameters)
    for name in ("mount_position", "mount_rpy"):
        if len(values.floats(name)) != 3:
            raise ParameterError(f"parameter '{name}' = {values.floats(name)}: expected 3 values")
    urdf = values.str("urdf")
    path = Path(urdf) if urdf else default_urdf_path()
    if urdf and not path.is_absolute() and config_file(urdf).is_file():
        path = config_file(urdf)
    mount, rpy = values.floats("mount_position"), values.floats("mount_rpy")
    return ArmDescription(
        urdf=path,
        mount_position=(mount[0], mount[1], mount[2]),
        mount_rpy=(rpy[0], rpy[1], rpy[2]),
        base_link=values.str("base_link"),
        tip_link=values.str("tip_link"),
        joints=tuple(values.strings("joints")),
        velocity_limits=tuple(values.floats("velocity_limits")),
        target_mode=values.str("target_mode"),
    )


def load_arm(urdf: str, mount_position: list[float]) -> SerialArm:
    """The arm of a URDF and a mount position only (the other parameters at their defaults)."""
    values: dict[str, object] = {spec.name: spec.default for spec in ARM_PARAMETERS}
    values.update(urdf=urdf, mount_position=list(mount_position))
    return arm_from_parameters(values)


def node_arm(node: Node, parameters: Mapping[str, object]) -> SerialArm:
    """:func:`arm_from_parameters` for a node: the description's warnings (limits the URDF lacks,
    say) go to the node's log."""
    arm = arm_from_parameters(parameters)
    for warning in arm.warnings:
        node.get_logger().warning(warning)
    return arm
