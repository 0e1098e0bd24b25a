"""Declarative, typed, validated parameter tables for the nodes.

Each node describes its parameters once, as a sequence of :class:`ParameterSpec`.
:func:`validate` checks values against such a table without ROS (usable in tests
and offline tools); :func:`declare_parameters` declares the table on an rclpy
node with full descriptors, validates the start-up values and guards every
later runtime change. Nodes read the values through :class:`ParameterValues`,
which hands each one out with its Python type (``values.float("rate")``).

Type rules:

* a ``float`` parameter accepts an ``int`` value (converted to ``float``), never a
  ``bool``; floats must be finite;
* an ``int`` parameter accepts only ``int`` (not ``bool``);
* ``list[float]`` / ``list[str]`` parameters are checked element-wise (bounds and
  choices apply to every element);
* the type of a list parameter is taken from its default; an empty default
  is taken as ``list[str]`` unless ``list_type`` says otherwise.
"""

from __future__ import annotations

import builtins
import difflib
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, TypeGuard

if TYPE_CHECKING:
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

ParameterValueType = float | int | bool | str | list[float] | list[str]
Kind = Literal["float", "int", "bool", "str", "float_list", "str_list"]


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: name, default, description with units, bounds, choices."""

    name: str
    default: ParameterValueType
    description: str
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False
    list_type: Literal["float", "str"] | None = None

    @property
    def kind(self) -> Kind:
        """Parameter kind derived from the default value."""
        return _kind_of(self)

    @classmethod
    def world_frame(cls, description: str) -> ParameterSpec:
        """The read-only ``world_frame`` (default ``world``) of a node with world-frame topics."""
        return cls("world_frame", "world", description, read_only=True)

    @classmethod
    def body_frame(cls, description: str) -> ParameterSpec:
        """The read-only ``body_frame`` (default ``body``): the vehicle's body frame."""
        return cls("body_frame", "body", description, read_only=True)


def rpy_spec(name: str, description: str) -> ParameterSpec:
    """A read-only roll-pitch-yaw parameter [rad], default (0, 0, 0), each angle within +-7 rad."""
    return ParameterSpec(name, [0.0, 0.0, 0.0], description, minimum=-7.0, maximum=7.0, read_only=True)


class ParameterError(ValueError):
    """A parameter value is of the wrong type, out of range or not an allowed choice."""


class ParameterValues(Mapping[str, object]):
    """Declared (or runtime-changed) parameter values with typed access.

    A read-only mapping ``{name: value}``; each accessor returns the value with
    its Python type and raises :class:`ParameterError` naming the parameter when
    it is missing or of another type. The type rules are those of the tables:
    :meth:`float` takes an ``int`` (not a ``bool``), lists may be tuples.
    """

    def __init__(self, values: Mapping[str, object], prefix: builtins.str = "") -> None:
        self._values = dict(values)
        self._prefix = prefix

    def __getitem__(self, name: builtins.str) -> object:
        return self._values[name]

    def __iter__(self) -> Iterator[builtins.str]:
        return iter(self._values)

    def __len__(self) -> builtins.int:
        return len(self._values)

    def __repr__(self) -> builtins.str:
        return f"ParameterValues({self._values!r})"

    def section(self, prefix: builtins.str) -> ParameterValues:
        """The values whose names start with ``prefix``, under their names without it."""
        return ParameterValues(
            {name[len(prefix) :]: v for name, v in self._values.items() if name.startswith(prefix)},
            self._prefix + prefix,
        )

    def float(self, name: builtins.str) -> builtins.float:
        value = self._get(name)
        if _is_number(value):
            return builtins.float(value)
        raise self._wrong(name, value, "float")

    def int(self, name: builtins.str) -> builtins.int:
        value = self._get(name)
        if isinstance(value, builtins.int) and not isinstance(value, builtins.bool):
            return value
        raise self._wrong(name, value, "int")

    def bool(self, name: builtins.str) -> builtins.bool:
        value = self._get(name)
        if isinstance(value, builtins.bool):
            return value
        raise self._wrong(name, value, "bool")

    def str(self, name: builtins.str) -> builtins.str:
        value = self._get(name)
        if isinstance(value, builtins.str):
            return value
        raise self._wrong(name, value, "str")

    def floats(self, name: builtins.str) -> list[builtins.float]:
        """A ``list[float]`` parameter, as a new list."""
        value = self._get(name)
        if isinstance(value, list | tuple) and all(_is_number(v) for v in value):
            return [builtins.float(v) for v in value]
        raise self._wrong(name, value, "list[float]")

    def strings(self, name: builtins.str) -> list[builtins.str]:
        """A ``list[str]`` parameter, as a new list."""
        value = self._get(name)
        if isinstance(value, list | tuple) and all(isinstance(v, builtins.str) for v in value):
            return list(value)
        raise self._wrong(name, value, "list[str]")

    def _get(self, name: builtins.str) -> object:
        try:
            return self._values[name]
        except KeyError:
            raise ParameterError(f"parameter '{self._prefix}{name}' has no value") from None

    def _wrong(self, name: builtins.str, value: object, expected: builtins.str) -> ParameterError:
        return ParameterError(
            f"parameter '{self._prefix}{name}' = {value!r}: expected {expected}, got {type(value).__name__}"
        )


