"""ParameterValues: typed access to declared values, the errors name the parameter."""

from __future__ import annotations

import pytest

from uvm_correction.ros.params import ParameterError, ParameterValues

VALUES = ParameterValues(
    {
        "rate": 50.0,
        "depth": 10,
        "enabled": True,
        "mode": "feedforward",
        "gains": [1.0, 2, 3.0],
        "frames": ("world", "base_link"),
        "markers.rate": 5.0,
        "markers.gx": "0.1*y",
    }
)


def test_typed_accessors_return_python_types() -> None:
    assert VALUES.float("rate") == 50.0
    assert VALUES.float("depth") == 10.0 and isinstance(VALUES.float("depth"), float)
    assert VALUES.int("depth") == 10
    assert VALUES.bool("enabled") is True
    assert VALUES.str("mode") == "feedforward"
    gains = VALUES.floats("gains")
    assert gains == [1.0, 2.0, 3.0] and all(isinstance(g, float) for g in gains)
    assert VALUES.strings("frames") == ["world", "base_link"]


def test_it_is_a_read_only_mapping_equal_to_its_dict() -> None:
    assert VALUES["mode"] == "feedforward" and "rate" in VALUES and len(VALUES) == 8
    assert ParameterValues({"rate": 100.0}) == {"rate": 100.0}
    copy = VALUES.floats("gains")
    copy.append(9.0)
    assert VALUES.floats("gains") == [1.0, 2.0, 3.0]


def test_section_strips_the_prefix_and_errors_name_the_full_parameter() -> None:
    markers = VALUES.section("markers.")
    assert dict(markers) == {"rate": 5.0, "gx": "0.1*y"}
    with pytest.raises(ParameterError, match=r"'markers\.gx' = '0\.1\*y': expected float, got str"):
        markers.float("gx")
    with pytest.raises(ParameterError, match=r"'markers\.gz' has no value"):
        markers.str("gz")


@pytest.mark.parametrize(
    ("accessor", "name", "fragment"),
    [
        ("float", "enabled", "'enabled' = True: expected float, got bool"),
        ("float", "mode", "'mode' = 'feedforward': expected float"),
        ("int", "rate", "'rate' = 50.0: expected int, got float"),
        ("int", "enabled", "'enabled' = True: expected int, got bool"),
        ("bool", "depth", "'depth' = 10: expected bool, got int"),
        ("str", "rate", "'rate' = 50.0: expected str"),
        ("floats", "frames", "'frames' = ('world', 'base_link'): expected list[float]"),
        ("floats", "rate", "'rate' = 50.0: expected list[float]"),
        ("strings", "gains", "'gains' = [1.0, 2, 3.0]: expected list[str]"),
        ("float", "missing", "'missing' has no value"),
    ],
)
def test_wrong_type_or_missing_names_the_parameter(accessor: str, name: str, fragment: str) -> None:
    with pytest.raises(ParameterError) as err:
        getattr(VALUES, accessor)(name)
    assert fragment in str(err.value)
