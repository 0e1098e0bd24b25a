"""Parameter tables: ROS-free validation and the rclpy declaration/guarding."""

from __future__ import annotations

import math

import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import ros_context

from uvm_correction.ros.params import (
    ParameterError,
    ParameterSpec,
    ParameterValues,
    check_specs,
    declare_parameters,
    unknown_overrides,
    validate,
)

SPECS = (
    ParameterSpec("rate", 50.0, "control rate [Hz]", minimum=1.0, maximum=1000.0),
    ParameterSpec("depth", 10, "queue depth [messages]", minimum=1, maximum=100),
    ParameterSpec("mode", "feedforward", "correction mode [-]", choices=("off", "feedforward", "feedback")),
    ParameterSpec("enabled", True, "enable the correction [-]"),
    ParameterSpec("gains", [1.0, 2.0, 3.0], "gains per axis [1/s]", minimum=0.0),
    ParameterSpec("frames", ["world"], "frame names [-]"),
    ParameterSpec("robot", "uvm", "robot name [-]", read_only=True),
)


def test_validate_defaults_and_int_for_float() -> None:
    values = validate(SPECS, {"rate": 20})
    assert values["rate"] == 20.0 and isinstance(values["rate"], float)
    assert values["depth"] == 10 and values["mode"] == "feedforward"
    assert values["gains"] == [1.0, 2.0, 3.0]


@pytest.mark.parametrize(
    ("values", "fragments"),
    [
        ({"rate": 0.5}, ["rate", "0.5", "[1, 1000]"]),
        ({"rate": 2000.0}, ["rate", "2000", "[1, 1000]"]),
        ({"rate": math.nan}, ["rate", "nan", "not finite"]),
        ({"rate": math.inf}, ["rate", "inf"]),
        ({"rate": "fast"}, ["rate", "'fast'", "float"]),
        ({"rate": True}, ["rate", "True"]),
        ({"depth": 2.5}, ["depth", "2.5", "int"]),
        ({"depth": 0}, ["depth", "0", "[1, 100]"]),
        ({"mode": "magic"}, ["mode", "'magic'", "feedback"]),
        ({"enabled": 1}, ["enabled", "1", "bool"]),
        ({"gains": [1.0, -1.0, 2.0]}, ["gains", "-1.0", "[0, +inf]"]),
        ({"gains": [1.0, math.nan]}, ["gains", "not finite"]),
        ({"frames": ["a", 3]}, ["frames", "str"]),
        ({"nonsense": 1}, ["nonsense"]),
    ],
)
def test_validate_refuses_with_named_parameter_value_and_range(
    values: dict[str, object], fragments: list[str]
) -> None:
    with pytest.raises(ParameterError) as err:
        validate(SPECS, values)
    for fragment in fragments:
        assert fragment in str(err.value)


def test_check_specs_refuses_bad_default() -> None:
    with pytest.raises(ParameterError):
        check_specs([ParameterSpec("x", 5.0, "x [m]", maximum=1.0)])
    with pytest.raises(ValueError, match="duplicate"):
        check_specs([ParameterSpec("x", 0.0, "x [m]"), ParameterSpec("x", 0.0, "x [m]")])


def test_node_declares_descriptors_and_guards_runtime_changes() -> None:
    changes: list[ParameterValues] = []
    with ros_context() as ctx:
        node = Node("params_probe", context=ctx)
        try:
            values = declare_parameters(node, SPECS, on_change=changes.append)
            assert values["rate"] == 50.0
            desc = node.describe_parameter("rate")
            assert "[Hz]" in desc.description
            assert desc.floating_point_range[0].from_value == 1.0
            assert desc.floating_point_range[0].to_value == 1000.0
            assert node.describe_parameter("depth").integer_range[0].to_value == 100
            assert node.describe_parameter("robot").read_only

            # Out of range: refused, old value kept, reason names the parameter.
            result = node.set_parameters([Parameter("rate", value=5000.0)])[0]
            assert not result.successful
            assert "rate" in result.reason and "5000" in result.reason
            assert node.get_parameter("rate").value == 50.0
            result = node.set_parameters([Parameter("mode", value="magic")])[0]
            assert not result.successful and "magic" in result.reason
            assert node.get_parameter("mode").value == "feedforward"
            result = node.set_parameters([Parameter("gains", value=[1.0, -2.0, 0.0])])[0]
            assert not result.successful
            assert list(node.get_parameter("gains").value) == [1.0, 2.0, 3.0]
            assert node.set_parameters([Parameter("robot", value="x")])[0].successful is False
            assert changes == []

            # Valid change: accepted and reported.
            assert node.set_parameters([Parameter("rate", value=100.0)])[0].successful
            assert node.get_parameter("rate").value == 100.0
            assert changes == [{"rate": 100.0}]
        finally:
            node.destroy_node()


def test_startup_override_out_of_range_raises() -> None:
    with ros_context() as ctx:
        node = Node(
            "params_bad_override",
            context=ctx,
            parameter_overrides=[Parameter("rate", value=0.1)],
        )
        try:
            with pytest.raises(ParameterError, match=r"rate.*0\.1.*\[1, 1000\]"):
                declare_parameters(node, SPECS)
        finally:
            node.destroy_node()


def test_startup_overrides_int_for_float_and_empty_list() -> None:
    specs = (*SPECS, ParameterSpec("topics", [], "topics [-]"))
    with ros_context() as ctx:
        node = Node(
            "params_override",
            context=ctx,
            parameter_overrides=[Parameter("rate", value=20), Parameter("topics", value=["a", "b"])],
        )
        try:
            values = declare_parameters(node, specs)
            assert values["rate"] == 20.0 and node.get_parameter("rate").value == 20.0
            assert values["topics"] == ["a", "b"]
        finally:
            node.destroy_node()
        node = Node("params_empty", context=ctx)
        try:
            values = declare_parameters(node, specs)
            assert values["topics"] == []
            assert node.get_parameter("topics").type_ == Parameter.Type.STRING_ARRAY
        finally:
            node.destroy_node()


def test_rclpy_is_not_globally_initialised() -> None:
    assert not rclpy.ok()


def test_unknown_startup_parameter_is_named_with_the_closest_known_one() -> None:
    with ros_context() as ctx:
        node = Node(
            "params_unknown",
            context=ctx,
            parameter_overrides=[Parameter("rtae", value=20.0), Parameter("zzz_other_node", value=1)],
        )
        try:
            declare_parameters(node, SPECS)
            messages = unknown_overrides(
                node, SPECS, {"rtae": 1, "zzz_other_node": 1, "rate": 2, "use_sim_time": 0}
            )
            assert len(messages) == 2
            assert "'rtae'" in messages[0] and "did you mean 'rate'" in messages[0]
            assert "'zzz_other_node'" in messages[1] and "its parameters: rate, depth" in messages[1]
            assert not node.has_parameter("rtae")
        finally:
            node.destroy_node()


def test_the_shared_keys_are_the_arm_parameters_and_the_frames() -> None:
    from uvm_correction.ros.arm_params import ARM_PARAMETERS
    from uvm_correction.ros.params import SHARED_KEYS

    assert {spec.name for spec in ARM_PARAMETERS} | {"world_frame", "body_frame"} == SHARED_KEYS