def _is_number(value: object) -> TypeGuard[int | float]:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _kind_of(spec: ParameterSpec) -> Kind:
    d = spec.default
    if isinstance(d, bool):
        return "bool"
    if isinstance(d, int):
        return "int"
    if isinstance(d, float):
        return "float"
    if isinstance(d, str):
        return "str"
    if isinstance(d, list | tuple):
        if spec.list_type is not None:
            return "float_list" if spec.list_type == "float" else "str_list"
        if len(d) == 0 or all(isinstance(v, str) for v in d):
            return "str_list"
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in d):
            return "float_list"
    raise TypeError(f"parameter {spec.name!r}: unsupported default {d!r}")


def _range_text(spec: ParameterSpec) -> str:
    parts = []
    if spec.choices is not None:
        parts.append(f"one of {list(spec.choices)}")
    if spec.minimum is not None or spec.maximum is not None:
        lo = "-inf" if spec.minimum is None else f"{spec.minimum:g}"
        hi = "+inf" if spec.maximum is None else f"{spec.maximum:g}"
        parts.append(f"range [{lo}, {hi}]")
    return ", ".join(parts) if parts else "no bounds"


def _fail(spec: ParameterSpec, value: object, why: str) -> ParameterError:
    return ParameterError(
        f"parameter '{spec.name}' = {value!r}: {why} (allowed: {_range_text(spec)}; {spec.description})"
    )


def _check_scalar_number(spec: ParameterSpec, value: object, whole: object, as_int: bool) -> float | int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(spec, whole, f"expected {'int' if as_int else 'float'}, got {type(value).__name__}")
    if as_int and not isinstance(value, int):
        raise _fail(spec, whole, f"expected int, got {type(value).__name__}")
    number: float | int = value if as_int else float(value)
    if isinstance(number, float) and not math.isfinite(number):
        raise _fail(spec, whole, "value is not finite")
    if spec.minimum is not None and number < spec.minimum:
        raise _fail(spec, whole, f"below minimum {spec.minimum:g}")
    if spec.maximum is not None and number > spec.maximum:
        raise _fail(spec, whole, f"above maximum {spec.maximum:g}")
    return number


def _check_str(spec: ParameterSpec, value: object, whole: object) -> str:
    if not isinstance(value, str):
        raise _fail(spec, whole, f"expected str, got {type(value).__name__}")
    if spec.choices is not None and value not in spec.choices:
        raise _fail(spec, whole, f"{value!r} is not an allowed choice")
    return value


