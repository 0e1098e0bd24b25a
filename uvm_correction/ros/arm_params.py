"""The arm parameters that ``ipk`` and ``arm_plant`` share, and the arm they describe."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from uvm_correction.core.arm import ArmModel, default_urdf_path
from uvm_correction.ros.params import ParameterError, ParameterSpec

DEFAULT_MOUNT_POSITION = [0.1, -0.2, 0.6]

ARM_PARAMETERS = (
    ParameterSpec(
        "urdf", "", "arm description [path]; empty = the package's config/puma3.urdf", read_only=True
    ),
    ParameterSpec(
        "mount_position",
        list(DEFAULT_MOUNT_POSITION),
        "mount point O of the arm in the body frame, origin C [m]",
        minimum=-10.0,
        maximum=10.0,
        read_only=True,
    ),
)


def load_arm(urdf: str, mount_position: list[float]) -> ArmModel:
    """The arm of the ``urdf``/``mount_position`` parameters; a bad file is a :class:`ParameterError`."""
    path = Path(urdf) if urdf else default_urdf_path()
    try:
        return ArmModel.from_urdf(path, mount_position)
    except (OSError, ValueError, RuntimeError) as exc:
        raise ParameterError(f"parameter 'urdf' = {str(path)!r}: cannot load the arm: {exc}") from None


def arm_from_parameters(values: Mapping[str, object]) -> ArmModel:
    """The arm of validated ``ARM_PARAMETERS`` values."""
    mount = [float(v) for v in values["mount_position"]]  # type: ignore[attr-defined]
    if len(mount) != 3:
        raise ParameterError(f"parameter 'mount_position' = {mount}: expected 3 values [m]")
    return load_arm(str(values["urdf"]), mount)
