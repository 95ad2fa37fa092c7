"""Declare ROS parameters from a table, with descriptors and ranges; one-line errors.

A table is a sequence of `Param` rows. `declare_all(node, table)` declares each one with a
ParameterDescriptor (description with unit, floating-point or integer range) and returns
{name: value}. Any bad value raises ParameterError naming the parameter and the value.
"""
import math
from dataclasses import dataclass, field

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterException)


class ParameterError(ValueError):
    """A parameter value the node refuses to start with (message: one line)."""


@dataclass(frozen=True)
class Param:
    """One parameter: name, default (its type is the parameter type), description, unit,
    optional inclusive range [min, max] and optional allowed choices (strings)."""
    name: str
    default: object
    description: str
    unit: str = ""
    min: float = None
    max: float = None
    choices: tuple = field(default_factory=tuple)


def _is_float_param(p):
    return isinstance(p.default, float) or (
        isinstance(p.default, list) and p.default and isinstance(p.default[0], float))


def _descriptor(p):
    text = p.description + (f" [{p.unit}]" if p.unit else "")
    if p.choices:
        text += " (one of: " + ", ".join(p.choices) + ")"
    # Floating-point parameters also take integers (duration_s:=120): typed by us, below.
    desc = ParameterDescriptor(description=text, dynamic_typing=_is_float_param(p))
    if p.min is not None and p.max is not None:
        if isinstance(p.default, bool):
            pass
        elif isinstance(p.default, int):
            desc.integer_range = [IntegerRange(from_value=int(p.min), to_value=int(p.max), step=0)]
        elif isinstance(p.default, float):
            desc.floating_point_range = [FloatingPointRange(from_value=float(p.min),
                                                            to_value=float(p.max), step=0.0)]
    return desc


def _as_float(p, value):
    """Integers given for a floating-point parameter become floats; anything else is an
    error naming the parameter."""
    def one(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ParameterError(f"parameter '{p.name}' = {value!r}: must be a number")
        return float(v)
    if isinstance(p.default, list):
        if not isinstance(value, (list, tuple)):
            raise ParameterError(f"parameter '{p.name}' = {value!r}: must be a list of numbers")
        return [one(v) for v in value]
    return one(value)


def _check(p, value):
    values = value if isinstance(value, (list, tuple)) else [value]
    for v in values:
        if isinstance(v, float) and not math.isfinite(v):
            raise ParameterError(f"parameter '{p.name}' = {value!r}: must be finite")
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if p.min is not None and v < p.min or p.max is not None and v > p.max:
                raise ParameterError(
                    f"parameter '{p.name}' = {value!r}: outside [{p.min}, {p.max}]")
    if p.choices and value not in p.choices:
        raise ParameterError(
            f"parameter '{p.name}' = {value!r}: must be one of {', '.join(p.choices)}")
    if isinstance(p.default, (list, tuple)) and p.default and len(value) != len(p.default):
        raise ParameterError(
            f"parameter '{p.name}' = {value!r}: needs {len(p.default)} values")


def declare_all(node, table):
    """Declare every parameter of `table` on `node`; return {name: validated value}."""
    values = {}
    for p in table:
        try:
            param = node.declare_parameter(p.name, p.default, _descriptor(p))
        except InvalidParameterTypeException as exc:
            raise ParameterError(
                f"parameter '{p.name}': wrong type ({exc}); expected the type of {p.default!r}"
            ) from None
        except InvalidParameterValueException as exc:
            raise ParameterError(f"parameter '{p.name}': {exc}") from None
        except ParameterException as exc:
            raise ParameterError(f"parameter '{p.name}': {exc}") from None
        value = param.value
        if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
            value = list(value)
        if _is_float_param(p):
            value = _as_float(p, value)
        _check(p, value)
        values[p.name] = value
    return values