def validate_one(spec: ParameterSpec, value: object) -> object:
    """Validate (and normalise) one value for ``spec``; raise :class:`ParameterError`."""
    kind = spec.kind
    if kind == "bool":
        if not isinstance(value, bool):
            raise _fail(spec, value, f"expected bool, got {type(value).__name__}")
        return value
    if kind in ("float", "int"):
        return _check_scalar_number(spec, value, value, kind == "int")
    if kind == "str":
        return _check_str(spec, value, value)
    if not isinstance(value, list | tuple):
        raise _fail(spec, value, f"expected a list, got {type(value).__name__}")
    if kind == "float_list":
        return [_check_scalar_number(spec, v, value, False) for v in value]
    return [_check_str(spec, v, value) for v in value]


def validate(specs: Sequence[ParameterSpec], values: Mapping[str, object]) -> dict[str, object]:
    """Validate ``values`` against ``specs``; missing names take their default.

    Returns a new dict with every spec'd parameter (ints converted to float for
    float parameters, tuples to lists). Unknown names raise :class:`ParameterError`.
    """
    by_name = {s.name: s for s in specs}
    unknown = sorted(set(values) - set(by_name))
    if unknown:
        raise ParameterError(f"unknown parameter(s) {unknown}; known: {sorted(by_name)}")
    out: dict[str, object] = {}
    for spec in specs:
        out[spec.name] = validate_one(spec, values.get(spec.name, spec.default))
    return out


def check_specs(specs: Sequence[ParameterSpec]) -> None:
    """Raise ``ValueError`` if the table itself is inconsistent (bad default, duplicates)."""
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate parameter names in {names}")
    for spec in specs:
        if not spec.description.strip():
            raise ValueError(f"parameter {spec.name!r} needs a description")
        validate_one(spec, spec.default)


# --------------------------------------------------------------------------- rclpy side

OnChange = Callable[[ParameterValues], None]


def _ros_type(kind: Kind) -> Parameter.Type:
    from rclpy.parameter import Parameter

    return {
        "bool": Parameter.Type.BOOL,
        "int": Parameter.Type.INTEGER,
        "float": Parameter.Type.DOUBLE,
        "str": Parameter.Type.STRING,
        "float_list": Parameter.Type.DOUBLE_ARRAY,
        "str_list": Parameter.Type.STRING_ARRAY,
    }[kind]


def _descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    kind = spec.kind
    desc = ParameterDescriptor(
        name=spec.name,
        type=_ros_type(kind).value,
        description=spec.description,
        read_only=spec.read_only,
    )
    constraints = []
    if spec.choices is not None:
        constraints.append(f"one of {list(spec.choices)}")
    if spec.minimum is not None or spec.maximum is not None:
        constraints.append(_range_text(spec))
        if kind in ("float", "float_list"):
            desc.floating_point_range = [
                FloatingPointRange(
                    from_value=-math.inf if spec.minimum is None else float(spec.minimum),
                    to_value=math.inf if spec.maximum is None else float(spec.maximum),
                    step=0.0,
                )
            ]
        elif kind == "int":
            lo = -(2**63) if spec.minimum is None else math.ceil(spec.minimum)
            hi = 2**63 - 1 if spec.maximum is None else math.floor(spec.maximum)
            desc.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
    desc.additional_constraints = "; ".join(constraints)
    return desc


def _coerce_for_ros(spec: ParameterSpec, value: object) -> object:
    """Bring a validated value to the exact Python type rclpy expects for the descriptor."""
    kind = spec.kind
    if kind == "float" and _is_number(value):
        return float(value)
    if kind == "float_list" and isinstance(value, list | tuple):
        return [float(v) for v in value]
    if kind == "str_list" and isinstance(value, list | tuple):
        return [str(v) for v in value]
    return value


