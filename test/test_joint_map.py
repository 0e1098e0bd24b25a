"""JointMap: controller order with a prefix, measured samples by name."""

from __future__ import annotations

import numpy as np
import pytest

from uvm_correction.core.arm.joint_map import JointMap, JointMapError

ARM = ("axis_e", "axis_d", "axis_c", "axis_b")


def test_controller_order_and_prefix() -> None:
    joints = JointMap(ARM, ["alpha_axis_c", "axis_e", "alpha_axis_b", "alpha_axis_d"], "alpha_")
    assert joints.controller_names == ("alpha_axis_c", "alpha_axis_e", "alpha_axis_b", "alpha_axis_d")
    assert joints.to_controller([1.0, 2.0, 3.0, 4.0]) == [3.0, 1.0, 4.0, 2.0]
    assert JointMap(ARM).controller_names == ARM
    assert JointMap(ARM, prefix="p/").arm_names == tuple("p/" + j for j in ARM)


@pytest.mark.parametrize(
    ("listed", "named"),
    [
        (["alpha_axis_c", "alpha_axis_x", "alpha_axis_b", "alpha_axis_d"], "alpha_axis_x"),
        (["alpha_axis_c", "alpha_axis_c", "alpha_axis_b", "alpha_axis_d"], "listed twice"),
        (["alpha_axis_c", "alpha_axis_b", "alpha_axis_d"], "axis_e"),
    ],
)
def test_a_bad_controller_list_names_the_joint(listed: list[str], named: str) -> None:
    with pytest.raises(JointMapError, match=named):
        JointMap(ARM, listed, "alpha_")


def test_measured_by_name_ignores_extras_and_names_missing_joints() -> None:
    joints = JointMap(ARM, prefix="alpha_")
    sample = joints.measured(
        ["alpha_axis_a", "alpha_axis_b", "alpha_axis_c", "alpha_axis_d", "alpha_axis_e"],
        [9.0, 4.0, 3.0, 2.0, 1.0],
    )
    assert sample.missing == ()
    np.testing.assert_array_equal(sample.q, [1.0, 2.0, 3.0, 4.0])
    partial = joints.measured(["alpha_axis_e", "axis_d"], [1.0, 2.0])
    assert partial.q is None and partial.missing == ("alpha_axis_d", "alpha_axis_c", "alpha_axis_b")
