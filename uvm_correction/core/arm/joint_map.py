"""Joint names between the arm model and a real controller stack, ROS-free.

A ros2_control stack names its joints with a prefix (``alpha_axis_e``) and lists
them in its controllers' own order (the ``joints`` parameter of a
``forward_command_controller``); its ``joint_states`` carry every joint by name,
jaws included, in any order. :class:`JointMap` turns the arm's joint vector
(model order) into a controller's order with the prefix, and a measured
``joint_states`` sample back into the arm's vector.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class JointMapError(ValueError):
    """A controller joint that is not one of the arm's joints, or a repeated one."""


@dataclass(frozen=True)
class Measured:
    """The arm's joints found in one measured sample."""

    q: FloatArray | None
    """[rad] in the arm's joint order; None when a joint is missing."""
    missing: tuple[str, ...]
    """Arm joints (with prefix) the sample does not name."""


class JointMap:
    """Arm joints (model order) <-> controller joints (``controller_joints`` order, prefixed)."""

    def __init__(
        self, arm_joints: Sequence[str], controller_joints: Sequence[str] = (), prefix: str = ""
    ) -> None:
        self.arm_joints = tuple(arm_joints)
        self.prefix = prefix
        listed = tuple(controller_joints) or tuple(prefix + j for j in self.arm_joints)
        index = {name: i for i, name in enumerate(self.arm_joints)}
        order: list[int] = []
        for name in listed:
            bare = name[len(prefix) :] if prefix and name.startswith(prefix) else name
            if bare not in index:
                raise JointMapError(
                    f"{name!r} is not a joint of the arm (joints {list(self.arm_joints)}, "
                    f"joint_prefix {prefix!r})"
                )
            if index[bare] in order:
                raise JointMapError(f"{name!r} is listed twice")
            order.append(index[bare])
        if len(order) != len(self.arm_joints):
            left = [self.arm_joints[i] for i in range(len(self.arm_joints)) if i not in order]
            raise JointMapError(
                f"the arm's joints {left} are not listed (a controller must command every joint)"
            )
        self.order = tuple(order)
        """Arm index of each controller joint."""
        self.controller_names = tuple(prefix + self.arm_joints[i] for i in order)
        """Controller joint names with the prefix, in the controller's order."""
        self.arm_names = tuple(prefix + j for j in self.arm_joints)
        """The arm's joint names with the prefix, in model order."""
        self._arm_index = {prefix + j: i for i, j in enumerate(self.arm_joints)}

    def to_controller(self, q: ArrayLike) -> list[float]:
        """The arm's vector ``q`` (model order) in the controller's order."""
        values = np.asarray(q, dtype=float).reshape(-1).tolist()
        return [values[i] for i in self.order]

    def measured(self, names: Sequence[str], positions: Sequence[float]) -> Measured:
        """The arm's joints from a sample of (prefixed) ``names`` and ``positions``; other joints ignored."""
        q = [float("nan")] * len(self.arm_joints)
        found = [False] * len(self.arm_joints)
        for name, value in zip(names, positions, strict=False):
            i = self._arm_index.get(name)
            if i is not None:
                q[i], found[i] = float(value), True
        missing = tuple(self.arm_names[i] for i, ok in enumerate(found) if not ok)
        return Measured(None if missing else np.array(q), missing)