def declare_parameters(
    node: Node,
    specs: Sequence[ParameterSpec],
    on_change: OnChange | None = None,
) -> ParameterValues:
    """Declare ``specs`` on ``node``, validate start-up values, guard runtime changes.

    * Each parameter is declared with a ``ParameterDescriptor`` (type, description,
      floating/integer range when bounded, read_only).
    * Start-up values (defaults or overrides) are validated; an invalid one raises
      :class:`ParameterError`. An ``int`` override of a ``float`` parameter
      (``-p rate:=2``) is accepted and stored as ``2.0``.
    * An on-set callback refuses invalid runtime changes
      (``SetParametersResult(successful=False, reason=...)``), so the old value stays.
    * ``on_change`` (optional) is called after an accepted runtime change with the
      :class:`ParameterValues` ``{name: new validated value}`` of the changed parameters.

    Returns the validated start-up values.
    """
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.exceptions import InvalidParameterTypeException
    from rclpy.parameter import Parameter

    check_specs(specs)
    overrides: Mapping[str, Parameter] = getattr(node, "_parameter_overrides", {}) or {}
    values: dict[str, object] = {}
    for spec in specs:
        kind = spec.kind
        ros_type = _ros_type(kind)
        if spec.name in overrides:
            raw = overrides[spec.name].value
            if kind.endswith("_list") and raw is not None:
                raw = list(raw)
        else:
            raw = spec.default
        value = validate_one(spec, raw)
        ros_value = _coerce_for_ros(spec, value)
        try:
            if isinstance(ros_value, list) and len(ros_value) == 0:
                # An empty list cannot carry its element type: declare typed, then set.
                node.declare_parameter(spec.name, ros_type, _descriptor(spec), ignore_override=True)
                node.set_parameters([Parameter(spec.name, ros_type, [])])
            else:
                node.declare_parameter(spec.name, ros_value, _descriptor(spec), ignore_override=True)
        except InvalidParameterTypeException as exc:
            raise ParameterError(f"parameter '{spec.name}' = {raw!r}: {exc}") from exc
        values[spec.name] = value

    by_name = {s.name: s for s in specs}
    pending: dict[str, object] = {}

    def _on_set(params: list[Parameter]) -> SetParametersResult:
        accepted: dict[str, object] = {}
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue
            try:
                if p.type_ == Parameter.Type.NOT_SET:
                    raise _fail(spec, None, "parameter cannot be undeclared")
                accepted[p.name] = validate_one(spec, p.value)
            except ParameterError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        pending.update(accepted)
        return SetParametersResult(successful=True, reason="")

    def _post_set(params: list[Parameter]) -> None:
        changed = {p.name: pending.pop(p.name) for p in params if p.name in pending}
        if changed and on_change is not None:
            on_change(ParameterValues(changed))

    for message in unknown_overrides(node, specs, overrides):
        node.get_logger().warning(message)
    node.add_on_set_parameters_callback(_on_set)
    if hasattr(node, "add_post_set_parameters_callback"):
        node.add_post_set_parameters_callback(_post_set)
    else:  # pragma: no cover - older rclpy
        raise RuntimeError("rclpy without post-set parameter callbacks is not supported")
    return ParameterValues(values)


SHARED_KEYS = frozenset(
    {
        "world_frame",
        "body_frame",
        "urdf",
        "base_link",
        "tip_link",
        "joints",
        "mount_position",
        "mount_rpy",
        "velocity_limits",
        "target_mode",
    }
)
"""Keys a params file's ``/**`` section carries for the nodes that declare them (the frames and
the arm of :data:`~uvm_correction.ros.arm_params.ARM_PARAMETERS`); another node ignores them
without a warning (a typo of one of its own parameters is still named)."""


def unknown_overrides(
    node: Node, specs: Sequence[ParameterSpec], overrides: Mapping[str, object]
) -> list[str]:
    """One message per start-up value (params file or ``-p``) that names no parameter of ``node``.

    Not an error: a params file's ``/**`` section is shared by every node of a
    stack, so a key there may well be meant for another node. The message
    names the key and the closest parameter of this node (a typo is the
    usual cause).
    """
    known = [s.name for s in specs]
    messages = []
    for name in sorted(overrides):
        if node.has_parameter(name) or name.startswith("qos_overrides.") or name in SHARED_KEYS:
            continue
        close = difflib.get_close_matches(name, known, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else f"; its parameters: {', '.join(known)}"
        messages.append(
            f"start-up parameter '{name}' is not a parameter of node '{node.get_name()}', ignored{hint}"
        )
    return messages
